"""The native MuJoCo backend: against MuJoCo itself, against MJX, and its contract.

Oracles (tolerances and why):
- native env step vs a plain ``mj_step`` loop on the same model, state and PD targets: the
  same C code in float64; they differ only by the solver's warm start at each control step's
  first substep (rollout takes one and returns none, so the backend carries an estimate;
  MuJoCo keeps whichever start costs less), i.e. by the solver's convergence: 1e-6 on qpos over
  20 steps of the hand in free air with the object resting on the table.
- native readout vs ``mj_forward`` at a state with the hand pushed into the object: sensors are
  float32 copies of the same numbers, so poses within 2e-5 (float32 of ~0.6 m) and per-link
  contact flags exact; normal forces within 1e-3 relative (float32).
- native vs MJX, the same scene, start and actions, hand in free air: MJX steps in float32, so
  1e-4 m / rad on the hand's joints after two control steps (each 2 substeps of 5 ms).
"""

import mujoco
import numpy as np
import pytest
from helpers import ORACLE_HAND, _oracle_assets, box_asset, capsule_asset, rollout

from graspxl_jax.env import build_worlds, default_config, static_maps, world_scene
from graspxl_jax.errors import GraspXLError, SceneError
from graspxl_jax.hands import resolve_hand
from graspxl_jax.physics import NativePhysics, native_models, resolve_backend
from graspxl_jax.scene.build import SceneConfig

pytestmark = pytest.mark.xdist_group(f"env-{ORACLE_HAND}")  # shares the MJX oracle's compile

T = 20  # control steps of the native runs


@pytest.fixture(scope="module")
def tiny():
    hand = resolve_hand("test_train_learning:TINY_HAND")
    return hand, world_scene(hand, SceneConfig(n_pieces=1))


def _env(scene, assets, n_worlds, threads=1, phase="free", assignment=None):
    cfg = default_config(phase)
    return build_worlds(
        scene.hand,
        assets,
        n_worlds,
        cfg,
        scene=scene,
        assignment=assignment,
        backend="native",
        threads=threads,
    )


@pytest.fixture(scope="module")
def native_runs(tiny):
    """One jitted T-step run per (threads, neighbours): qpos (T, N, nq) and the final state."""
    import jax
    import jax.numpy as jnp

    _, scene = tiny
    assets = [box_asset("a"), box_asset("b", (0.02, 0.04, 0.03)), capsule_asset("c")]
    rng = np.random.default_rng(0)
    out = {}
    for key, threads, assignment in (
        ("t1", 1, [0, 1, 0, 1]),
        ("t2", 2, [0, 1, 0, 1]),
        ("other", 2, [0, 2, 0, 2]),  # worlds 1, 3 hold another object
    ):
        env = _env(scene, assets, 4, threads, assignment=np.array(assignment))
        actions = jnp.asarray(rng.uniform(-1, 1, (T, 4, env.action_size)), jnp.float32)
        rng = np.random.default_rng(0)  # the same actions for every run

        def run(s, a, env=env):
            def body(s, x):
                s = env.step(s, x)
                return s, s.pipeline_state.qpos

            return jax.lax.scan(body, s, a)

        run = jax.jit(run)
        s0 = jax.jit(env.reset)(jax.random.PRNGKey(0))
        final, qpos = run(s0, actions)
        out[key] = dict(
            env=env, run=run, s0=s0, actions=actions, final=final, qpos=np.asarray(qpos)
        )
    return out


def test_backend_names_and_threads_are_checked(tiny):
    _, scene = tiny
    assert resolve_backend("native") == "native" and resolve_backend("mjx") == "mjx"
    assert resolve_backend("auto") == "native"  # no GPU in the test run
    with pytest.raises(GraspXLError, match="backend must be one of"):
        resolve_backend("gpu")
    models = native_models(scene, [box_asset()], 10.0)
    with pytest.raises(ValueError, match="threads must be >= 1"):
        NativePhysics(scene, models, 2, threads=0)


def test_models_of_different_sizes_are_refused(tiny):
    hand, scene = tiny
    bigger = world_scene(hand, SceneConfig(n_pieces=2))
    models = native_models(scene, [box_asset()], 10.0) + native_models(bigger, [box_asset()], 10.0)
    with pytest.raises(SceneError, match="different sizes"):
        NativePhysics(scene, models, 2)


def test_threads_do_not_change_the_trajectory(native_runs):
    np.testing.assert_array_equal(native_runs["t1"]["qpos"], native_runs["t2"]["qpos"])
    assert np.abs(np.diff(native_runs["t1"]["qpos"], axis=0)).max() > 1e-4  # it moved


def test_worlds_are_isolated(native_runs):
    """Worlds 0 and 2 hold the same object in both batches; their neighbours' objects differ."""
    same, other = native_runs["t2"]["qpos"], native_runs["other"]["qpos"]
    np.testing.assert_array_equal(same[:, [0, 2]], other[:, [0, 2]])
    assert np.abs(same[:, 1] - other[:, 1]).max() > 0  # the neighbours did differ


def test_a_resumed_trajectory_is_the_uninterrupted_one(native_runs):
    """The State carries the float64 physics state and the warm start: stopping after 10 steps
    and continuing from the saved State gives the same bits."""
    import jax

    r = native_runs["t2"]
    half, _ = r["run"](r["s0"], r["actions"][: T // 2])
    saved = jax.tree.map(np.asarray, half)  # a round trip through the host, as a checkpoint
    _, rest = r["run"](jax.tree.map(jax.numpy.asarray, saved), r["actions"][T // 2 :])
    np.testing.assert_array_equal(np.asarray(rest), r["qpos"][T // 2 :])


def test_native_step_matches_mj_step(native_runs):
    """The env's physics is MuJoCo's own step: replaying the env's PD targets through a plain
    ``mj_step`` loop from the same start reproduces its trajectory."""
    r = native_runs["t1"]
    env, physics = r["env"], r["env"].unwrapped.physics
    import jax

    # The PD targets the env applied at each step: re-run the steps and read ctrl.
    def ctrl_of(s, a):
        def body(s, x):
            s = env.step(s, x)
            return s, s.pipeline_state.ctrl

        return jax.lax.scan(body, s, a)[1]

    ctrl = np.asarray(jax.jit(ctrl_of)(r["s0"], r["actions"]), np.float64)
    state0 = np.asarray(r["s0"].pipeline_state.state).view(np.float64)
    for w in range(env.n_worlds):
        m = physics.models[env.object_index[w]]
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state0[w], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        for t in range(T):
            d.ctrl[:] = ctrl[t, w]
            for _ in range(env.unwrapped.n_substeps):
                mujoco.mj_step(m, d)
            np.testing.assert_allclose(d.qpos, r["qpos"][t, w], atol=1e-6, err_msg=f"{w} {t}")


def test_stage_seconds_split_one_control_step(native_runs):
    """``stage_seconds`` (the benchmark's profile): MuJoCo's stage timers over one control
    step of every world, each stage >= 0 and no more than the whole step, the named stages
    and ``other`` adding up to it; the states it stepped from are left as they were."""
    r = native_runs["t1"]
    env, physics = r["env"], r["env"].unwrapped.physics
    before = np.asarray(r["final"].pipeline_state.state).copy()
    out = physics.stage_seconds(env.world_handles(), r["final"].pipeline_state)
    assert {"step", "collision", "constraint", "kinematics", "other"} <= set(out)
    assert out["step"] > 0
    for k, v in out.items():
        if k not in ("step", "other"):
            assert 0 <= v <= out["step"], (k, v)
    assert sum(v for k, v in out.items() if k != "step") == pytest.approx(out["step"])
    np.testing.assert_array_equal(np.asarray(r["final"].pipeline_state.state), before)


def test_phase_fixed_holds_the_object_on_native(tiny):
    """Phase `fixed`: the hand closes on the object under the guidance, the object stays put."""
    import jax
    import jax.numpy as jnp

    _, scene = tiny
    env = _env(scene, [box_asset()], 2, phase="fixed")

    def run(s):
        def body(s, _):
            s = env.step(s, jnp.zeros((2, env.action_size)))
            return s, (s.metrics["n_contacts"], s.metrics["lift"], s.pipeline_state.qpos)

        return jax.lax.scan(body, s, None, length=100)[1]

    s0 = jax.jit(env.reset)(jax.random.PRNGKey(1))
    contacts, lift, qpos = jax.tree.map(np.asarray, jax.jit(run)(s0))
    assert contacts.max() > 0  # the hand touched it
    o = scene.index.object_qpos_adr
    np.testing.assert_array_equal(
        qpos[:, :, o : o + 7], np.broadcast_to(qpos[:1, :, o : o + 7], qpos[:, :, o : o + 7].shape)
    )
    assert np.abs(lift).max() < 1e-6


# ---------------------------------------------------------------- against MJX and mj_forward
@pytest.fixture(scope="module")
def oracle():
    """The MJX oracle run (shared with test_env_features) and a native env of the same worlds."""
    r = rollout(ORACLE_HAND)
    cfg = default_config()
    cfg.physics.impratio = 1.0  # the oracle's (see helpers.Rollout)
    native = build_worlds(
        r.scene.hand, _oracle_assets(), 2, cfg, scene=r.scene, backend="native", threads=1
    )
    return r, native


def _native_readout(native, w, qpos, qvel, ctrl):
    """The native backend's readout and features of world ``w`` at a given state, after a
    forward pass (the sensors the step returns), and the MjData it came from."""
    import jax.numpy as jnp

    from graspxl_jax.physics.native import NativeData

    physics = native.unwrapped.physics
    m = physics.models[native.object_index[w]]
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = qpos, qvel, ctrl
    mujoco.mj_forward(m, d)
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data = NativeData(
        state=jnp.asarray(state.view(np.uint32)),
        warmstart=jnp.zeros(2 * m.nv, jnp.uint32),
        qpos=jnp.asarray(d.qpos, jnp.float32),
        qvel=jnp.asarray(d.qvel, jnp.float32),
        ctrl=jnp.asarray(d.ctrl, jnp.float32),
        sensordata=jnp.asarray(d.sensordata, jnp.float32),
    )
    return physics.readout(data), m, d


@pytest.mark.parametrize("w", [0, 1])
def test_native_readout_matches_mj_forward(oracle, w):
    from graspxl_jax.env import compute_features

    r, native = oracle
    idx = r.scene.index
    maps = static_maps(r.scene.mj_model, idx)
    nq, nv = r.scene.mj_model.nq, r.scene.mj_model.nv
    qpos, ctrl = r.probe_qpos[w].astype(np.float64), r.probe_ctrl[w].astype(np.float64)
    ro, m, d = _native_readout(native, w, qpos, np.zeros(nv), ctrl)
    assert m.nq == nq
    np.testing.assert_allclose(ro.link_pos, d.xpos[list(idx.link_body_ids)], atol=2e-5)
    np.testing.assert_allclose(ro.wrist_mat, d.xmat[maps.wrist_body].reshape(3, 3), atol=2e-5)
    np.testing.assert_allclose(ro.hinge_axes, d.xaxis[list(maps.wrist_hinge_jnt)], atol=2e-5)
    np.testing.assert_allclose(
        ro.midpoint_sites, d.site_xpos[list(idx.midpoint_site_ids)], atol=2e-5
    )
    np.testing.assert_allclose(ro.object_pos, d.xpos[idx.object_body_id], atol=2e-5)
    np.testing.assert_allclose(ro.actuator_length, d.actuator_length, atol=2e-5)

    # Per-link contact flags and normal forces, against MuJoCo's own contact list.
    objective = type(r.out["objective"])(*[x[w] for x in r.out["objective"]])
    objective = objective._replace(graspable=r.graspable[w])
    obj = type(native.objects)(*[x[w] for x in native.objects])
    f = compute_features(ro, idx, maps, obj, objective, 100.0)
    n_links = len(idx.link_body_ids)
    ob = idx.object_body_id
    pts = np.asarray(obj.points) @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    label = r.graspable[w] > 0
    flags, forces = np.zeros((2, n_links)), np.zeros((2, n_links))
    for i in range(d.ncon):
        c = d.contact[i]
        l1, l2 = maps.geom_link[c.geom]
        if c.dist >= 0 or not (
            (l1 >= 0 and maps.geom_object[c.geom[1]]) or (l2 >= 0 and maps.geom_object[c.geom[0]])
        ):
            continue
        wrench = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, wrench)
        row = 0 if label[np.linalg.norm(pts - c.pos, axis=1).argmin()] else 1
        flags[row, max(l1, l2)] = 1.0
        forces[row, max(l1, l2)] += wrench[0]
    assert flags.sum() > 0, "the probe must touch the object"
    np.testing.assert_array_equal(f.contact_graspable, flags[0])
    np.testing.assert_array_equal(f.contact_non_graspable, flags[1])
    np.testing.assert_allclose(f.force_graspable, forces[0], rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(f.force_non_graspable, forces[1], rtol=1e-3, atol=1e-5)
    assert f.table_contact == 1.0


def test_backends_agree_in_free_air(oracle):
    """Same worlds, reset key and actions on MJX (the oracle's run) and native: the hand's
    joints after two control steps (it starts 30 cm from the object) agree within 1e-4."""
    import jax

    r, native = oracle
    s = jax.jit(native.reset)(r.key)
    np.testing.assert_allclose(
        np.asarray(s.obs), r.out["reset_obs"], atol=1e-4, err_msg="reset observation"
    )
    step = jax.jit(native.step)
    hand = np.r_[r.scene.index.wrist_qpos_adr, r.scene.index.finger_qpos_adr]
    for t in range(2):  # steps 0 and 1: no poison yet
        s = step(s, jax.numpy.asarray(r.actions[t]))
        got, want = np.asarray(s.pipeline_state.qpos), r.out["steps"]["qpos"][t]
        np.testing.assert_allclose(got[:, hand], want[:, hand], atol=1e-4, err_msg=f"step {t}")
        o = r.scene.index.object_qpos_adr
        np.testing.assert_allclose(got[:, o : o + 3], want[:, o : o + 3], atol=1e-4)


# ---------------------------------------------------------------- isolation under hand contact
def test_worlds_are_isolated_under_hand_contact(tiny):
    """The env's own grasp (guidance, policy acting 0, phase `free`), the hand starting 5 cm
    from its target so it touches the object from the first steps (measured: every step of
    the 40 in world 0), two rollout threads (each `MjData` steps several worlds in turn).
    World 0 holds box ``a`` in three batches whose other worlds differ: worlds 1 (``b``, then
    the capsule) and 2 (``a``); its trajectory is bit-identical in both (exact: the same C code
    on the same inputs). And the test can fail: world 0 given box ``b`` instead moves otherwise
    (by more than a centimetre), so its trajectory does depend on the object it touches.

    One compiled program serves the three batches: `WorldBatch.view` takes the worlds' handles
    and object data as arguments and `NativePhysics.use_models` swaps the models in."""
    import jax
    import jax.numpy as jnp

    _, scene = tiny
    a, b, c = box_asset("a"), box_asset("b", (0.02, 0.04, 0.03)), capsule_asset("c")
    cfg = default_config("free")
    with cfg.unlocked():
        cfg.episode.start_distance = 0.05
    assignment = np.array([0, 1, 0])
    envs = {
        k: build_worlds(
            scene.hand,
            assets,
            3,
            cfg,
            scene=scene,
            assignment=assignment,
            backend="native",
            threads=2,
        )
        for k, assets in (("ab", [a, b]), ("ac", [a, c]), ("bb", [b, b]))
    }
    base = envs["ab"]
    steps = 40

    @jax.jit
    def run(handles, objects, key):
        env = base.view(handles, objects)

        def body(s, _):
            s = env.step(s, jnp.zeros((env.n_worlds, env.action_size)))
            return s, (s.pipeline_state.qpos, s.metrics["n_contacts"], s.done)

        return jax.lax.scan(body, env.reset(key), None, length=steps)[1]

    out = {}
    physics = base.unwrapped.physics
    own_models = physics.models
    try:
        for k, env in envs.items():
            physics.use_models(env.unwrapped.physics.models)
            out[k] = jax.tree.map(
                np.asarray, run(env.world_handles(), env.objects, jax.random.PRNGKey(0))
            )
    finally:
        physics.use_models(own_models)
    (q_ab, n_ab, done_ab), (q_ac, n_ac, _), (q_bb, _, _) = out["ab"], out["ac"], out["bb"]
    assert done_ab.max() == 0.0 and np.isfinite(q_ab).all()
    assert (n_ab[:, 0] > 0).sum() >= steps // 2 and (n_ac[:, 0] > 0).sum() >= steps // 2
    np.testing.assert_array_equal(q_ab[:, 0], q_ac[:, 0])
    np.testing.assert_array_equal(q_ab[:, 2], q_ac[:, 2])
    assert np.abs(q_ab[:, 1] - q_ac[:, 1]).max() > 1e-3  # the neighbour did differ
    assert np.abs(q_ab[:, 0] - q_bb[:, 0]).max() > 1e-2  # world 0's object matters to it
