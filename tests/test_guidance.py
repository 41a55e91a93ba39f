"""The control law's pure functions (`graspxl_jax.env.guidance`) on small hand-made arrays: the
lift, the wrist guidance, the finger guidance and the PD targets they give. No scene, no env."""

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import rodrigues

from graspxl_jax import rotations as rot
from graspxl_jax.env import Objective, default_config, guidance

A = 3  # finger actuators: one closing up, one closing down, one that holds
CLOSED = jnp.array([0.5, -0.5, 0.2])
MOVING = jnp.array([1.0, 1.0, 0.0])


def _cfg(phase="free", grasp=20, hold=5, lift=10):
    cfg = default_config(phase)
    cfg.episode.grasp_steps, cfg.episode.hold_steps, cfg.episode.lift_steps = grasp, hold, lift
    return cfg


def _goal(midpoint=(0.0, 0.0, 0.0), heading=(1.0, 0.0, 0.0), roll=0.0) -> Objective:
    h = np.asarray(heading, np.float64)
    return Objective(
        heading=jnp.asarray(h / np.linalg.norm(h), jnp.float32),
        roll=jnp.asarray(roll, jnp.float32),
        midpoint=jnp.asarray(midpoint, jnp.float32),
        graspable=jnp.ones(1),
    )


def _angle(a, b) -> float:
    """The rotation angle between two frames ``(3, 3)``."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


# -- lift ---------------------------------------------------------------------------------
def test_lift_is_zero_until_grasp_and_hold_then_linear_and_capped():
    cfg = _cfg()
    h = cfg.episode.lift_height
    lift = np.array([float(guidance.lift(jnp.int32(t), cfg)) for t in range(60)])
    np.testing.assert_array_equal(lift[: 20 + 5 + 1], 0.0)  # grasp + hold, and the step at 25
    np.testing.assert_allclose(lift[25:36], h * np.arange(11) / 10, rtol=1e-6)  # linear
    np.testing.assert_allclose(np.diff(lift[25:36]), h / 10, rtol=1e-5)
    np.testing.assert_allclose(lift[35:], h, rtol=1e-6)  # capped at lift_height


def test_smooth_lift_starts_and_ends_at_rest_and_reaches_the_same_height_on_the_same_step():
    cfg = _cfg()
    cfg.guidance.lift_profile = "smooth"
    h = cfg.episode.lift_height
    lift = np.array([float(guidance.lift(jnp.int32(t), cfg)) for t in range(60)])
    np.testing.assert_array_equal(lift[:26], 0.0)
    s = np.arange(11) / 10
    np.testing.assert_allclose(lift[25:36], h * (3 * s**2 - 2 * s**3), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(lift[35:], h, rtol=1e-6)
    speed = np.diff(lift[25:36])
    linear = h / 10
    # Speeds up from rest and slows down to it: the first and last of 10 steps rise 0.28 of a
    # linear step (3 s^2 - 2 s^3 at s = 0.1), the middle ones up to 1.5 of it.
    np.testing.assert_allclose(speed[[0, -1]], 0.28 * linear, rtol=1e-3)
    assert (np.diff(speed[:5]) > 0).all() and (np.diff(speed[5:]) < 0).all()
    assert speed.max() == pytest.approx(1.5 * linear, rel=0.02)


def test_an_unknown_lift_profile_is_refused():
    from graspxl_jax.env.config import check_config

    cfg = _cfg()
    cfg.guidance.lift_profile = "cubic"
    with pytest.raises(ValueError, match="lift_profile"):
        check_config(cfg)


@pytest.mark.parametrize(("phase", "lift"), [("fixed", 10), ("free", 0)])
def test_no_lift_in_phase_fixed_or_without_lift_steps(phase, lift):
    cfg = _cfg(phase, lift=lift)
    for t in (0, 25, 30, 1000):
        assert float(guidance.lift(jnp.int32(t), cfg)) == 0.0


# -- wrist guidance -----------------------------------------------------------------------
@pytest.mark.parametrize("offset", [(0.01, -0.02, 0.005), (0.3, 0.2, -0.1), (0.0, 0.0, -0.06)])
def test_wrist_translation_points_at_the_target_capped_at_pos_step(offset):
    cfg = default_config()
    g = cfg.guidance
    mid = jnp.array([0.1, -0.2, 0.6])
    goal = _goal(midpoint=mid + jnp.asarray(offset), heading=(1.0, 2.0, -1.0), roll=0.3)
    frame = rot.heading_roll_frame(goal.heading, goal.roll)
    bias = np.asarray(guidance.wrist_guidance(frame, jnp.eye(3), mid, goal, g.pos_step, 0.1))
    d = np.asarray(goal.midpoint - mid, np.float64)
    want = d * min(1.0, g.pos_step / np.linalg.norm(d))
    np.testing.assert_allclose(bias[:3], want, atol=1e-6)
    assert np.linalg.norm(bias[:3]) <= g.pos_step + 1e-6
    np.testing.assert_allclose(bias[3:], 0.0, atol=1e-6)  # the frame is at its target already


def _tilted(tilt: float, roll: float):
    """The current frame (heading ``(1, 1, 0)``, roll 0.2) and a goal tilted by ``tilt`` rad
    about the frame's z and rolled by ``roll`` more."""
    frame = rot.heading_roll_frame(jnp.array([0.6, 0.8, 0.0]), jnp.asarray(0.2))
    heading = rodrigues(tilt * np.asarray(frame[:, 2])) @ np.asarray(frame[:, 0])
    goal = _goal(heading=heading, roll=0.2 + roll)
    return frame, goal


@pytest.mark.parametrize(("tilt", "roll"), [(0.3, 0.25), (0.05, 0.0), (0.0, -0.04), (1.2, 0.5)])
def test_wrist_rotation_turns_the_frame_toward_the_target_capped_at_rot_step(tilt, roll):
    """Hinge axes along the world's: the hinge bias is a rotation vector; one step of it
    reduces the angle to the goal frame by its length (or reaches the goal), never more than
    ``rot_step``."""
    g = default_config().guidance
    frame, goal = _tilted(tilt, roll)
    target = rot.heading_roll_frame(goal.heading, goal.roll)
    mid = jnp.zeros(3)
    bias = np.asarray(guidance.wrist_guidance(frame, jnp.eye(3), mid, goal, 0.05, g.rot_step))
    np.testing.assert_allclose(bias[:3], 0.0, atol=1e-7)
    step = np.linalg.norm(bias[3:])
    before = _angle(frame, target)
    after = _angle(rodrigues(bias[3:]) @ np.asarray(frame, np.float64), target)
    assert step <= g.rot_step * (1 + 1e-5)
    if before > g.rot_step:
        assert step == pytest.approx(g.rot_step, rel=1e-4)
        assert after == pytest.approx(before - g.rot_step, abs=1e-3)
    else:
        assert step == pytest.approx(before, rel=2e-3)  # the damping's 1e-3
        assert after < 1e-3 * before + 1e-5


# -- finger guidance ----------------------------------------------------------------------
def _fingers(cfg, ref, closing, distance, t):
    """`finger_guidance` with the midpoint ``distance`` (m) from its target."""
    mid, goal_mid = jnp.zeros(3), jnp.array([distance, 0.0, 0.0])
    ref, closing = guidance.finger_guidance(
        cfg, jnp.asarray(ref), jnp.asarray(closing), mid, goal_mid, jnp.int32(t), CLOSED, MOVING
    )
    return np.asarray(ref), float(closing)


def test_fingers_stay_open_while_far_and_early():
    cfg = default_config()
    ref, closing = _fingers(cfg, np.zeros(A), 0.0, 0.1, t=1)
    np.testing.assert_array_equal(ref, 0.0)
    assert closing == 0.0


@pytest.mark.parametrize(("distance", "t"), [(0.02, 1), (0.1, 80), (0.1, 99)])
def test_fingers_start_closing_when_near_or_late(distance, t):
    """Near: within ``close_distance`` (3 cm); late: from ``close_latest`` (0.8) of the 100
    grasp steps on. The reference moves one ``finger_step`` toward the closed pose, the
    holding actuator not at all."""
    cfg = default_config()
    step = cfg.guidance.finger_step
    ref, closing = _fingers(cfg, np.zeros(A), 0.0, distance, t)
    assert closing == 1.0
    np.testing.assert_allclose(ref, [step, -step, 0.0], rtol=1e-6)


def test_fingers_keep_closing_at_most_one_step_per_step_and_stop_at_the_closed_pose():
    cfg = default_config()
    step = cfg.guidance.finger_step
    ref, closing = np.zeros(A), 1.0  # closing from an earlier step, now far and early
    refs = [ref]
    for _ in range(40):
        ref, closing = _fingers(cfg, ref, closing, 0.1, t=1)
        assert closing == 1.0
        refs.append(ref)
    moves = np.abs(np.diff(np.array(refs), axis=0))
    assert moves.max() <= step + 1e-6
    np.testing.assert_allclose(ref, [0.5, -0.5, 0.0], atol=1e-6)  # closed, no overshoot


def test_fingers_stay_open_without_finger_guidance():
    cfg = default_config()
    cfg.guidance.fingers = False
    ref, closing = _fingers(cfg, np.zeros(A), 0.0, 0.0, t=99)  # near and late
    np.testing.assert_array_equal(ref, 0.0)
    assert closing == 0.0


# -- PD targets ---------------------------------------------------------------------------
def test_finger_targets_keep_the_residual_and_clip_to_the_range():
    cfg = default_config()
    std = cfg.action.finger_std
    rng = jnp.array([[-1.0, 1.0]] * A)
    ref, prev_ref, prev = jnp.full(A, 0.1), jnp.zeros(A), jnp.array([0.05, -0.02, 0.95])
    out = guidance.finger_targets(cfg, ref, prev_ref, prev, jnp.array([1.0, 0.0, 1.0]), rng)
    np.testing.assert_allclose(out, [0.15 + std, 0.08, 1.0], rtol=1e-6)  # the last clipped


def test_wrist_targets_residual_frame_press_and_the_lift_without_guidance():
    cfg = default_config("free")
    frame = rot.heading_roll_frame(jnp.array([0.0, 0.0, -1.0]), jnp.asarray(0.0))  # palm down
    wrist_q, rng = jnp.zeros(6), jnp.array([[-10.0, 10.0]] * 6)
    mid = jnp.array([0.0, 0.0, 0.5])
    goal = _goal(midpoint=mid, heading=(0.0, 0.0, -1.0))  # at the target: no guidance bias
    action = jnp.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    args = (wrist_q, frame, jnp.eye(3), action, mid, goal, jnp.asarray(0.004), rng)
    std, press = cfg.action.wrist_std, cfg.guidance.press
    # Hand frame: action x is the palm normal (down); the press pushes along it too.
    out = np.asarray(guidance.wrist_targets(cfg, *args))
    np.testing.assert_allclose(out, [0, 0, -(std + press), 0, 0, 0], atol=1e-6)
    cfg.action.wrist_frame = "world"
    out = np.asarray(guidance.wrist_targets(cfg, *args))
    np.testing.assert_allclose(out, [std, 0, -press, 0, 0, 0], atol=1e-6)
    # Without guidance: the residual, plus the lift's step on the z slide.
    cfg.guidance.wrist = False
    out = np.asarray(guidance.wrist_targets(cfg, *args))
    np.testing.assert_allclose(out, [std, 0, 0.004, 0, 0, 0], atol=1e-6)
    # Clipped to the joints' ranges.
    tight = jnp.array([[-0.001, 0.001]] * 6)
    out = np.asarray(guidance.wrist_targets(cfg, *args[:-1], tight))
    np.testing.assert_allclose(out, [0.001, 0, 0.001, 0, 0, 0], atol=1e-7)
