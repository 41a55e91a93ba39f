"""`SceneIndex`: every name the env needs, resolved to an index once, when the scene is built.

Jitted code reads these ints and int tuples only; it never looks a name up. Tuples (not
arrays) keep the index hashable, so it can be a static argument or a closure constant.
"""

from __future__ import annotations

import dataclasses

import mujoco

from graspxl_jax.errors import SceneError
from graspxl_jax.hands.spec import HAND_PREFIX, WRIST_BODY, WRIST_JOINTS, HandSpec

OBJECT_BODY = "object"
OBJECT_JOINT = "object_free"
TABLE_GEOM = "table"


def piece_name(i: int) -> str:
    """Name of the geom (and of its mesh asset) of object piece slot ``i``."""
    return f"object_piece_{i}"


@dataclasses.dataclass(frozen=True)
class SceneIndex:
    """Model indices of everything the env reads, for one built scene.

    Attributes:
      link_body_ids: ``(L,)`` body ids of ``hand.links`` (palm first).
      fingertip_site_ids: ``(F,)`` site ids of ``hand.fingertips`` (thumb first).
      midpoint_site_ids: ``(2,)`` site ids of ``hand.midpoint_sites``.
      wrist_qpos_adr: ``(6,)`` qpos addresses of the wrist slides then hinges.
      wrist_dof_adr: ``(6,)`` dof addresses of the same joints.
      finger_joint_ids: ``(J,)`` ids of every hand joint that is not a wrist joint.
      finger_qpos_adr: ``(J,)`` their qpos addresses (all finger joints are 1-DoF).
      finger_dof_adr: ``(J,)`` their dof addresses.
      wrist_actuator_ids: ``(6,)`` actuator ids of the wrist PD actuators.
      finger_actuator_ids: ``(A,)`` actuator ids of the hand's own actuators.
      hand_geom_ids: ``(G,)`` ids of the hand geoms that collide.
      object_body_id: body id of the object.
      object_qpos_adr: first qpos address of the object's free joint (pos 3, quat 4).
      object_dof_adr: first dof address of the object's free joint (lin 3, ang 3).
      piece_geom_ids: ``(P,)`` geom ids of the object piece slots.
      table_geom_id: geom id of the table box.
    """

    link_body_ids: tuple[int, ...]
    fingertip_site_ids: tuple[int, ...]
    midpoint_site_ids: tuple[int, int]
    wrist_qpos_adr: tuple[int, ...]
    wrist_dof_adr: tuple[int, ...]
    finger_joint_ids: tuple[int, ...]
    finger_qpos_adr: tuple[int, ...]
    finger_dof_adr: tuple[int, ...]
    wrist_actuator_ids: tuple[int, ...]
    finger_actuator_ids: tuple[int, ...]
    hand_geom_ids: tuple[int, ...]
    object_body_id: int
    object_qpos_adr: int
    object_dof_adr: int
    piece_geom_ids: tuple[int, ...]
    table_geom_id: int

    @property
    def n_pieces(self) -> int:
        return len(self.piece_geom_ids)


def _id(m: mujoco.MjModel, obj: mujoco.mjtObj, name: str, what: str) -> int:
    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        raise SceneError(f"{what} {name!r} is not in the scene; check the HandSpec names")
    return int(i)


def hand_body_ids(m: mujoco.MjModel) -> tuple[int, ...]:
    """Ids of the wrist body and every body below it (the mounted hand), in id order."""
    wrist = _id(m, mujoco.mjtObj.mjOBJ_BODY, WRIST_BODY, "wrist body")
    ids = []
    for b in range(m.nbody):
        a = b
        while a > 0 and a != wrist:
            a = int(m.body_parentid[a])
        if a == wrist:
            ids.append(b)
    return tuple(ids)


def build_index(m: mujoco.MjModel, hand: HandSpec, n_pieces: int) -> SceneIndex:
    """Resolve every name of ``hand`` and of the scene to model indices.

    Args:
      m: the compiled scene.
      hand: the mounted hand's description; its names are given without ``HAND_PREFIX``.
      n_pieces: number of object piece slots P.

    Returns:
      The scene's `SceneIndex`.

    Raises:
      SceneError: a name of ``hand`` is missing from the model, or a finger joint is not 1-DoF.
    """
    body, site, joint, act, geom = (
        mujoco.mjtObj.mjOBJ_BODY,
        mujoco.mjtObj.mjOBJ_SITE,
        mujoco.mjtObj.mjOBJ_JOINT,
        mujoco.mjtObj.mjOBJ_ACTUATOR,
        mujoco.mjtObj.mjOBJ_GEOM,
    )
    wrist_j = [_id(m, joint, n, "wrist joint") for n in WRIST_JOINTS]
    hand_bodies = set(hand_body_ids(m))
    finger_j = [
        j for j in range(m.njnt) if int(m.jnt_bodyid[j]) in hand_bodies and j not in wrist_j
    ]
    for j in finger_j:
        if int(m.jnt_type[j]) not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise SceneError(f"hand joint {m.joint(j).name!r} must be a hinge or slide")
    wrist_a = [_id(m, act, f"act_{n}", "wrist actuator") for n in WRIST_JOINTS]
    obj_j = _id(m, joint, OBJECT_JOINT, "object joint")
    hand_geoms = [
        g
        for g in range(m.ngeom)
        if int(m.geom_bodyid[g]) in hand_bodies and (m.geom_contype[g] or m.geom_conaffinity[g])
    ]
    return SceneIndex(
        link_body_ids=tuple(_id(m, body, HAND_PREFIX + n, "link body") for n in hand.links),
        fingertip_site_ids=tuple(
            _id(m, site, HAND_PREFIX + n, "fingertip site") for n in hand.fingertips
        ),
        midpoint_site_ids=tuple(
            _id(m, site, HAND_PREFIX + n, "midpoint site") for n in hand.midpoint_sites
        ),
        wrist_qpos_adr=tuple(int(m.jnt_qposadr[j]) for j in wrist_j),
        wrist_dof_adr=tuple(int(m.jnt_dofadr[j]) for j in wrist_j),
        finger_joint_ids=tuple(finger_j),
        finger_qpos_adr=tuple(int(m.jnt_qposadr[j]) for j in finger_j),
        finger_dof_adr=tuple(int(m.jnt_dofadr[j]) for j in finger_j),
        wrist_actuator_ids=tuple(wrist_a),
        finger_actuator_ids=tuple(a for a in range(m.nu) if a not in wrist_a),
        hand_geom_ids=tuple(hand_geoms),
        object_body_id=_id(m, body, OBJECT_BODY, "object body"),
        object_qpos_adr=int(m.jnt_qposadr[obj_j]),
        object_dof_adr=int(m.jnt_dofadr[obj_j]),
        piece_geom_ids=tuple(_id(m, geom, piece_name(i), "piece geom") for i in range(n_pieces)),
        table_geom_id=_id(m, geom, TABLE_GEOM, "table geom"),
    )
