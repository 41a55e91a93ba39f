"""The control scheme (tiny hand, CPU): a constant residual action offsets the wrist's PD
target by ``action x action.wrist_std`` on top of the guidance, once per step; it never
accumulates into a velocity command that outruns the guidance. The fingers' targets are the
finger guidance's reference (closing once the hand arrives) plus the accumulated residual.
The control law does not depend on the physics: these run on the native backend."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import box_asset

from graspxl_jax.env import build_worlds, default_config, guidance, world_scene
from graspxl_jax.hands import resolve_hand
from graspxl_jax.scene.build import SceneConfig

STEPS = 150
OPEN_STEPS = 10  # world 2 opens its fingers at full action for these first steps


@pytest.fixture(scope="module")
def free_air_run():
    """One compiled rollout for the first two tests: the tiny hand in phase `fixed`, three
    worlds with one objective whose target is 10 cm back from the object along the heading
    (the hand meets nothing). World 0 acts 0; world 1 acts -1 on the wrist slide along the
    palm normal; world 2 acts -1 on every finger for `OPEN_STEPS` steps, then 0.

    Returns ``(cfg, scene, err, closing, targets, flag)``: per step ``(STEPS, 3)`` midpoint
    errors (cm), closing flags, ``(STEPS, 3, F)`` finger targets, and the observed closing
    flag (the last observation).
    """
    cfg = default_config("fixed")
    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    env = build_worlds(scene.hand, [box_asset()], 3, cfg, scene=scene, backend="native", threads=1)
    keys = jnp.stack([jax.random.split(jax.random.PRNGKey(0), 2)[1]] * 3)
    objective = jax.jit(env.reset)(keys).info["objective"]
    free_air = objective._replace(midpoint=objective.midpoint - 0.1 * objective.heading)
    slides = np.asarray(scene.index.wrist_actuator_ids[:3])
    fingers = np.asarray(scene.index.finger_actuator_ids)
    backward = jnp.zeros((3, env.action_size)).at[1, slides[0]].set(-1.0)
    opening = backward.at[2, fingers].set(-1.0)

    def run():
        def body(s, t):
            s = env.step(s, jnp.where(t < OPEN_STEPS, opening, backward))
            err = s.metrics["midpoint_error_cm"]
            return s, (err, s.info["closing"], s.info["targets"], s.obs)

        state = env.reset_to(keys, free_air)
        err, closing, targets, obs = jax.lax.scan(body, state, jnp.arange(STEPS))[1]
        return err, closing, targets[:, :, fingers], obs[:, :, -1]

    return (cfg, scene, *(np.asarray(x) for x in jax.jit(run)()))


@pytest.mark.xdist_group("env-control-free-air")  # the fixture compiles once
def test_a_constant_wrist_action_offsets_where_the_midpoint_settles(free_air_run):
    """Zero actions settle `guidance.press` (15 mm) past the target along the palm normal; a
    full backward action on the slides (hand frame: -x, against the palm normal) offsets that
    by `action.wrist_std` (5 mm), to 10 mm past it."""
    cfg, _, err, *_ = free_air_run
    assert cfg.guidance.press > cfg.action.wrist_std > 0
    err = err[:, :2]  # (STEPS, 2): worlds 0 and 1
    assert (err[0] > 25.0).all()  # 30 cm back along the heading at the start
    assert abs(err[-1, 0] - 100 * cfg.guidance.press) < 0.15, err[-5:]
    offset = 100 * (cfg.guidance.press - cfg.action.wrist_std)
    assert abs(err[-1, 1] - offset) < 0.15, err[-5:]
    assert np.ptp(err[-20:], axis=0).max() < 0.05  # settled, not drifting


@pytest.mark.xdist_group("env-control-free-air")
def test_the_finger_guidance_closes_once_the_hand_arrives_and_keeps_the_residual(
    free_air_run,
):
    """World 0 acts 0 on the fingers: closing starts when the midpoint comes within
    `close_distance` (before `close_latest`), the reference moves `guidance.finger_step` per
    step and the targets end at the closed pose. World 2 opens at full action for the first
    10 steps, then acts 0: its targets end that residual (10 x action.finger_std) short of the
    closed pose. (Off: the lift test.)"""
    cfg, scene, _, closing, targets, flag = free_air_run
    n = cfg.episode.grasp_steps
    closing, targets, flag = closing[:n], targets[:n], flag[:n]
    start = int(np.argmax(closing[:, 0]))
    assert 0 < start < cfg.guidance.close_latest * cfg.episode.grasp_steps  # arrived, then closed
    assert (closing[start:, 0] == 1).all() and (flag == closing).all()
    fingers = np.asarray(scene.index.finger_actuator_ids)
    lo, hi = scene.mj_model.actuator_ctrlrange[fingers].T
    closed = lo + cfg.guidance.closure * (hi - lo)  # the tiny hand's flexion ranges: far end high
    open_t = targets[start - 1, 0]
    steps = np.diff(targets[start - 1 :, 0], axis=0)
    assert steps.max() <= cfg.guidance.finger_step + 1e-6 and steps.min() >= -1e-6
    np.testing.assert_allclose(targets[-1, 0], closed, atol=1e-5)
    assert (open_t < closed - 0.5).all()
    residual = OPEN_STEPS * cfg.action.finger_std
    np.testing.assert_allclose(targets[-1, 2], closed - residual, atol=1e-5)


def test_the_lift_raises_the_target_in_phase_free_only():
    """Phase `free` with a lift: after grasp + hold the midpoint target rises by
    ``lift_height`` and the hand follows it (in free air); an object left at rest then costs
    its velocity relative to the rising target. Phase `fixed` has no lift."""
    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    cfg = default_config("free")
    e = cfg.episode
    e.grasp_steps, e.hold_steps, e.lift_steps = 40, 0, 20
    # MuJoCo's default: the box then lies perfectly still (at 10 MJX kicks it up ~0.2 mm every
    # ~9 steps, which this exact cost check would see).
    cfg.physics.impratio = 1.0
    cfg.guidance.fingers = False  # the tiny hand's midpoint (its fingertips) moves as it closes
    cfg.guidance.press = 0.0  # settle on the target itself
    env = build_worlds(scene.hand, [box_asset()], 1, cfg, scene=scene, backend="native", threads=1)
    keys = jax.random.split(jax.random.PRNGKey(0), 2)[1][None]
    objective = jax.jit(env.reset)(keys).info["objective"]
    free_air = objective._replace(midpoint=objective.midpoint - 0.1 * objective.heading)
    state = jax.jit(env.reset_to)(keys, free_air)
    zeros = jnp.zeros((1, env.action_size))

    def body(s, _):
        s = env.step(s, zeros)
        return s, (s.metrics["midpoint_error_cm"], s.metrics["reward/object_velocity"], s.obs)

    last, (err, obj_vel, obs) = jax.jit(lambda s: jax.lax.scan(body, s, None, length=70))(state)
    err, obj_vel = np.asarray(err)[:, 0], np.asarray(obj_vel)[:, 0]
    rate = e.lift_height / e.lift_steps / e.ctrl_dt  # m/s
    scale = cfg.reward.scales.object_velocity
    np.testing.assert_allclose(obj_vel[45:60], scale * rate**2, rtol=1e-3)  # box at rest
    assert abs(obj_vel[-1]) < 1e-6  # the target stopped at 20 cm up
    assert err[35:].max() < 6.0 and err[-1] < 0.5, err  # the hand follows the target up
    np.testing.assert_allclose(np.asarray(obs)[[39, 49, 59, 69], 0, -1], [0, 0.5, 1, 1], atol=1e-6)
    sites = jax.vmap(env.unwrapped.physics.readout)(last.pipeline_state).midpoint_sites[0]
    rise = float(sites.mean(0)[2] - (free_air.midpoint[0, 2]))
    assert abs(rise - e.lift_height) < 0.02
    # Without finger guidance the fingers never close, and the closing flag is not observed.
    fingers = np.asarray(scene.index.finger_actuator_ids)
    np.testing.assert_array_equal(
        last.info["targets"][:, fingers], state.info["targets"][:, fingers]
    )
    assert (
        env.observation_size
        == build_worlds(scene.hand, [box_asset()], 1, scene=scene).observation_size - 1
    )

    fixed = build_worlds(scene.hand, [box_asset()], 1, default_config("fixed"), scene=scene)
    assert float(guidance.lift(jnp.int32(1000), fixed.env.config)) == 0.0


def test_the_env_steps_its_model_at_the_configured_impratio(monkeypatch):
    """MuJoCo's friction stiffness comes from the env config (part of a run's identity), not
    from the scene: the model handed to every physics substep carries ``cfg.physics.impratio``, on
    both backends."""
    from mujoco import mjx

    from graspxl_jax.physics import mjx_backend

    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    seen = []

    def step(m, d):
        seen.append(float(m.opt.impratio))
        return d

    monkeypatch.setattr(mjx_backend.mjx, "step", step)
    data = mjx.make_data(scene.mjx_model)
    for ratio in (1.0, 18.0):
        cfg = default_config("free")
        cfg.physics.impratio = ratio
        env = build_worlds(scene.hand, [box_asset()], 1, cfg, scene=scene, backend="mjx").env
        env.physics.step(scene.mjx_model, data, data.ctrl, hold=False)
        native = build_worlds(scene.hand, [box_asset()], 1, cfg, scene=scene, backend="native").env
        assert [m.opt.impratio for m in native.physics.models] == [ratio]
    assert float(scene.mjx_model.opt.impratio) == 1.0
    assert seen == [1.0, 18.0]  # one trace of the substep scan per env
    assert default_config().physics.impratio > 1.0
