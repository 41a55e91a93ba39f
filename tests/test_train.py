"""Unit tests of the training package that need no PPO compile: the curriculum plan and its
weights, config overrides, the auto-reset wrapper, the JAX compatibility shim, checkpoints."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.base import Env, State
from brax.training.acme import running_statistics
from helpers import box_asset

from graspxl_jax.config import apply_overrides, env_config, train_config
from graspxl_jax.env import REWARD_SCALES, episode_steps
from graspxl_jax.errors import CheckpointError, GraspXLError
from graspxl_jax.train import checkpoint as ckpt
from graspxl_jax.train import plan_chunks, train, wrap_for_training
from graspxl_jax.train.compat import device_put_replicated
from graspxl_jax.train.config import evaluates, steps_per_update
from graspxl_jax.train.run import COMPILE_S, CompileClock, out_of_time

pytestmark = pytest.mark.xdist_group("train")


def _small(cfg, total, chunk, fraction=0.8):
    return apply_overrides(
        cfg,
        [
            f"total_steps={total}",
            f"curriculum.chunk_steps={chunk}",
            f"curriculum.fixed_fraction={fraction}",
            "ppo.num_envs=8",
            "ppo.batch_size=8",
            "ppo.num_minibatches=2",
            "ppo.unroll_length=4",
        ],
    )


def test_curriculum_switches_phase_and_weights():
    cfg = _small(train_config("mano"), total=640, chunk=64)
    chunks = plan_chunks(cfg)
    assert steps_per_update(cfg) == 64
    assert [c.phase for c in chunks] == ["fixed"] * 8 + ["free"] * 2
    assert [c.first_of_phase for c in chunks] == [True] + [False] * 7 + [True, False]
    assert chunks[-1].end == 640 and all(c.steps == 64 for c in chunks)
    assert [c.start for c in chunks] == [64 * i for i in range(10)]
    fixed, free = env_config(cfg, "fixed"), env_config(cfg, "free")
    assert fixed.phase == "fixed" and free.phase == "free"
    assert fixed.reward.scales.to_dict() == REWARD_SCALES["fixed"]
    assert free.reward.scales.to_dict() == REWARD_SCALES["free"]
    # Goal-heavy, then grasp-heavy: objective weights drop, force weights and the object
    # velocity penalty grow.
    assert abs(free.reward.scales.heading) < abs(fixed.reward.scales.heading)
    assert free.reward.scales.force_graspable > fixed.reward.scales.force_graspable
    assert free.reward.scales.object_velocity < fixed.reward.scales.object_velocity == 0
    assert free.reward.scales.object_spin < fixed.reward.scales.object_spin == 0
    # Phase `free` trains with the lift it is evaluated on; phase `fixed` has none.
    assert episode_steps(fixed) == fixed.episode.grasp_steps + fixed.episode.hold_steps
    assert episode_steps(free) == episode_steps(fixed, with_lift=True) == 100 + 30 + 50
    # Env overrides reach both phases; reward overrides only their phase.
    apply_overrides(cfg, ["env.episode.grasp_steps=7", "reward.free.midpoint=-3"])
    assert env_config(cfg, "fixed").episode.grasp_steps == 7
    assert env_config(cfg, "free").episode.grasp_steps == 7
    assert env_config(cfg, "free").reward.scales.midpoint == -3
    assert env_config(cfg, "fixed").reward.scales.midpoint == REWARD_SCALES["fixed"]["midpoint"]


def test_networks_clip_normalised_observations():
    """With ``obs_clip`` the policy sees normalised observations clipped to +-clip: beyond it
    an input changes nothing (a feature that was constant so far has a std of 1e-6)."""
    net_cfg = train_config("mano").network
    out = {}
    for clip in (10.0, 0.0):
        with net_cfg.unlocked():
            net_cfg.obs_clip = clip
        normalizer, policy, _ = ckpt.params_template(net_cfg, 3, 2)
        net = ckpt.network_factory(net_cfg)(
            3, 2, preprocess_observations_fn=running_statistics.normalize
        )
        obs = jnp.array([[0.5, v, -1.0] for v in (10.0, 50.0, -50.0)])
        out[clip] = net.policy_network.apply(normalizer, policy, obs)
    np.testing.assert_array_equal(out[10.0][0], out[10.0][1])
    assert not np.allclose(out[10.0][0], out[10.0][2])
    assert not np.allclose(out[0.0][0], out[0.0][1])


def _untrained_logits(net_cfg, obs) -> np.ndarray:
    """The freshly initialised policy's outputs ``(N, 12)`` (6 means, 6 raw stds) on ``obs``
    ``(N, 20)``."""
    normalizer, policy, _ = ckpt.params_template(net_cfg, 20, 6)
    net = ckpt.network_factory(net_cfg)(
        20, 6, preprocess_observations_fn=running_statistics.normalize
    )
    return np.asarray(net.policy_network.apply(normalizer, policy, obs))


def test_the_first_policy_acts_near_zero_with_a_small_output_scale():
    """``policy_output_scale`` 0.01: the untrained policy's mean actions are ~0 (the env's
    guidance alone) and its std softplus(0) + 0.001 everywhere; Brax's own init (1.0) gives
    random means of order 0.1-1 that the finger residual would accumulate."""
    obs = jax.random.normal(jax.random.PRNGKey(1), (64, 20))
    spread = {}
    for scale in (0.01, 1.0):
        net_cfg = train_config("mano").network
        net_cfg.policy_output_scale = scale
        logits = _untrained_logits(net_cfg, obs)
        mean, raw_std = logits[:, :6], logits[:, 6:]
        spread[scale] = np.abs(mean).max(), np.abs(raw_std).max()
    assert max(spread[0.01]) < 0.03
    assert spread[1.0][0] > 0.3


def test_policy_init_std_sets_the_first_action_std():
    """``network.policy_init_std``: the untrained policy's pre-tanh std starts at that value
    in every state to within the 0.01-scaled kernel's spread (Brax's tanh-normal std is
    softplus(raw) + 0.001), its means still ~0;
    None keeps softplus(0) + 0.001; a std Brax's floor cannot reach is a clear error."""
    obs = jax.random.normal(jax.random.PRNGKey(1), (64, 20))
    for init_std, expected in ((0.2, 0.2), (None, float(jax.nn.softplus(0.0)) + 0.001)):
        net_cfg = train_config("mano").network
        net_cfg.policy_init_std = init_std
        logits = _untrained_logits(net_cfg, obs)
        std = np.asarray(jax.nn.softplus(logits[:, 6:])) + 0.001
        np.testing.assert_allclose(std, expected, atol=0.015)  # the 0.01-scaled kernel
        assert np.abs(logits[:, :6]).max() < 0.03
    net_cfg = train_config("mano").network
    net_cfg.policy_init_std = 0.0
    with pytest.raises(GraspXLError, match="policy_init_std"):
        ckpt.params_template(net_cfg, 20, 6)


def test_plan_rounds_up_and_keeps_both_phases():
    cfg = _small(train_config("mano"), total=100, chunk=50)  # chunk -> 64, total -> 128
    assert [(c.phase, c.steps) for c in plan_chunks(cfg)] == [("fixed", 64), ("free", 64)]
    one = _small(train_config("mano"), total=64, chunk=64, fraction=1.0)
    assert [c.phase for c in plan_chunks(one)] == ["fixed"]
    with pytest.raises(GraspXLError, match="multiple of ppo.num_envs"):
        plan_chunks(apply_overrides(train_config("mano"), ["ppo.num_envs=3"]))


def test_overrides_are_typed_and_checked():
    cfg = train_config("shadow")
    apply_overrides(
        cfg,
        [
            "ppo.learning_rate=3e-4",
            "network.policy_hidden_layer_sizes=(64,64)",
            "ppo.learning_rate_schedule=None",
            "ppo.normalize_observations=false",
        ],
    )
    assert cfg.ppo.learning_rate == 3e-4
    assert cfg.network.policy_hidden_layer_sizes == (64, 64)
    assert cfg.ppo.learning_rate_schedule is None and cfg.ppo.normalize_observations is False
    assert train_config("faive").ppo.num_envs == 2048
    for bad, match in [
        ("ppo.nope=1", "unknown key"),
        ("ppo.num_envs", "key=value"),
        ("ppo.num_envs='many'", "ppo.num_envs"),
    ]:
        with pytest.raises(GraspXLError, match=match):
            apply_overrides(cfg, [bad])


class _CountingEnv(Env):
    """A batched toy env: ``info['t']`` counts steps, ``info['objective']`` is set at reset."""

    def reset(self, rng):
        n = rng.shape[0]
        info = dict(objective=jnp.arange(n, dtype=jnp.float32), t=jnp.zeros(n))
        return State(
            jnp.zeros((n, 1)),
            jnp.zeros((n, 2)),
            jnp.zeros(n),
            jnp.zeros(n),
            dict(m=jnp.zeros(n)),
            info,
        )

    def step(self, state, action):
        info = dict(state.info, t=state.info["t"] + 1, objective=state.info["objective"] + 100)
        done = (action[:, 0] > 0).astype(jnp.float32)
        return state.replace(obs=state.obs + 1, done=done, metrics=dict(m=info["t"]), info=info)

    @property
    def observation_size(self):
        return 2

    @property
    def action_size(self):
        return 1

    @property
    def backend(self):
        return "toy"


def test_auto_reset_restores_env_info():
    env = wrap_for_training(_CountingEnv(), episode_length=3, action_repeat=1)
    s = env.reset(jax.random.split(jax.random.PRNGKey(0), 2))
    s0_objective = np.asarray(s.info["objective"])
    a_go, a_end = jnp.array([[-1.0], [-1.0]]), jnp.array([[1.0], [-1.0]])
    s = env.step(s, a_go)
    s = env.step(s, a_end)  # world 0 ends (env done); world 1 goes on
    assert s.done.tolist() == [1.0, 0.0]
    assert s.info["t"].tolist() == [0.0, 2.0]  # restored vs carried
    np.testing.assert_allclose(s.info["objective"], s0_objective + [0, 200])
    assert s.obs.tolist() == [[0, 0], [2, 2]]
    s = env.step(s, a_go)  # world 1 hits the time limit
    assert s.done.tolist() == [0.0, 1.0] and s.info["truncation"].tolist() == [0.0, 1.0]
    assert s.info["t"].tolist() == [1.0, 0.0] and s.info["steps"].tolist() == [1, 3]
    with pytest.raises(ValueError, match="randomization_fn"):
        wrap_for_training(_CountingEnv(), 3, 1, randomization_fn=lambda s: s)


def _replicated_tree():
    return dict(a=jnp.arange(3.0), b=np.int32(4), c=(jnp.ones((2, 2), jnp.bfloat16),))


def test_device_put_replicated_shim_stacks_one_copy_per_device():
    tree = _replicated_tree()
    devices = jax.local_devices()[:1]
    out = device_put_replicated(tree, devices)
    for got, x in zip(jax.tree.leaves(out), jax.tree.leaves(tree), strict=True):
        assert got.shape == (len(devices), *np.shape(x)) and got.dtype == jnp.asarray(x).dtype
        np.testing.assert_array_equal(np.asarray(got[0], np.float32), np.asarray(x, np.float32))
    with pytest.raises(ValueError):
        device_put_replicated(tree, [])


@pytest.mark.allowed_skip  # a JAX without the reference: nothing to compare with
def test_device_put_replicated_shim_matches_jax():
    tree = _replicated_tree()
    out = device_put_replicated(tree, jax.local_devices()[:1])
    # JAX's own, where this JAX still has it: deprecated (absent from the public namespace in
    # 0.10), removed in 0.12, which pyproject.toml allows. `jax._src.api` itself stays.
    reference = getattr(pytest.importorskip("jax._src.api"), "device_put_replicated", None)
    if reference is None:
        pytest.skip(f"jax {jax.__version__} has no device_put_replicated to compare with")
    ref = reference(tree, jax.local_devices()[:1])
    for got, want in zip(jax.tree.leaves(out), jax.tree.leaves(ref), strict=True):
        assert got.shape == want.shape and got.dtype == want.dtype
        np.testing.assert_array_equal(np.asarray(got, np.float32), np.asarray(want, np.float32))


def test_params_restore_by_name_and_shape_errors(tmp_path):
    from brax.training import checkpoint as brax_ckpt

    cfg = train_config("mano")
    template = ckpt.params_template(cfg.network, 10, 3)
    saved = jax.tree.map(lambda x: np.asarray(x) + 1, template)
    net = brax_ckpt.network_config(10, 3, True, ckpt.network_factory(cfg.network))
    brax_ckpt.save(tmp_path, 7, saved, net, ckpt.BRAX_CONFIG)
    back = ckpt.load_params(tmp_path / f"{7:012d}", template)
    for got, want in zip(jax.tree.leaves(back), jax.tree.leaves(saved), strict=True):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(CheckpointError, match="shape"):
        ckpt.load_params(tmp_path / f"{7:012d}", ckpt.params_template(cfg.network, 11, 3))
    with pytest.raises(CheckpointError, match="cannot read"):
        ckpt.load_params(tmp_path / "nothing", template)


def test_commit_replaces_a_leftover_chunk_directory(tmp_path):
    """A kill after the move but before the run manifest's update (or an old run's empty
    folders) leaves a directory at the target; the retrained chunk replaces it."""
    run, brax_dir = tmp_path / "run", tmp_path / "run" / "tmp"
    stale = ckpt.chunk_dir(run, 64)
    (stale / "d").mkdir(parents=True)
    (stale / "old.bin").write_bytes(b"x")
    (brax_dir / "000000000064").mkdir(parents=True)
    (brax_dir / "000000000064" / "params.bin").write_bytes(b"new")
    target = ckpt.commit_chunk(run, brax_dir, 64, {"step": 64})
    assert target == stale
    assert sorted(p.name for p in target.iterdir()) == [ckpt.CHUNK_MANIFEST, "params.bin"]
    assert not any(brax_dir.iterdir())


def test_a_committed_chunk_whose_files_changed_is_refused(tmp_path):
    """The chunk manifest records each file's size and sha256 at commit; a file cut short, one
    with a byte changed and one removed are each refused by name before orbax reads them (its
    reader threads would print tracebacks after the error)."""
    run, brax_dir = tmp_path / "run", tmp_path / "run" / "tmp"
    (brax_dir / "000000000064" / "d").mkdir(parents=True)
    (brax_dir / "000000000064" / "d" / "a").write_bytes(b"0123456789")
    (brax_dir / "000000000064" / ckpt.BRAX_CONFIG).write_text("{}")
    target = ckpt.commit_chunk(run, brax_dir, 64, {"step": 64})
    manifest = ckpt.check_chunk(target)
    assert manifest["step"] == 64 and manifest["files"]["d/a"][0] == 10
    data = target / "d" / "a"
    data.write_bytes(b"01234")
    with pytest.raises(CheckpointError, match=r"d/a has 5 bytes, 10 when written"):
        ckpt.check_chunk(target)
    with pytest.raises(CheckpointError, match=r"cannot read the params .* d/a has 5 bytes"):
        ckpt.load_params(target, None)
    data.write_bytes(b"0123456780")
    with pytest.raises(CheckpointError, match="d/a differs from the file written"):
        ckpt.check_chunk(target)
    data.unlink()
    with pytest.raises(CheckpointError, match="d/a is missing"):
        ckpt.check_chunk(target)


def test_eval_every_k_chunks_and_at_each_phase_end():
    cfg = _small(train_config("mano"), total=640, chunk=64)  # 8 fixed + 2 free chunks
    chunks = plan_chunks(cfg)
    assert all(evaluates(chunks, c, 1) for c in chunks)
    assert [c.index for c in chunks if evaluates(chunks, c, 3)] == [2, 5, 7, 8, 9]
    with pytest.raises(GraspXLError, match="eval_every"):
        plan_chunks(apply_overrides(cfg, ["curriculum.eval_every=0"]))


def test_eval_every_is_not_part_of_a_runs_identity():
    """A run may be resumed with another eval frequency (it does not change the training)."""
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.train.run import run_identity

    objects, spec = [("box", box_asset())], resolve_hand("mano")
    a = run_identity(_small(train_config("mano"), 128, 64), spec, objects)
    b = run_identity(
        apply_overrides(_small(train_config("mano"), 128, 64), ["curriculum.eval_every=4"]),
        spec,
        objects,
    )
    assert a == b and "eval_every" not in a["config"]["curriculum"]


def test_runs_made_before_a_config_key_existed_resume():
    """A stored config that lacks a key (a run from an older version) matches at the default;
    a stored non-default value or a key this version lacks does not."""
    import copy

    from graspxl_jax.config import read_config, scene_config
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.scene.build import SceneConfig
    from graspxl_jax.train.run import resume_diffs, run_identity

    cfg = _small(train_config("mano"), 128, 64)
    identity = run_identity(cfg, resolve_hand("mano"), [("box", box_asset())])
    older = copy.deepcopy(identity)
    del older["config"]["log_every_steps"]
    del older["config"]["scene"]  # runs before the scene was stored: the default physics
    assert resume_diffs(older, identity) == []
    assert scene_config(read_config(older["config"])) == SceneConfig()
    changed = copy.deepcopy(identity)
    changed["config"]["log_every_steps"] = 5
    assert any("log_every_steps" in d for d in resume_diffs(changed, identity))
    changed["config"]["scene"]["table_friction"] = 2.0
    assert any("scene.table_friction" in d for d in resume_diffs(changed, identity))
    # Keys whose default changed behaviour read back at the old behaviour's value in a config
    # stored before versions (version 0: the migration sets them).
    legacy = copy.deepcopy(older)
    del legacy["config"]["version"]
    del legacy["config"]["network"]["obs_clip"]
    del legacy["config"]["network"]["policy_output_scale"]
    for scales in legacy["config"]["reward"].values():
        del scales["object_spin"]
    del legacy["config"]["env"]["physics"]["impratio"]
    del legacy["config"]["env"]["guidance"]["fingers"]
    del legacy["config"]["env"]["action"]["wrist_frame"]
    back = read_config(legacy["config"])
    assert back.network.obs_clip == 0.0
    assert back.network.policy_output_scale == 1.0 != cfg.network.policy_output_scale
    assert back.env.physics.impratio == 1.0 != cfg.env.physics.impratio
    assert not back.env.guidance.fingers and cfg.env.guidance.fingers
    assert back.env.action.wrist_frame == "world" != cfg.env.action.wrist_frame
    assert back.reward.free.object_spin == back.reward.free.object_velocity == -1.5
    assert any("obs_clip" in d for d in resume_diffs(legacy, identity))
    newer = copy.deepcopy(identity)
    newer["config"]["from_the_future"] = 1
    with pytest.raises(CheckpointError, match="from_the_future"):
        resume_diffs(newer, identity)


def test_resume_refuses_a_mismatched_or_missing_run(tmp_path):
    cfg = _small(train_config("mano"), total=128, chunk=64)
    objects = [("box", box_asset())]
    with pytest.raises(CheckpointError, match="missing file"):
        train(cfg, objects, tmp_path / "none", resume=True, progress=False)
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.train.run import run_identity

    run = tmp_path / "run"
    run.mkdir()
    identity = run_identity(cfg, resolve_hand("mano"), objects)
    ckpt.write_json_atomic(run / ckpt.RUN_MANIFEST, dict(identity=identity, checkpoints=[]))
    other = apply_overrides(train_config("mano"), ["ppo.learning_rate=1e-3"])
    _small(other, total=128, chunk=64)
    with pytest.raises(CheckpointError, match="learning_rate"):
        train(other, objects, run, resume=True, progress=False)
    with pytest.raises(CheckpointError, match="hand"):
        train(_small(train_config("allegro"), 128, 64), objects, run, resume=True, progress=False)
    with pytest.raises(CheckpointError, match="already holds a run"):
        train(cfg, objects, run, progress=False)
    (run / ckpt.RUN_MANIFEST).write_text("{not json")
    with pytest.raises(CheckpointError, match="corrupt"):
        train(cfg, objects, run, resume=True, progress=False)
    ckpt.write_json_atomic(
        run / ckpt.RUN_MANIFEST, dict(identity=identity, checkpoints=[f"{64:012d}"])
    )
    with pytest.raises(CheckpointError, match="listed but missing"):
        train(cfg, objects, run, resume=True, progress=False)
    assert json.loads((run / ckpt.RUN_MANIFEST).read_text())["checkpoints"] == [f"{64:012d}"]


def test_time_budget_stops_between_chunks():
    assert not out_of_time(500.0, [], 60.0)  # the first chunk always runs
    assert not out_of_time(100.0, [50.0], 160.0)  # 150 s <= 160 s: one more
    assert out_of_time(100.0, [70.0], 160.0)  # 170 s > 160 s: stop
    # The slowest chunk sets the pace (durations come with their compile time taken out).
    assert not out_of_time(100.0, [40.0, 20.0, 30.0], 140.0)
    assert out_of_time(100.0, [10.0, 50.0, 30.0], 140.0)
    assert not out_of_time(1e6, [1e6], None)  # no budget
    # A chunk of a phase new to the process also compiles its env.
    assert out_of_time(100.0, [10.0, 20.0], 120.0 + COMPILE_S - 1, compiles=True)
    assert not out_of_time(100.0, [10.0, 20.0], 120.0 + COMPILE_S, compiles=True)
    assert not out_of_time(0.0, [], 1.0, compiles=True)  # the process's first chunk runs


def test_compile_clock_counts_compiles_while_open():
    x = jnp.arange(7.0)
    with CompileClock() as clock:
        jax.jit(lambda v: jnp.cumsum(v) * 3.0)(x).block_until_ready()
    counted = clock.seconds
    assert counted > 0
    jax.jit(lambda v: jnp.cumprod(v) - 1.0)(x).block_until_ready()  # closed: not counted
    assert clock.seconds == counted


def test_an_object_whose_scene_fails_is_left_out_of_the_run(tmp_path, monkeypatch, capsys):
    import dataclasses

    from graspxl_jax.train import run as train_run

    cfg = _small(train_config("mano"), total=128, chunk=64)
    good = box_asset("good")
    # MuJoCo refuses a body whose principal moments break the triangle inequality.
    lopsided = dataclasses.replace(box_asset("lopsided"), inertia=np.array([1e-5, 1e-5, 1e-3]))
    built = []

    class Built(Exception):
        pass

    def build_worlds(hand, assets, *args, **kwargs):
        built.extend(a.name for a in assets)
        raise Built

    monkeypatch.setattr(train_run, "build_worlds", build_worlds)
    objects = [("lopsided.obj", lopsided), ("good.obj", good)]
    with pytest.raises(Built):
        train(cfg, objects, tmp_path / "run", progress=False)
    assert built == ["good"]  # the chunk's worlds hold the buildable object alone
    manifest = json.loads((tmp_path / "run" / ckpt.RUN_MANIFEST).read_text())
    assert [o["source"] for o in manifest["identity"]["objects"]] == ["good.obj"]
    (refused,) = manifest["refused_objects"]
    assert refused["source"] == "lopsided.obj" and refused["status"] == "scene"
    assert "MuJoCo cannot compile the scene with object 'lopsided'" in refused["reason"]
    assert "skipped lopsided.obj: its scene fails" in capsys.readouterr().err
    # The same objects resume the same run: its identity lists the kept ones.
    with pytest.raises(Built):
        train(cfg, objects, tmp_path / "run", resume=True, progress=False)
    with pytest.raises(GraspXLError, match="no training object's scene builds"):
        train(cfg, objects[:1], tmp_path / "none", progress=False)
    assert not (tmp_path / "none").exists()
