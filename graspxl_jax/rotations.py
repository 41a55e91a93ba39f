"""Small rotation helpers for one world (no batch dims), jax.numpy.

Conventions: quaternions are ``(4,)`` w,x,y,z; rotation matrices ``(3, 3)`` map local to world.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def normalize(v: jax.Array, eps: float = 1e-9) -> jax.Array:
    """``v / |v|`` along the last axis, safe at zero."""
    return v / jnp.maximum(jnp.linalg.norm(v, axis=-1, keepdims=True), eps)


def quat_to_mat(q: jax.Array) -> jax.Array:
    """``(4,)`` w,x,y,z unit quaternion -> ``(3, 3)`` rotation matrix."""
    w, x, y, z = q
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_rotvec(r: jax.Array) -> jax.Array:
    """``(3, 3)`` rotation -> ``(3,)`` axis * angle, angle in [0, pi]."""
    cos = jnp.clip(0.5 * (jnp.trace(r) - 1.0), -1.0, 1.0)
    anti = 0.5 * jnp.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    # |anti| = sin(angle); atan2 keeps the angle accurate in float32 near 0 and pi, where
    # arccos(cos) is ill-conditioned (a sin of that angle was off by up to 10% near pi).
    sin = jnp.linalg.norm(anti)
    angle = jnp.arctan2(sin, cos)
    regular = anti * angle / jnp.maximum(sin, 1e-6)
    # Near pi the antisymmetric part vanishes: the axis is the largest column of R + I.
    sym = r + jnp.eye(3)
    col = sym[:, jnp.argmax(jnp.linalg.norm(sym, axis=0))]
    near_pi = normalize(col) * jnp.where(col @ anti >= 0, 1.0, -1.0) * angle
    return jnp.where(sin > 1e-3, regular, jnp.where(cos > 0, anti, near_pi))


def rotvec_to_mat(v: jax.Array) -> jax.Array:
    """``(3,)`` axis * angle -> ``(3, 3)`` rotation (Rodrigues); the zero vector gives I."""
    angle = jnp.sqrt(v @ v + 1e-12)
    k = v / angle
    kx = jnp.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return jnp.eye(3) + jnp.sin(angle) * kx + (1.0 - jnp.cos(angle)) * kx @ kx


def perpendicular(v: jax.Array) -> jax.Array:
    """A unit vector perpendicular to unit ``v`` ``(3,)``: world z x v, or world x x v if v ~ z.

    This is the reference of the wrist roll: roll 0 puts the hand's y axis along it.
    """
    ref = jnp.where(jnp.abs(v[2]) > 0.95, jnp.array([1.0, 0.0, 0.0]), jnp.array([0.0, 0.0, 1.0]))
    return normalize(jnp.cross(ref, v))


def heading_roll_frame(heading: jax.Array, roll: jax.Array) -> jax.Array:
    """Target hand frame ``(3, 3)`` (columns x, y, z) from a unit heading and a roll (rad).

    x = heading (the palm normal), y = `perpendicular(heading)` rotated by ``roll`` about x.
    """
    y0 = perpendicular(heading)
    z0 = jnp.cross(heading, y0)
    y = jnp.cos(roll) * y0 + jnp.sin(roll) * z0
    z = jnp.cross(heading, y)
    return jnp.stack([heading, y, z], axis=1)


def roll_about(heading: jax.Array, y_axis: jax.Array) -> jax.Array:
    """Roll (rad) of a hand frame whose y axis is ``y_axis``, about unit ``heading``."""
    y0 = perpendicular(heading)
    z0 = jnp.cross(heading, y0)
    return jnp.arctan2(y_axis @ z0, y_axis @ y0)


def wrap_angle(a: jax.Array) -> jax.Array:
    """Angle(s) wrapped to (-pi, pi]."""
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))
