"""The policy's observation: a pure function of one world's `Features`."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from graspxl_jax.env.features import Features
from graspxl_jax.env.rewards import GRAVITY


def observe(
    cfg, f: Features, mass: jax.Array, lift_progress: jax.Array, closing: jax.Array
) -> jax.Array:
    """The observation vector ``(O,)``, vectors in the hand frame.

    Shapes: L links, J finger joints, U actuators. The distance blocks are zeros without
    ``observation.distance_features`` (same layout); the closing flag comes only with the
    finger guidance (``guidance.fingers``; the layout of runs made without it).

    Args:
      cfg: env config.
      f: the step's features.
      mass: ``()`` object mass (kg): forces are observed relative to its weight.
      lift_progress: ``()`` the lift's rise over its height, in [0, 1].
      closing: ``()`` the finger guidance's closing flag.
    """
    r = f.hand_frame.T  # world -> hand frame
    weight = mass * GRAVITY
    dist_on = 1.0 if cfg.observation.distance_features else 0.0
    parts = [
        f.finger_q,  # J
        f.tracking_error,  # U
        f.wrist_vel,  # 6
        (r @ f.object_vel[:3]),  # 3
        (r @ f.object_vel[3:]),  # 3
        f.contact_graspable,  # L
        f.contact_non_graspable,  # L
        jnp.tanh(f.force_graspable / (weight + 1e-6)),  # L
        jnp.tanh(f.force_non_graspable / (weight + 1e-6)),  # L
        r @ f.heading_error,  # 3
        jnp.array([jnp.sin(f.roll_error), jnp.cos(f.roll_error)]),  # 2
        r @ f.midpoint_error,  # 3
        dist_on * (f.to_graspable @ r.T).ravel(),  # 3 * L
        dist_on * (f.to_non_graspable @ r.T).ravel(),  # 3 * L
        jnp.atleast_1d(lift_progress),  # 1
    ]
    if cfg.guidance.fingers:
        parts.append(jnp.atleast_1d(closing))  # 1
    return jnp.concatenate(parts)
