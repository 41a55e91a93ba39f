"""The control law as pure functions of one world: the lift of the midpoint target, the finger
guidance's reference, the wrist guidance's bias toward the objective, and the PD targets of
the fingers and the wrist they give with the policy's residual action.

Each takes the env config (`default_config`) where it needs settings; its Python-level
switches (phase, guidance on or off, frame) are fixed when the env's step is traced. Where the
guidance steers and how it grasps is data of the episode, a `Guide` in ``state.info["guide"]``.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from graspxl_jax import rotations as rot
from graspxl_jax.env.config import episode_steps
from graspxl_jax.env.objectives import Objective


class Guide(NamedTuple):
    """Where one episode's guidance steers and how it grasps: ``state.info["guide"]``.

    `GraspEnv`'s reset sets the objective's own (no shift, the objective's heading and roll,
    the closed pose of ``guidance.closure``, ``guidance.press``); a grasp plan
    (`graspxl_jax.env.plan_env.PlanWrapper`) edits it on the episode's first step. The
    metrics and rewards always measure the objective, never the guide.
    """

    shift: jax.Array  # (3,) m, added to the (lifted) objective midpoint the guidance steers to
    heading: jax.Array  # (3,) the target hand frame's x ...
    roll: jax.Array  # () ... and its roll (`rotations.heading_roll_frame`)
    closed: jax.Array  # (A,) the finger guidance's closed pose
    press: jax.Array  # () m, the wrist target past the guidance's along the palm normal


def own_guide(objective: Objective, closed: jax.Array, press: float) -> Guide:
    """The objective's own `Guide`: no shift, its heading and roll, the closed pose ``closed``
    ``(A,)`` and ``press`` (m)."""
    zero = jnp.zeros(3)
    return Guide(zero, objective.heading, objective.roll, jnp.asarray(closed), jnp.float32(press))


def steered(goal: Objective, guide: Guide) -> Objective:
    """What the wrist guidance steers to: ``goal`` (the objective, its midpoint lifted) with
    its midpoint moved by ``guide.shift`` and its heading and roll ``guide``'s."""
    midpoint = goal.midpoint + guide.shift
    return goal._replace(midpoint=midpoint, heading=guide.heading, roll=guide.roll)


def lift(t: jax.Array, cfg) -> jax.Array:
    """The midpoint target's rise (m) at step ``t``: ``()``.

    0 until grasp + hold, then over ``episode.lift_steps`` up to ``episode.lift_height`` (and
    held there): linearly, or with ``guidance.lift_profile`` "smooth" along the smoothstep
    ``3 s^2 - 2 s^3`` of the lift's fraction ``s`` (no speed jump at its start or end). Always 0
    in phase `fixed` (the object cannot rise) and without lift steps.

    Args:
      t: ``()`` int, the control step (1 after the first step).
      cfg: env config.
    """
    e = cfg.episode
    if e.lift_steps <= 0 or cfg.phase == "fixed":
        return jnp.zeros(())
    t0 = episode_steps(cfg, with_lift=False)
    s = jnp.clip((t - t0) / e.lift_steps, 0.0, 1.0)
    if cfg.guidance.lift_profile == "smooth":  # `check_config` allows "linear" too
        s = s * s * (3.0 - 2.0 * s)
    return e.lift_height * s


def finger_guidance(
    cfg,
    ref: jax.Array,
    closing: jax.Array,
    mid: jax.Array,
    goal_mid: jax.Array,
    t: jax.Array,
    closed: jax.Array,
    moving: jax.Array,
) -> tuple[jax.Array, jax.Array]:
    """The finger reference and the closing flag after step ``t``.

    Closing starts (and stays on) once the midpoint ``mid`` is within
    ``guidance.close_distance`` of ``goal_mid``, or from ``guidance.close_latest`` of the grasp
    steps on; the reference then moves at most ``guidance.finger_step`` per step toward
    ``closed`` (the actuators where ``moving``). Off (``guidance.fingers`` False): both unchanged.

    Args:
      cfg: env config.
      ref: ``(A,)`` the reference before this step (A finger actuators).
      closing: ``()`` 1.0 once closing, else 0.0.
      mid: ``(3,)`` the hand midpoint; goal_mid: ``(3,)`` its target.
      t: ``()`` int, this step.
      closed: ``(A,)`` the closed pose (`poses.grasp_targets`); moving: ``(A,)`` 1.0 where it
        closes, 0.0 where it holds.

    Returns:
      ``(A,)`` the reference and ``()`` the closing flag.
    """
    g = cfg.guidance
    if not g.fingers:
        return ref, closing
    near = jnp.linalg.norm(goal_mid - mid) < g.close_distance
    late = t >= g.close_latest * cfg.episode.grasp_steps
    closing = jnp.maximum(closing, (near | late).astype(jnp.float32))
    step = g.finger_step * closing * moving
    return ref + jnp.clip(closed - ref, -step, step), closing


def finger_targets(
    cfg,
    ref: jax.Array,
    prev_ref: jax.Array,
    prev_targets: jax.Array,
    action: jax.Array,
    finger_range: jax.Array,
) -> jax.Array:
    """The fingers' PD targets ``(A,)``: the guidance's reference ``ref`` plus the accumulated
    residual (the last targets ``prev_targets`` less the last reference ``prev_ref``) plus
    this step's ``action`` ``(A,)`` in [-1, 1] times ``action.finger_std``, clipped to
    ``finger_range`` ``(A, 2)`` (the residual's excess over the range is dropped, so that it
    never winds up)."""
    residual = prev_targets - prev_ref
    lo, hi = finger_range[:, 0], finger_range[:, 1]
    return jnp.clip(ref + residual + action * cfg.action.finger_std, lo, hi)


def wrist_guidance(
    frame: jax.Array,
    hinge_axes: jax.Array,
    mid: jax.Array,
    goal: Objective,
    pos_step: float,
    rot_step: float,
) -> jax.Array:
    """Wrist PD-target bias toward the objective: ``(6,)`` (slides, hinges).

    Translation: ``goal.midpoint`` minus the midpoint ``mid`` (the slides are world-aligned),
    at most ``pos_step`` long. Rotation: the rotation vector from the current hand frame to the
    goal's (heading and roll), mapped to the hinge chain through its world axes (damped least
    squares), at most ``rot_step`` long.

    Args:
      frame: ``(3, 3)`` the hand frame (columns: palm normal, y, z).
      hinge_axes: ``(3, 3)`` rows: world axes of the wrist's x, y, z hinges.
      mid: ``(3,)`` the hand midpoint.
      goal: the objective (its midpoint raised by the lift).
      pos_step: m; rot_step: rad.
    """
    dpos = goal.midpoint - mid
    dpos = dpos * jnp.minimum(1.0, pos_step / (jnp.linalg.norm(dpos) + 1e-9))
    target = rot.heading_roll_frame(goal.heading, goal.roll)
    err = rot.mat_to_rotvec(target @ frame.T)  # world frame
    axes = hinge_axes.T  # (3, 3) columns
    dq = jnp.linalg.solve(axes.T @ axes + 1e-3 * jnp.eye(3), axes.T @ err)
    dq = dq * jnp.minimum(1.0, rot_step / (jnp.linalg.norm(dq) + 1e-9))
    return jnp.concatenate([dpos, dq])


def wrist_targets(
    cfg,
    wrist_q: jax.Array,
    frame: jax.Array,
    hinge_axes: jax.Array,
    action: jax.Array,
    mid: jax.Array,
    goal: Objective,
    lift_step: jax.Array,
    wrist_range: jax.Array,
    press: jax.Array | float | None = None,
) -> jax.Array:
    """The wrist's PD targets ``(6,)``: current joints + this step's residual + guidance.

    The residual (``action`` ``(6,)`` in [-1, 1] times ``action.wrist_std``) is not
    accumulated: a constant action offsets the settled midpoint by action x std (the
    original's scheme); its translation is in the hand frame (``action.wrist_frame`` "hand")
    or the slides' own. The guidance (`wrist_guidance`) adds ``guidance.press`` along the palm
    normal; without it (ablation) the lift still raises the target, by ``lift_step`` ``()``.

    Args:
      cfg: env config.
      wrist_q: ``(6,)`` the wrist joints (slides, hinges).
      frame, hinge_axes, mid, goal: as `wrist_guidance`.
      lift_step: ``()`` m, the lift's rise over this step.
      wrist_range: ``(6, 2)`` the joints' ranges.
      press: m, the press along the palm normal (None: ``guidance.press``; the env passes
        its `Guide`'s, which a grasp plan edits).
    """
    g = cfg.guidance
    residual = action * cfg.action.wrist_std
    if cfg.action.wrist_frame == "hand":  # the frame of the observation's vectors
        residual = residual.at[:3].set(frame @ residual[:3])
    wrist = wrist_q + residual
    if g.wrist:
        palm_normal = frame[:, 0]  # the hand frame's x
        wrist = wrist + wrist_guidance(frame, hinge_axes, mid, goal, g.pos_step, g.rot_step)
        wrist = wrist.at[:3].add((g.press if press is None else press) * palm_normal)
    else:
        wrist = wrist.at[2].add(lift_step)
    return jnp.clip(wrist, wrist_range[:, 0], wrist_range[:, 1])
