"""Feature extraction Phi(s, T): one `Features` pytree per control step, for one world.

Observations, rewards, termination and metrics are small pure functions of it.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax import rotations as rot
from graspxl_jax.env.objectives import ObjectData, Objective
from graspxl_jax.physics.readout import Readout, StaticMaps, static_maps
from graspxl_jax.scene.index import SceneIndex

__all__ = ["Features", "StaticMaps", "compute_features", "static_maps", "zero_features"]


class Features(NamedTuple):
    """Everything observations and rewards read, world frame unless noted.

    Shapes: L links, J finger joints, U actuators, N object points.
    """

    finger_q: jax.Array  # (J,)
    tracking_error: jax.Array  # (U,) PD target - actuator length
    wrist_vel: jax.Array  # (6,) wrist joint velocities (slides, hinges)
    object_pos: jax.Array  # (3,)
    object_quat: jax.Array  # (4,)
    object_vel: jax.Array  # (6,) linear, angular
    link_pos: jax.Array  # (L, 3)
    hand_frame: jax.Array  # (3, 3) columns: heading (palm normal), y, z
    midpoint: jax.Array  # (3,)
    contact_graspable: jax.Array  # (L,) 0/1
    contact_non_graspable: jax.Array  # (L,) 0/1
    force_graspable: jax.Array  # (L,) N
    force_non_graspable: jax.Array  # (L,) N
    to_graspable: jax.Array  # (L, 3) link -> nearest graspable point
    to_non_graspable: jax.Array  # (L, 3) link -> nearest non-graspable point (0 if none)
    heading_error: jax.Array  # (3,) current - target heading
    heading_angle: jax.Array  # () rad
    roll_error: jax.Array  # () rad, wrapped
    midpoint_error: jax.Array  # (3,) target - current midpoint
    lift: jax.Array  # () object height above its rest height
    displacement: jax.Array  # () |object position - rest position|
    table_contact: jax.Array  # () 1 if the object touches the table
    unstable: jax.Array  # () 1 on NaN or runaway velocity


def zero_features(n_links: int, n_joints: int, n_actuators: int) -> Features:
    """A `Features` of zeros (the hand frame the identity) of the given sizes, e.g. to find
    the observation's size."""
    z, per_link, link_vectors = jnp.zeros, jnp.zeros(n_links), jnp.zeros((n_links, 3))
    return Features(
        finger_q=z(n_joints),
        tracking_error=z(n_actuators),
        wrist_vel=z(6),
        object_pos=z(3),
        object_quat=z(4),
        object_vel=z(6),
        link_pos=link_vectors,
        hand_frame=jnp.eye(3),
        midpoint=z(3),
        contact_graspable=per_link,
        contact_non_graspable=per_link,
        force_graspable=per_link,
        force_non_graspable=per_link,
        to_graspable=link_vectors,
        to_non_graspable=link_vectors,
        heading_error=z(3),
        heading_angle=z(()),
        roll_error=z(()),
        midpoint_error=z(3),
        lift=z(()),
        displacement=z(()),
        table_contact=z(()),
        unstable=z(()),
    )


def _sq_distances(a: jax.Array, p: jax.Array) -> jax.Array:
    """``(A, N)`` squared distances between ``a`` ``(A, 3)`` and ``p`` ``(N, 3)``, >= 0."""
    d = (a * a).sum(-1)[:, None] - 2.0 * a @ p.T + (p * p).sum(-1)[None]
    return jnp.maximum(d, 0.0)


def _argmin(d: jax.Array) -> jax.Array:
    """``argmin`` over the last axis of ``d`` >= 0 ``(A, N)``: ``(A,)``.

    One integer min-reduction instead of XLA's variadic argmin (~3x slower on a CPU): the index
    is packed into the low mantissa bits of each value, so values within a relative 2^-(23-b)
    (b = bits of N; 1e-4 for N <= 1024) count as ties, broken by the lowest index.
    """
    bits = max(1, int(d.shape[-1] - 1).bit_length())
    mask = (1 << bits) - 1
    packed = jax.lax.bitcast_convert_type(d, jnp.int32) & ~mask
    return (packed | jnp.arange(d.shape[-1], dtype=jnp.int32)).min(-1) & mask


def compute_features(
    r: Readout,
    index: SceneIndex,
    maps: StaticMaps,
    obj: ObjectData,
    objective: Objective,
    max_velocity: float,
) -> Features:
    """Phi(s, T) for one world.

    Args:
      r: the world's physics readout (after the control step's physics), either backend.
      index: scene indices; maps: static maps of the same scene.
      obj: the world's object data; objective: its objective.
      max_velocity: |qvel| beyond this flags the state unstable.
    """
    n_links = len(index.link_body_ids)
    link_pos = r.link_pos
    frame = r.wrist_mat
    mid = r.midpoint_sites.mean(0)

    obj_pos = r.object_pos
    obj_quat = r.object_quat
    obj_rot = r.object_mat
    # Object points about the object's origin (world axes): distances are taken in this frame,
    # by |a|^2 - 2 a.p + |p|^2 (a matrix product: ~3x faster than differences on a CPU), whose
    # float32 rounding stays ~1e-9 m^2 for points within 30 cm of the object.
    pts = obj.points @ obj_rot.T  # (N, 3)
    graspable = objective.graspable > 0

    # Nearest graspable / non-graspable points of every link.
    link_rel = link_pos - obj_pos
    dist = _sq_distances(link_rel, pts)  # (L, N)
    big = 1e3
    near_g = _argmin(jnp.where(graspable[None], dist, big))
    near_n = _argmin(jnp.where(~graspable[None], dist, big))
    has_n = (~graspable).any()
    to_g = pts[near_g] - link_rel
    to_n = jnp.where(has_n, pts[near_n] - link_rel, 0.0)

    # Hand-object contacts, labelled graspable when the nearest object point is.
    hand_obj = r.contact_link >= 0
    cdist = _sq_distances(r.contact_pos - obj_pos, pts)  # (C, N)
    label = jnp.where(graspable[None], cdist, big).min(1) <= jnp.where(
        graspable[None], big, cdist
    ).min(1)
    force = r.contact_force
    seg = jnp.where(hand_obj, r.contact_link, n_links)  # other slots go to a dump segment
    cg = jax.ops.segment_sum((hand_obj & label).astype(jnp.float32), seg, n_links + 1)[:-1]
    cn = jax.ops.segment_sum((hand_obj & ~label).astype(jnp.float32), seg, n_links + 1)[:-1]
    fg = jax.ops.segment_sum(jnp.where(label, force, 0.0), seg, n_links + 1)[:-1]
    fn = jax.ops.segment_sum(jnp.where(label, 0.0, force), seg, n_links + 1)[:-1]

    # Objective errors.
    target_frame = rot.heading_roll_frame(objective.heading, objective.roll)
    heading = frame[:, 0]
    cos = jnp.clip(heading @ objective.heading, -1.0, 1.0)
    roll = rot.roll_about(objective.heading, frame[:, 1])
    target_roll = rot.roll_about(objective.heading, target_frame[:, 1])

    qvel = r.qvel
    unstable = ~(jnp.isfinite(r.qpos).all() & jnp.isfinite(qvel).all())
    unstable |= jnp.abs(qvel).max() > max_velocity
    adr = index.object_dof_adr
    return Features(
        finger_q=r.qpos[np.asarray(index.finger_qpos_adr)],
        tracking_error=r.ctrl - r.actuator_length,
        wrist_vel=qvel[np.asarray(index.wrist_dof_adr)],
        object_pos=obj_pos,
        object_quat=obj_quat,
        object_vel=qvel[adr : adr + 6],
        link_pos=link_pos,
        hand_frame=frame,
        midpoint=mid,
        contact_graspable=jnp.minimum(cg, 1.0),
        contact_non_graspable=jnp.minimum(cn, 1.0),
        force_graspable=fg,
        force_non_graspable=fn,
        to_graspable=to_g,
        to_non_graspable=to_n,
        heading_error=heading - objective.heading,
        # atan2, not arccos(cos): near 0 a float32 rounding of cos alone is ~3e-4 rad.
        heading_angle=jnp.arctan2(jnp.linalg.norm(jnp.cross(heading, objective.heading)), cos),
        roll_error=rot.wrap_angle(roll - target_roll),
        midpoint_error=objective.midpoint - mid,
        lift=obj_pos[2] - obj.rest_pos[2],
        displacement=jnp.linalg.norm(obj_pos - obj.rest_pos),
        table_contact=r.table_contact,
        unstable=unstable.astype(jnp.float32),
    )
