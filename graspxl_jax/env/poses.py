"""Hand poses: the open pose, the closed grasp targets and the open hand's extent (numpy, from
the scene, once per env), and the wrist joints that place the hand at an objective (JAX)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from graspxl_jax import rotations as rot
from graspxl_jax.env.objectives import HandExtent, Objective
from graspxl_jax.hands.spec import HAND_PREFIX
from graspxl_jax.scene.build import Scene


def euler_xyz(frame: jax.Array) -> jax.Array:
    """Wrist hinge angles (x, then y, then z, intrinsic) of a rotation ``(3, 3)``: ``(3,)``."""
    b = jnp.arcsin(jnp.clip(frame[0, 2], -1.0, 1.0))
    a = jnp.arctan2(-frame[1, 2], frame[2, 2])
    c = jnp.arctan2(-frame[0, 1], frame[0, 0])
    return jnp.array([a, b, c])


def open_pose(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Open-pose qpos ``(nq,)``, its actuator targets ``(nu,)`` and midpoint in the wrist frame."""
    m = scene.mj_model
    d = mujoco.MjData(m)
    for joint, angle in scene.hand.open_pose:
        d.qpos[m.jnt_qposadr[m.joint(HAND_PREFIX + joint).id]] = angle
    mujoco.mj_forward(m, d)
    mid = d.site_xpos[list(scene.index.midpoint_site_ids)].mean(0)
    return d.qpos.copy(), d.actuator_length.copy(), mid  # wrist at the origin, identity


def closed_pose(ctrlrange: np.ndarray, closure: float, tolerance: float = 0.2):
    """The closed-pose targets of finger actuators from their control ranges.

    Each actuator whose range is lopsided (a flexion-like joint) closes to ``closure`` of the
    way from the range's near end (nearer 0) to its far end; a range symmetric about 0
    (``|lo + hi| <= tolerance * (hi - lo)``: abduction, twist) does not move.

    Args:
      ctrlrange: ``(A, 2)`` low, high.
      closure: fraction of the way from the near end to the far end, in [0, 1].
      tolerance: how lopsided a range must be to close.

    Returns:
      ``(A,)`` closed targets and ``(A,)`` bool: which actuators close (the others hold).
    """
    lo, hi = np.asarray(ctrlrange, np.float64).T
    moving = np.abs(lo + hi) > tolerance * (hi - lo)
    far_is_hi = np.abs(hi) >= np.abs(lo)
    near, far = np.where(far_is_hi, lo, hi), np.where(far_is_hi, hi, lo)
    return near + closure * (far - near), moving


def grasp_targets(
    scene: Scene, closure: float, tolerance: float = 0.2
) -> tuple[np.ndarray, np.ndarray]:
    """The closed-pose targets of the scene's finger actuators: the hand's ``grasp_pose``
    for the joints it names (joint actuators only), `closed_pose`'s range rule for the others.

    Args:
      scene: the scene (its hand and model).
      closure, tolerance: as `closed_pose`.

    Returns:
      ``(A,)`` closed targets and ``(A,)`` bool (which actuators close), in the order of
      ``scene.index.finger_actuator_ids``.
    """
    m = scene.mj_model
    acts = np.asarray(scene.index.finger_actuator_ids)
    closed, moving = closed_pose(m.actuator_ctrlrange[acts], closure, tolerance)
    given = {HAND_PREFIX + joint: angle for joint, angle in scene.hand.grasp_pose}
    for i, a in enumerate(acts):
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:  # e.g. Shadow's tendons
            continue
        name = m.joint(int(m.actuator_trnid[a, 0])).name
        if name in given:
            lo, hi = m.actuator_ctrlrange[a]
            closed[i], moving[i] = np.clip(given.pop(name), lo, hi), True
    if given:
        raise ValueError(
            f"{scene.hand.name}: grasp_pose names joints no joint actuator drives: {sorted(given)}"
        )
    return closed, moving


def hand_extent(scene: Scene) -> HandExtent:
    """The open hand's colliding geoms as spheres relative to its midpoint (wrist frame =
    hand frame at the open pose), for `objectives.table_clearance`.

    Capsules give their two end spheres, spheres themselves, every other geom (box, mesh,
    cylinder, ellipsoid) the 8 corners of its bounding box with radius 0. Rigid: geoms of the
    palm (``hand.links[0]``) and of the bodies above it.
    """
    m = scene.mj_model
    d = mujoco.MjData(m)
    d.qpos[:], _, mid = open_pose(scene)
    mujoco.mj_forward(m, d)
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    carriers, b = set(), scene.index.link_body_ids[0]
    while b > 0:
        carriers.add(b)
        b = int(m.body_parentid[b])
    points, radii, rigid = [], [], []
    for g in scene.index.hand_geom_ids:
        size, rot_g = m.geom_size[g], d.geom_xmat[g].reshape(3, 3)
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            local, r = np.array([[0, 0, -size[1]], [0, 0, size[1]]]), [size[0]] * 2
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            local, r = np.zeros((1, 3)), [size[0]]
        else:
            local, r = m.geom_aabb[g, :3] + corners * m.geom_aabb[g, 3:], [0.0] * 8
        points.append(d.geom_xpos[g] + local @ rot_g.T - mid)
        radii += r
        rigid += [float(m.geom_bodyid[g] in carriers)] * len(r)
    return HandExtent(
        jnp.asarray(np.concatenate(points), jnp.float32),
        jnp.asarray(radii, jnp.float32),
        jnp.asarray(rigid, jnp.float32),
        jnp.asarray(scene.config.table_top, jnp.float32),
    )


def wrist_pose(objective: Objective, mid_local, distance) -> jax.Array:
    """The wrist joints ``(6,)`` (slides, hinges) that put the hand at the objective's heading
    and roll with its midpoint ``distance`` back from the target along the heading.

    ``mid_local``: the open pose's midpoint in the wrist frame ``(3,)`` (`open_pose`).
    """
    frame = rot.heading_roll_frame(objective.heading, objective.roll)
    pos = objective.midpoint - distance * objective.heading - frame @ jnp.asarray(mid_local)
    return jnp.concatenate([pos, euler_xyz(frame)])
