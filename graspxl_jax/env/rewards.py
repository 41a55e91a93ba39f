"""Reward terms and the step's metrics of GraspXL as pure functions of `Features` (one world).

Every term is returned unscaled in a dict; the env multiplies by ``cfg.reward.scales`` and logs
each as ``metrics["reward/<name>"]``. Signs live in the scales (penalties have negative scales).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from graspxl_jax.env.features import Features

GRAVITY = 9.81


def anatomy_cost(finger_q: jax.Array, twist_mask: jax.Array, abduction_mask: jax.Array):
    """Our anatomy prior for the human hand: penalise twist and abduction magnitudes.

    A human finger barely twists about its bone and abducts only a little; squared angles of
    those DoFs (masks ``(J,)``) keep poses natural. Not the original's term (that one is MANO-
    specific); see docs/design.md.
    """
    return (twist_mask * finger_q**2).sum() + 0.25 * (abduction_mask * finger_q**2).sum()


def reward_terms(
    f: Features,
    mass: jax.Array,
    fingertip_link: jax.Array,
    cfg,
    anatomy: jax.Array,
    goal_vel: jax.Array,
) -> dict[str, jax.Array]:
    """Unscaled reward terms for one step.

    Args:
      f: the step's features.
      mass: ``()`` object mass (kg): forces are capped at ``cfg.reward.force_cap`` x its weight.
      fingertip_link: ``(L,)`` bool: fingertip links weigh ``cfg.reward.fingertip_weight`` in the
        distance terms.
      cfg: env config.
      anatomy: ``()`` anatomy cost (0 for robot hands).
      goal_vel: ``(3,)`` the midpoint target's velocity (m/s): zero, or upward in the lift.
        ``object_velocity`` is the object's linear velocity relative to it, so that an
        object carried up with the target costs nothing; ``object_spin`` its angular velocity.
        Both squared speeds saturate at ``cfg.reward.object_speed_cap`` (m/s) and
        ``cfg.reward.object_spin_cap`` (rad/s) squared where those are > 0.
    """
    cap = cfg.reward.force_cap * mass * GRAVITY
    w = jnp.where(fingertip_link, cfg.reward.fingertip_weight, 1.0)
    w = w / w.sum()
    clip = cfg.reward.distance_clip
    d_g = jnp.minimum(jnp.linalg.norm(f.to_graspable, axis=-1), clip)
    d_n = jnp.minimum(jnp.linalg.norm(f.to_non_graspable, axis=-1), clip)
    n_links = f.contact_graspable.shape[0]
    return dict(
        contact_graspable=f.contact_graspable.sum() / n_links,
        contact_non_graspable=f.contact_non_graspable.sum() / n_links,
        force_graspable=(f.contact_graspable * jnp.minimum(f.force_graspable, cap)).sum()
        / (cap * n_links),
        force_non_graspable=(
            f.contact_non_graspable * jnp.minimum(f.force_non_graspable, cap)
        ).sum()
        / (cap * n_links),
        distance_graspable=(w * d_g**2).sum() / clip**2,
        distance_non_graspable=(w * d_n**2).sum() / clip**2,
        heading=(f.heading_error**2).sum(),
        rotation=f.roll_error**2,
        midpoint=(f.midpoint_error**2).sum(),
        hand_velocity=(f.wrist_vel**2).sum(),
        object_velocity=_capped(
            ((f.object_vel[:3] - goal_vel) ** 2).sum(), cfg.reward.object_speed_cap
        ),
        object_spin=_capped((f.object_vel[3:] ** 2).sum(), cfg.reward.object_spin_cap),
        anatomy=anatomy,
        displacement=(f.displacement > cfg.episode.displacement_limit).astype(jnp.float32),
        # The object's rise as a share of the success lift (0 to 1): the lift's dense reward.
        lift=jnp.clip(f.lift / cfg.success.lift, 0.0, 1.0),
    )


def _capped(squared: jax.Array, cap: float) -> jax.Array:
    """``squared`` (a squared speed) saturating at ``cap**2``; no cap where ``cap`` <= 0."""
    return jnp.minimum(squared, cap**2) if cap > 0 else squared


def scale_terms(terms: dict[str, jax.Array], scales) -> tuple[jax.Array, dict[str, jax.Array]]:
    """The step's reward ``()`` and its terms, each times its weight in ``scales``
    (``cfg.reward.scales``)."""
    scaled = {k: v * scales[k] for k, v in terms.items()}
    return sum(scaled.values()), scaled


def step_metrics(cfg, f: Features, terms: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """The step's metrics: the scaled reward terms as ``reward/<name>``, success and errors.

    Success: the object lifted more than ``success.lift``, the midpoint within
    ``success.midpoint`` of its target, and the hand touching the object. Each value ``()``.
    """
    contacts = f.contact_graspable.sum() + f.contact_non_graspable.sum()
    held = contacts > 0
    success = (
        (f.lift > cfg.success.lift)
        & (jnp.linalg.norm(f.midpoint_error) < cfg.success.midpoint)
        & held
    )
    out = {f"reward/{k}": v for k, v in terms.items()}
    out.update(
        success=success.astype(jnp.float32),
        midpoint_error_cm=100.0 * jnp.linalg.norm(f.midpoint_error),
        heading_error_rad=f.heading_angle,
        heading_chord=jnp.linalg.norm(f.heading_error),
        rotation_error_rad=jnp.abs(f.roll_error),
        contact_ratio=jnp.where(held, f.contact_graspable.sum() / jnp.maximum(contacts, 1), 0),
        n_contacts=contacts,
        lift=f.lift,
        unstable=f.unstable,
    )
    return out
