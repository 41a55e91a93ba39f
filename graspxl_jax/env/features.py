"""Feature extraction Phi(s, T): one `Features` pytree per control step, for one world.

Observations, rewards, termination and metrics are small pure functions of it.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from graspxl_jax import rotations as rot
from graspxl_jax.env.objectives import ObjectData, Objective
from graspxl_jax.scene.index import SceneIndex


class StaticMaps(NamedTuple):
    """Index arrays built once from the compiled scene (numpy; constants in jitted code).

    Attributes:
      geom_link: ``(ngeom,)`` link index of each hand geom's body, -1 for other geoms.
      geom_object: ``(ngeom,)`` True for object piece geoms.
      fingertip_link: ``(L,)`` True for links that hold a fingertip site.
      wrist_body: body id of the wrist.
      wrist_hinge_jnt: ``(3,)`` joint ids of the wrist hinges (for their world axes).
      pyramidal: contact cone (decides how normal forces are read).
    """

    geom_link: np.ndarray
    geom_object: np.ndarray
    fingertip_link: np.ndarray
    wrist_body: int
    wrist_hinge_jnt: tuple[int, int, int]
    pyramidal: bool


def static_maps(model: mujoco.MjModel, index: SceneIndex) -> StaticMaps:
    """Build `StaticMaps` from the native scene model and its index."""
    link_of_body = {b: i for i, b in enumerate(index.link_body_ids)}
    # Geoms on bodies below a link (e.g. a fingertip body without its own link) map to it.
    geom_link = np.full(model.ngeom, -1, np.int32)
    for g in index.hand_geom_ids:
        b = int(model.geom_bodyid[g])
        while b > 0 and b not in link_of_body:
            b = int(model.body_parentid[b])
        geom_link[g] = link_of_body.get(b, 0)
    geom_object = np.zeros(model.ngeom, bool)
    geom_object[list(index.piece_geom_ids)] = True
    tip_bodies = {int(model.site_bodyid[s]) for s in index.fingertip_site_ids}
    fingertip = np.array([b in tip_bodies for b in index.link_body_ids])
    wrist_jnt = [int(np.flatnonzero(model.jnt_qposadr == a)[0]) for a in index.wrist_qpos_adr]
    return StaticMaps(
        geom_link=geom_link,
        geom_object=geom_object,
        fingertip_link=fingertip,
        wrist_body=int(model.jnt_bodyid[wrist_jnt[0]]),
        wrist_hinge_jnt=tuple(wrist_jnt[3:]),
        pyramidal=model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL,
    )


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


def _normal_forces(d: mjx.Data, pyramidal: bool) -> jax.Array:
    """Normal force of every contact slot: ``(C,)`` (0 for inactive slots)."""
    con = d._impl.contact
    adr = np.asarray(con.efc_address)
    dim = np.asarray(con.dim)
    efc = d._impl.efc_force
    if pyramidal:
        rows = np.maximum(2 * (dim - 1), 1)
        width = int(rows.max()) if rows.size else 1
        idx = adr[:, None] + np.arange(width)[None]
        take = np.arange(width)[None] < rows[:, None]
        f = jnp.where(take, efc[np.clip(idx, 0, max(efc.shape[0] - 1, 0))], 0.0).sum(-1)
    else:
        f = efc[np.clip(adr, 0, max(efc.shape[0] - 1, 0))]
    return jnp.where((adr >= 0) & (con.dist < 0), f, 0.0)


def compute_features(
    m: mjx.Model,
    d: mjx.Data,
    index: SceneIndex,
    maps: StaticMaps,
    obj: ObjectData,
    objective: Objective,
    max_velocity: float,
) -> Features:
    """Phi(s, T) for one world.

    Args:
      m, d: the world's MJX model and data (after the control step's physics).
      index: scene indices; maps: static maps of the same scene.
      obj: the world's object data; objective: its objective.
      max_velocity: |qvel| beyond this flags the state unstable.
    """
    del m
    n_links = len(index.link_body_ids)
    link_pos = d.xpos[np.asarray(index.link_body_ids)]
    frame = d.xmat[maps.wrist_body]
    mid = d.site_xpos[np.asarray(index.midpoint_site_ids)].mean(0)

    obj_pos = d.xpos[index.object_body_id]
    obj_quat = d.xquat[index.object_body_id]
    obj_rot = d.xmat[index.object_body_id]
    pts = obj.points @ obj_rot.T + obj_pos  # (N, 3) world, current pose
    graspable = objective.graspable > 0

    # Nearest graspable / non-graspable points of every link.
    dist = jnp.linalg.norm(link_pos[:, None] - pts[None], axis=-1)  # (L, N)
    big = 1e3
    near_g = jnp.argmin(jnp.where(graspable[None], dist, big), axis=1)
    near_n = jnp.argmin(jnp.where(~graspable[None], dist, big), axis=1)
    has_n = (~graspable).any()
    to_g = pts[near_g] - link_pos
    to_n = jnp.where(has_n, pts[near_n] - link_pos, 0.0)

    # Contacts: hand-object (labelled by the nearest object point), object-table.
    con = d._impl.contact
    g1, g2 = con.geom[:, 0], con.geom[:, 1]
    active = con.dist < 0
    geom_link, geom_object = jnp.asarray(maps.geom_link), jnp.asarray(maps.geom_object)
    link1, link2 = geom_link[g1], geom_link[g2]
    obj1, obj2 = geom_object[g1], geom_object[g2]
    link = jnp.where(link1 >= 0, link1, link2)
    hand_obj = active & (((link1 >= 0) & obj2) | ((link2 >= 0) & obj1))
    cdist = jnp.linalg.norm(con.pos[:, None] - pts[None], axis=-1)  # (C, N)
    label = graspable[jnp.argmin(cdist, axis=1)]
    force = _normal_forces(d, maps.pyramidal)
    seg = jnp.where(hand_obj, link, n_links)  # inactive contacts go to a dump segment
    cg = jax.ops.segment_sum((hand_obj & label).astype(jnp.float32), seg, n_links + 1)[:-1]
    cn = jax.ops.segment_sum((hand_obj & ~label).astype(jnp.float32), seg, n_links + 1)[:-1]
    fg = jax.ops.segment_sum(jnp.where(label, force, 0.0), seg, n_links + 1)[:-1]
    fn = jax.ops.segment_sum(jnp.where(label, 0.0, force), seg, n_links + 1)[:-1]
    table = index.table_geom_id
    obj_table = active & (((g1 == table) & obj2) | ((g2 == table) & obj1))

    # Objective errors.
    target_frame = rot.heading_roll_frame(objective.heading, objective.roll)
    heading = frame[:, 0]
    cos = jnp.clip(heading @ objective.heading, -1.0, 1.0)
    roll = rot.roll_about(objective.heading, frame[:, 1])
    target_roll = rot.roll_about(objective.heading, target_frame[:, 1])

    qvel = d.qvel
    unstable = ~(jnp.isfinite(d.qpos).all() & jnp.isfinite(qvel).all())
    unstable |= jnp.abs(qvel).max() > max_velocity
    adr = index.object_dof_adr
    return Features(
        finger_q=d.qpos[np.asarray(index.finger_qpos_adr)],
        tracking_error=d.ctrl - d.actuator_length,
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
        table_contact=obj_table.any().astype(jnp.float32),
        unstable=unstable.astype(jnp.float32),
    )
