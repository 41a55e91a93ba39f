"""The grasp plan (`graspxl_jax.env.plan`, `graspxl_jax.env.plan_env`): the zero plan is the
guidance bit for bit, each part of a plan edits what its docstring says, the plan observation
bins the object in the goal's hand frame, the plan is a layer over a `GraspEnv` that knows
nothing of it (held from the first step, the residual beside it read at every step), a plan
policy chooses once per episode, and a `PlanEnv` step is one scored episode."""

import functools
import inspect

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import State
from brax.envs.wrappers.training import EpisodeWrapper
from helpers import box_asset, object_data, rodrigues

from graspxl_jax import rotations as rot
from graspxl_jax.config import apply_overrides, train_config
from graspxl_jax.control.policy import Policy, policy_controller
from graspxl_jax.env import GraspEnv, build_worlds, default_config, world_scene
from graspxl_jax.env.objectives import ObjectData, Objective
from graspxl_jax.env.plan import (
    Plan,
    closed_with_plan,
    finger_of_actuators,
    guidance_goal,
    plan_observation,
    plan_observation_size,
    plan_size,
    split_plan,
)
from graspxl_jax.env.plan_env import (
    METRICS,
    PlanEnv,
    ResidualEnv,
    grasp_plan,
    plan_reward,
    residual_gate,
    training_env,
    wrap_for_plan,
)
from graspxl_jax.errors import GraspXLError
from graspxl_jax.hands import resolve_hand
from graspxl_jax.scene.build import SceneConfig
from graspxl_jax.train import checkpoint as ckpt
from graspxl_jax.train.config import plan_chunks
from graspxl_jax.train.wrappers import wrap_for_training

TINY = "test_train_learning:TINY_HAND"


def _cfg(plan: bool, grasp=12, hold=4, lift=6):
    cfg = default_config("free")
    cfg.episode.grasp_steps, cfg.episode.hold_steps, cfg.episode.lift_steps = grasp, hold, lift
    cfg.plan.enabled = plan
    return cfg


def _goal(heading=(0.0, 0.0, -1.0), roll=0.3, midpoint=(0.01, -0.02, 0.55), n=8):
    return Objective(
        jnp.asarray(heading, jnp.float32),
        jnp.asarray(roll, jnp.float32),
        jnp.asarray(midpoint, jnp.float32),
        jnp.ones(n),
    )


def _plan(mid=(0, 0, 0), turn=(0, 0, 0), closure=(0, 0), press=0.0) -> Plan:
    f = jnp.asarray
    return Plan(f(mid, jnp.float32), f(turn, jnp.float32), f(closure, jnp.float32), f(press))


def test_plan_layout_and_clipping():
    assert plan_size(5) == 12 and plan_size(2) == 9
    p = split_plan(jnp.arange(9.0) - 4.0, 2)  # values -4 .. 4, clipped to [-1, 1]
    np.testing.assert_array_equal(p.mid, [-1, -1, -1])
    np.testing.assert_array_equal(p.rot, [-1, 0, 1])
    np.testing.assert_array_equal(p.closure, [1, 1])
    assert float(p.press) == 1.0


def test_zero_turn_keeps_the_goal_and_a_turn_tilts_the_heading_by_its_angle():
    cfg = _cfg(True)
    goal = _goal()
    same = guidance_goal(goal, _plan(), cfg)
    for a, b in zip(same, goal, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))  # bit for bit

    frame = np.asarray(rot.heading_roll_frame(goal.heading, goal.roll))
    moved = guidance_goal(goal, _plan(mid=(1.0, -0.5, 0.0)), cfg)
    expected = np.asarray(goal.midpoint) + frame @ np.array([1.0, -0.5, 0.0]) * cfg.plan.mid_scale
    np.testing.assert_allclose(np.asarray(moved.midpoint), expected, atol=1e-6)

    # A turn leaves the midpoint where it was.
    turned = guidance_goal(goal, _plan(turn=(0.3, -0.5, 1.0)), cfg)
    np.testing.assert_array_equal(np.asarray(turned.midpoint), np.asarray(goal.midpoint))


@pytest.mark.parametrize(
    "turn", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.5, -1.0, 0.3), (-1.0, 0.0, 0.0)]
)
def test_a_turn_rotates_the_goal_frame_about_its_own_axes(turn):
    """The turned frame (rebuilt from the heading and roll returned) is the goal's frame times
    the rotation of ``turn * rot_scale`` (Rodrigues, in the goal's own axes: x the heading)."""
    cfg = _cfg(True)
    goal = _goal()
    frame = np.asarray(rot.heading_roll_frame(goal.heading, goal.roll), np.float64)
    turned = guidance_goal(goal, _plan(turn=turn), cfg)
    new_frame = np.asarray(rot.heading_roll_frame(turned.heading, turned.roll))
    expected = frame @ rodrigues(np.asarray(turn) * cfg.plan.rot_scale)
    np.testing.assert_allclose(new_frame, expected, atol=1e-5)


def test_each_turn_axis_moves_the_heading_and_roll_its_way():
    """About x: the heading stays, the roll grows by rot_scale (y toward z); about y: the
    heading tilts toward -z; about z: toward +y (the right-hand rule), by rot_scale."""
    cfg = _cfg(True)
    goal = _goal()
    a = cfg.plan.rot_scale
    frame = np.asarray(rot.heading_roll_frame(goal.heading, goal.roll))
    about_x = guidance_goal(goal, _plan(turn=(1.0, 0.0, 0.0)), cfg)
    np.testing.assert_allclose(np.asarray(about_x.heading), np.asarray(goal.heading), atol=1e-6)
    np.testing.assert_allclose(float(about_x.roll - goal.roll), a, atol=1e-5)
    for axis, toward in ((1, -frame[:, 2]), (2, frame[:, 1])):
        turn = np.zeros(3)
        turn[axis] = 1.0
        h = np.asarray(guidance_goal(goal, _plan(turn=turn), cfg).heading)
        np.testing.assert_allclose(h, np.cos(a) * frame[:, 0] + np.sin(a) * toward, atol=1e-5)


def test_closure_moves_each_fingers_actuators_by_its_span_within_range():
    closed = jnp.array([0.5, 0.5, 0.2, 0.0])
    span = jnp.array([1.0, -1.0, 0.8, 0.0])  # the second closes toward negative angles
    fingers = jnp.array([0, 0, 1, -1])  # the last is on no finger
    rng = jnp.array([[0.0, 0.6], [-1.0, 1.0], [0.0, 1.0], [-1.0, 1.0]])
    out = closed_with_plan(closed, span, fingers, jnp.array([1.0, -1.0]), 0.25, rng)
    np.testing.assert_allclose(np.asarray(out), [0.6, 0.25, 0.0, 0.0], atol=1e-7)
    # (0.75 clipped to 0.6; further along its negative span; 0.2 - 0.2 opened; untouched)


def test_every_mano_actuator_belongs_to_one_finger():
    hand = resolve_hand("mano")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    fingers = finger_of_actuators(scene)
    assert len(fingers) == len(scene.index.finger_actuator_ids) == 45
    # 3 joints x 3 DoF per finger, thumb first (the fingertips' order)
    np.testing.assert_array_equal(np.bincount(fingers), [9] * 5)
    names = [scene.mj_model.actuator(int(a)).name for a in scene.index.finger_actuator_ids]
    tips = [s.split("_")[0] for s in hand.fingertips]
    for name, f in zip(names, fingers, strict=True):
        assert tips[f] in name, (name, tips[f])


def test_plan_observation_bins_the_object_in_the_goal_frame():
    cfg = _cfg(True)
    obj = object_data(box_asset(), rest_pos=(0.0, 0.0, 0.52))
    n = obj.points.shape[0]
    goal = _goal(heading=(0.0, 0.0, -1.0), midpoint=(0.0, 0.0, 0.52), n=n)
    obs = np.asarray(plan_observation(obj, goal, jnp.float32(0.5), cfg))
    g3 = cfg.plan.grid**3
    assert obs.shape == (plan_observation_size(cfg),) == (2 * g3 + 5,)
    np.testing.assert_allclose(obs[:g3].sum(), 1.0, atol=1e-5)  # a small box: all inside
    np.testing.assert_allclose(obs[g3 : 2 * g3], obs[:g3])  # all graspable
    np.testing.assert_allclose(obs[-5:-2], [-1.0, 0.0, 0.0], atol=1e-6)  # up = -heading
    np.testing.assert_allclose(obs[-2], 0.02, atol=1e-6)  # 2 cm above the table
    np.testing.assert_allclose(obs[-1], float(obj.mass))
    # None graspable: an empty second grid; a goal 20 cm away: no point in any cell.
    none = np.asarray(plan_observation(obj, goal._replace(graspable=jnp.zeros(n)), 0.5, cfg))
    assert none[g3 : 2 * g3].sum() == 0
    far = goal._replace(midpoint=goal.midpoint + jnp.array([0.2, 0.0, 0.0]))
    assert np.asarray(plan_observation(obj, far, 0.5, cfg))[:g3].sum() == 0


def test_plan_observation_cells_run_x_major_along_the_goal_frames_axes():
    """Points at known coordinates in the goal's hand frame land in the cell the docstring
    names: index ``(i_x * G + i_y) * G + i_z`` with ``i = floor(local / grid_size + G / 2)``.
    Every coordinate differs, so a mirrored axis or another axis order moves a point."""
    cfg = _cfg(True)
    assert (cfg.plan.grid, cfg.plan.grid_size) == (6, 0.02)  # the cells below are for these
    g = cfg.plan.grid
    goal = _goal(heading=(0.6, 0.0, -0.8), roll=0.3, n=4)
    frame = np.asarray(rot.heading_roll_frame(goal.heading, goal.roll), np.float64)
    local = np.array(
        [
            [0.025, -0.045, 0.005],  # cells (4, 0, 3)
            [-0.035, 0.015, -0.055],  # (1, 3, 0)
            [0.055, 0.035, -0.015],  # (5, 4, 2)
            [0.0, 0.0, 0.065],  # outside (z cell 6): in no cell
        ]
    )
    cells = [(4, 0, 3), (1, 3, 0), (5, 4, 2)]
    world = np.asarray(goal.midpoint) + local @ frame.T
    # The object at a turned rest pose: its points are given in its own frame.
    rest_quat = np.array([np.cos(0.4), 0.0, np.sin(0.4), 0.0])  # 0.8 rad about y
    r = rodrigues([0.0, 0.8, 0.0])
    rest_pos = np.array([0.02, 0.01, 0.5])
    f32 = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    obj = ObjectData(
        points=f32((world - rest_pos) @ r),
        normals=f32(np.zeros((4, 3))),
        graspable=f32(np.ones(4)),
        rest_pos=f32(rest_pos),
        rest_quat=f32(rest_quat),
        mass=f32(0.1),
    )
    goal = goal._replace(graspable=jnp.array([1.0, 0.0, 1.0, 1.0]))  # the second not graspable
    obs = np.asarray(plan_observation(obj, goal, jnp.float32(0.4), cfg))
    g3 = g**3
    flat = [(ix * g + iy) * g + iz for ix, iy, iz in cells]
    occupancy, graspable = np.zeros(g3), np.zeros(g3)
    occupancy[flat] = 0.25  # a quarter of the points each; the fourth in no cell
    graspable[[flat[0], flat[2]]] = 0.25
    np.testing.assert_allclose(obs[:g3], occupancy, atol=1e-6)
    np.testing.assert_allclose(obs[g3 : 2 * g3], graspable, atol=1e-6)


def _world_cfg(plan: bool):
    """`_cfg` with fingers that close fast enough (0.2 rad a step from step 10 on) to reach
    their closed pose within the 22 steps: where a plan's closure moves it shows."""
    cfg = _cfg(plan)
    cfg.guidance.finger_step = 0.2
    return cfg


@pytest.fixture(scope="module")
def tiny_worlds():
    """The tiny hand over one box, two worlds, with and without the plan (native, 1 thread)."""
    hand = resolve_hand(TINY)
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    make = lambda plan: build_worlds(  # noqa: E731
        scene.hand,
        [box_asset()],
        2,
        _world_cfg(plan),
        # noqa: E731
        scene=scene,
        backend="native",
        threads=1,
    )
    return make(False), make(True)


EPISODE = 22  # grasp 12 + hold 4 + lift 6
KEY = jax.random.PRNGKey(3)


@functools.cache
def _episode_fn(env):
    """One compiled episode of ``env`` per env: ``(actions (N, U), key) ->`` the qpos of every
    step ``(T, N, nq)``, the last PD targets ``(N, nu)`` and hand frame ``(N, 3, 3)``."""

    def run(actions, key):
        def body(s, _):
            s = env.step(s, actions)
            return s, s.pipeline_state.qpos

        s, qpos = jax.lax.scan(body, env.reset(key), None, length=EPISODE)
        frame = jax.vmap(env.unwrapped.physics.readout)(s.pipeline_state).wrist_mat
        return dict(qpos=qpos, targets=s.info["targets"], frame=frame)

    return jax.jit(run)


def _episode(env, actions, key=KEY) -> dict:
    return jax.tree.map(np.asarray, _episode_fn(env)(actions, key))


def _with_plan(env, **parts) -> jax.Array:
    """Both worlds' actions: a zero residual, then the plan `_plan` makes of ``parts``."""
    plan = jnp.concatenate([jnp.atleast_1d(x) for x in _plan(**parts)])
    residual = jnp.zeros(env.action_size - plan.shape[0])
    return jnp.tile(jnp.concatenate([residual, plan]), (env.n_worlds, 1))


@pytest.mark.xdist_group("plan-tiny")
def test_the_zero_plan_is_the_guidance_bit_for_bit(tiny_worlds):
    plain, planned = tiny_worlds
    assert planned.action_size == plain.action_size + plan_size(2)
    zero = _episode(plain, jnp.zeros((2, plain.action_size)))
    zero_plan = _episode(planned, _with_plan(planned))
    for k in zero:
        np.testing.assert_array_equal(zero_plan[k], zero[k], err_msg=k)
    press = _episode(planned, _with_plan(planned, press=1.0))  # press 1 cm further
    assert np.abs(press["qpos"] - zero["qpos"]).max() > 1e-4


@pytest.mark.xdist_group("plan-tiny")
def test_residual_env_steps_the_plan_its_policy_chose(tiny_worlds):
    """The closed loop's training env: the frozen plan policy's choice (here a press of 1 cm)
    with a zero residual is that plan's episode bit for bit; a zero choice is the guidance's;
    its action is the residual alone and it keeps the plan all episode."""
    plain, planned = tiny_worlds
    press = jnp.concatenate([jnp.atleast_1d(x) for x in _plan(press=1.0)])
    chosen = []

    def choose(plan_obs):
        chosen.append(plan_obs.shape)
        return jnp.tile(press, (plan_obs.shape[0], 1))

    closed = ResidualEnv(planned, choose)
    assert closed.action_size == plain.action_size
    assert closed.observation_size == plain.observation_size
    assert training_env(planned, choose).action_size == plain.action_size
    residual = jnp.zeros((2, closed.action_size))
    got = _episode(closed, residual)
    want = _episode(planned, _with_plan(planned, press=1.0))
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)
    assert chosen[0] == (2, grasp_plan(planned).plan_observation_size)
    state = closed.step(closed.reset(KEY), residual)
    np.testing.assert_array_equal(state.info["base_plan"], np.tile(press, (2, 1)))
    zero = ResidualEnv(planned, lambda obs: jnp.zeros((obs.shape[0], press.shape[0])))
    np.testing.assert_array_equal(
        _episode(zero, residual)["qpos"], _episode(plain, residual)["qpos"]
    )
    with pytest.raises(ValueError, match="grasp plan"):
        ResidualEnv(plain, choose)


def test_the_residual_acts_from_its_start_step():
    """`residual_gate` (``closed_loop.residual_from``): zero for worlds whose next step is
    before the start, the residual itself from it on; start 0 leaves it as it is."""
    import types

    state = types.SimpleNamespace(info={"t": jnp.array([0, 99, 100, 150])})
    residual = jnp.arange(8.0).reshape(4, 2) + 1.0
    np.testing.assert_array_equal(
        residual_gate(state, residual, 100), [[0, 0], [0, 0], [5, 6], [7, 8]]
    )
    assert residual_gate(state, residual, 0) is residual


def test_grasp_env_knows_no_plan():
    """The plan is a layer (`PlanWrapper`) over the per-step env: `GraspEnv` steers by the
    `Guide` in its state and names no plan; and it stays short."""
    source = inspect.getsource(GraspEnv)
    assert len(source.splitlines()) < 200
    assert "plan" not in source.lower()


@functools.cache
def _per_step_fn(env):
    """One compiled episode of ``env`` for per-step actions ``(T, N, U)``: the qpos of every
    step ``(T, N, nq)``, and the plan and the press the env holds at the end."""

    def run(actions, key):
        def body(s, a):
            s = env.step(s, a)
            return s, s.pipeline_state.qpos

        s, qpos = jax.lax.scan(body, env.reset(key), actions)
        return dict(qpos=qpos, plan=s.info["plan"], press=s.info["guide"].press)

    return jax.jit(run)


@pytest.mark.xdist_group("plan-tiny")
def test_the_plan_is_held_from_the_first_step_and_the_residual_read_at_every_step(tiny_worlds):
    _, planned = tiny_worlds
    press, zero = _with_plan(planned, press=1.0), _with_plan(planned)  # (N, U) each
    run = lambda actions: jax.tree.map(np.asarray, _per_step_fn(planned)(actions, KEY))  # noqa: E731
    held = run(jnp.stack([press] * EPISODE))
    first_only = run(jnp.stack([press] + [zero] * (EPISODE - 1)))
    for k in held:  # later steps' plans are not read
        np.testing.assert_array_equal(first_only[k], held[k], err_msg=k)
    np.testing.assert_array_equal(held["plan"], np.asarray(press[:, -plan_size(2) :]))
    cfg = planned.unwrapped.config
    np.testing.assert_allclose(held["press"], cfg.guidance.press + cfg.plan.press_scale)
    # The residual beside the plan acts at every step, from the first or from a later one.
    nu = planned.action_size - plan_size(2)
    residual = jnp.zeros_like(press).at[:, :nu].set(0.5)
    always = run(jnp.stack([press + residual] * EPISODE))
    late = run(jnp.stack([press] * 10 + [press + residual] * (EPISODE - 10)))
    assert np.abs(always["qpos"] - held["qpos"]).max() > 1e-3
    np.testing.assert_array_equal(late["qpos"][:10], held["qpos"][:10])
    assert np.abs(late["qpos"][10:] - held["qpos"][10:]).max() > 1e-3


@pytest.mark.xdist_group("plan-tiny")
def test_the_trainer_asks_the_env_for_its_episode(tiny_worlds):
    """`training_env`: the batch itself (episodes of its control steps) without a plan, a
    `PlanEnv` (one step, one episode) with one; `wrap_for_training` wraps either."""
    plain, planned = tiny_worlds
    assert grasp_plan(plain) is None and training_env(plain) is plain
    assert plain.episode_length == EPISODE
    env = training_env(planned)
    assert isinstance(env, PlanEnv) and env.episode_length == 1
    assert grasp_plan(env) is grasp_plan(planned) is planned.env
    assert grasp_plan(planned).plan_size == env.action_size == plan_size(2)
    wrapped = wrap_for_training(env, env.episode_length)
    assert isinstance(wrapped, EpisodeWrapper) and wrapped.env is env


@pytest.mark.xdist_group("plan-tiny")
def test_a_plans_closure_closes_its_finger_further_in_the_env(tiny_worlds):
    """+1 closes a finger further than the guidance, -1 less, each finger by its own value
    (thumb first, the fingertips' order): the closed PD targets, and the joints follow."""
    _, planned = tiny_worlds
    genv = planned.unwrapped
    idx = genv.scene.index
    fingers = list(idx.finger_actuator_ids)
    joints = list(idx.finger_qpos_adr)  # the tiny hand: one joint per actuator, same order
    lo, hi = genv.scene.mj_model.actuator_ctrlrange[fingers].T
    # The guidance closes each joint `guidance.closure` of its range from its near end (lo;
    # the open pose is 0); a plan's unit closure moves that by closure_scale x the span from
    # the open pose to full closure (hi), within the range.
    closed = lo + genv.config.guidance.closure * (hi - lo)
    delta = genv.config.plan.closure_scale * (hi - 0.0)
    cases = {(0, 0): closed, (1, 1): np.minimum(closed + delta, hi)}
    cases[(-1, 0)] = closed - delta * [1, 0]
    cases[(0, -1)] = closed - delta * [0, 1]
    out = {c: _episode(planned, _with_plan(planned, closure=c)) for c in cases}
    for c, want in cases.items():
        np.testing.assert_allclose(out[c]["targets"][:, fingers], np.tile(want, (2, 1)), atol=1e-6)
    angle = {c: o["qpos"][-1][:, joints] for c, o in out.items()}
    assert np.all(angle[(1, 1)] > angle[(0, 0)] + 0.05)  # positive angles curl the fingers
    assert np.all(angle[(-1, 0)][:, 0] < angle[(0, 0)][:, 0] - 0.05)
    assert np.all(angle[(0, -1)][:, 1] < angle[(0, 0)][:, 1] - 0.05)


@pytest.mark.xdist_group("plan-tiny")
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_plans_turn_turns_the_hand_about_its_own_axis_in_the_env(tiny_worlds, axis):
    """A unit turn about the hand frame's x, y or z axis ends the episode with the hand
    turned by rot_scale about that axis of its frame (the right-hand rule), against the zero
    plan's: the rotation between the two final frames, as a rotation vector in the zero
    plan's frame, is rot_scale along that axis (within 0.01 rad; the wrist PD's lag)."""
    _, planned = tiny_worlds
    turn = np.zeros(3)
    turn[axis] = 1.0
    zero = _episode(planned, _with_plan(planned))["frame"]
    turned = _episode(planned, _with_plan(planned, turn=turn))["frame"]
    scale = planned.unwrapped.config.plan.rot_scale
    for w in range(planned.n_worlds):
        rel = zero[w].T @ turned[w]
        angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1, 1))
        vec = (
            angle
            / (2 * np.sin(angle))
            * np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
        )
        np.testing.assert_allclose(vec, turn * scale, atol=0.01)


@pytest.mark.xdist_group("plan-tiny")
def test_a_plan_step_is_one_scored_episode_with_new_objectives(tiny_worlds):
    _, planned = tiny_worlds
    env = wrap_for_plan(PlanEnv(planned), 1)
    assert env.observation_size == plan_observation_size(planned.unwrapped.config)
    assert env.action_size == plan_size(2)
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
    plan = jnp.array([[0.0] * 9, [0.5] * 9])
    nxt = jax.jit(env.step)(state, plan)
    np.testing.assert_array_equal(np.asarray(nxt.done), [1.0, 1.0])
    np.testing.assert_array_equal(np.asarray(nxt.info["truncation"]), [0.0, 0.0])  # terminal
    # The same episode by hand: reset with the key the step's reset split off, 22 steps.
    inner = state.pipeline_state
    full = jnp.concatenate([jnp.zeros((2, planned.action_size - 9)), plan], axis=1)
    s = jax.jit(lambda s: jax.lax.scan(lambda c, _: (planned.step(c, full), None), s, None, 22))(
        inner
    )[0]
    last = {k: np.asarray(s.metrics[k], np.float64) for k in (*METRICS, "unstable")}
    for k in (*METRICS, "unstable"):  # the step reports the episode's last metrics
        np.testing.assert_allclose(np.asarray(nxt.metrics[k]), last[k], rtol=1e-6, err_msg=k)
    assert not last["unstable"].any()
    # Its reward, as `plan.reward_*` document it: success, plus 0.2 x the contact ratio, less
    # 5 x the midpoint error (m) and 0.5 x the heading error (rad).
    p = planned.unwrapped.config.plan
    assert (p.reward_contact, p.reward_midpoint, p.reward_heading) == (0.2, -5.0, -0.5)
    expected = (
        last["success"]
        + 0.2 * last["contact_ratio"]
        - 5.0 * last["midpoint_error_cm"] / 100.0
        - 0.5 * last["heading_error_rad"]
    )
    np.testing.assert_allclose(np.asarray(nxt.reward), expected, rtol=1e-5, atol=1e-6)
    assert np.ptp(expected) > 1e-3  # the two plans scored differently
    assert not np.allclose(np.asarray(nxt.obs), np.asarray(state.obs))  # new objectives


def test_a_blow_up_scores_below_any_failure():
    cfg = _cfg(True)
    ones = jnp.ones(3)
    final = dict(
        success=jnp.array([0.0, 0.0, 1.0]),
        contact_ratio=jnp.array([0.0, 0.0, 1.0]),
        midpoint_error_cm=jnp.array([0.0, 10.0, 2.0]),
        heading_error_rad=jnp.array([0.0, 0.35, 0.1]),
        unstable=jnp.array([1.0, 0.0, 0.0]),
        lift=ones,
    )
    r = np.asarray(plan_reward(final, cfg))
    np.testing.assert_allclose(r, [-1.0, -0.5 - 0.175, 1.0 + 0.2 - 0.1 - 0.05], atol=1e-6)


def test_a_plan_policy_chooses_once_per_episode_and_fills_the_residual_with_zeros():
    cfg = train_config(TINY, plan=True)
    obs_size, act_size = plan_observation_size(cfg.env), plan_size(2)
    params = ckpt.params_template(cfg.network, obs_size, act_size)
    policy = Policy(None, cfg, obs_size, act_size, params, {})
    assert policy.plans
    with pytest.raises(ValueError, match="action_size"):
        policy_controller(policy)
    controller = policy_controller(policy, act_size + 7)
    held = jnp.full((3, act_size), 0.25)  # the plan the env holds (`PlanWrapper`)

    def state(t, plan_obs):
        info = dict(plan_obs=plan_obs, plan=held, t=jnp.asarray(t, jnp.int32))
        return State(None, jnp.zeros((3, 1)), jnp.zeros(3), jnp.zeros(3), {}, info)

    obs = jnp.ones((3, obs_size))
    chosen = np.asarray(controller(state([0, 0, 0], obs)))
    assert chosen.shape == (3, act_size + 7)
    assert np.all(chosen[:, :7] == 0) and np.all(np.abs(chosen[:, 7:]) <= 1)
    assert not np.allclose(chosen[:, 7:], 0.25)
    # A world past its first step gives the held plan; the network runs in a branch taken
    # only where an episode starts (a `cond`, not a select of both).
    mixed = np.asarray(controller(state([0, 4, 0], obs)))
    np.testing.assert_array_equal(mixed[[0, 2]], chosen[[0, 2]])
    np.testing.assert_array_equal(mixed[1, 7:], np.asarray(held[1]))
    later = np.asarray(controller(state([4, 4, 4], obs)))
    np.testing.assert_array_equal(later[:, 7:], np.asarray(held))
    assert "cond" in str(jax.make_jaxpr(controller)(state([4, 4, 4], obs)))


def test_a_plan_run_trains_phase_free_only():
    cfg = train_config("mano", plan=True)
    chunks = plan_chunks(cfg)
    assert {c.phase for c in chunks} == {"free"}
    assert chunks[0].steps % (cfg.ppo.batch_size * cfg.ppo.num_minibatches) == 0
    with pytest.raises(GraspXLError, match="phase free only"):
        plan_chunks(apply_overrides(cfg, ["curriculum.fixed_fraction=0.5"]))


def test_a_plan_runs_curves_are_drawn_over_episodes(tmp_path):
    import json

    import matplotlib.pyplot as plt

    from graspxl_jax.train import plot

    seen = {}
    original = plt.Figure.savefig

    def savefig(fig, *a, **k):
        seen["labels"] = [ax.get_xlabel() for ax in fig.axes]
        seen["titles"] = [ax.get_title() for ax in fig.axes]
        return original(fig, *a, **k)

    # The trainer logs the env's episode length with each row; rows logged before it have
    # Brax's measured average, 1 for a plan run; a per-step run's is its control steps.
    cases = (
        ({"episode_length": 1}, "episodes"),
        ({"eval/avg_episode_length": 1.0}, "episodes"),
        ({"episode_length": 180}, "control steps"),
    )
    plt.Figure.savefig = savefig
    try:
        for length, axis in cases:
            rows = [
                {
                    "step": s,
                    "phase": "free",
                    "chunk_steps": 10240,
                    **length,
                    "per_step/reward": r,
                    "per_step/success": r,
                    "per_step/unstable": 0.01,
                    "per_step/midpoint_error_cm": 3.0,
                    "per_step/heading_error_rad": 0.05,
                }
                for s, r in ((10240, 0.55), (20480, 0.6))
            ]
            (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
            out = plot.plot_run(tmp_path)
            assert out.stat().st_size > 1000
            assert seen["labels"] == [axis] * 3
            assert ("blow-ups" in seen["titles"][1]) == (axis == "episodes")
    finally:
        plt.Figure.savefig = original
