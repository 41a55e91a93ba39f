"""Shadow, Allegro and LEAP right hands from MuJoCo Menagerie, as bare hands in our frame.

Models come through the ``mujoco-menagerie`` package, which downloads them on first use; set
``MENAGERIE_ROOT`` to a local Menagerie checkout to work offline. Each model is posed in the
canonical hand frame of `graspxl_jax.hands.spec` (computed from its kinematics, not hard-coded),
gets fingertip and midpoint sites, and has its collision geometry made MJX-friendly.
"""

from __future__ import annotations

import dataclasses
import os

import mujoco
import numpy as np

from graspxl_jax.errors import HandError
from graspxl_jax.hands.collision import BOX_CORNER_SIGNS, merge_boxes, sanitize_collisions


@dataclasses.dataclass(frozen=True)
class MenagerieLayout:
    """Where things are in one Menagerie hand.

    Attributes:
      robot: Menagerie registry name.
      entry: model entry point (right hand).
      wrist_body: body whose origin becomes the canonical wrist origin.
      palm_body: the palm link (first of the policy's links).
      distal_bodies: distal phalanx bodies, thumb first; fingertip sites go at their far end.
      middle_third_joint_body: body whose origin is the middle finger's third joint.
      middle_flex_joints: middle-finger flexion joints, used to find the palm normal.
      open_pose: (joint, angle) pairs of the open pose (bare names).
      skip_link_bodies: bodies with collision geoms that are not policy links.
      meshes_as_capsules: replace collision meshes by fitted capsules (else <= V-vertex hulls).
      merge_boxes: replace each body's collision boxes by their bounding box
        (`collision.merge_boxes`).
    """

    robot: str
    entry: str
    wrist_body: str
    palm_body: str
    distal_bodies: tuple[str, ...]
    middle_third_joint_body: str
    middle_flex_joints: tuple[str, ...]
    open_pose: tuple[tuple[str, float], ...]
    skip_link_bodies: tuple[str, ...] = ()
    meshes_as_capsules: bool = False
    merge_boxes: bool = False


SHADOW = MenagerieLayout(
    robot="shadow_hand",
    entry="right_hand",
    wrist_body="rh_wrist",
    palm_body="rh_palm",
    distal_bodies=("rh_thdistal", "rh_ffdistal", "rh_mfdistal", "rh_rfdistal", "rh_lfdistal"),
    middle_third_joint_body="rh_mfdistal",
    middle_flex_joints=("rh_MFJ3", "rh_MFJ2", "rh_MFJ1"),
    open_pose=(("rh_THJ5", 0.3), ("rh_THJ4", 1.1), ("rh_THJ2", 0.0)),
    skip_link_bodies=("rh_forearm", "rh_wrist"),
    meshes_as_capsules=True,
)
ALLEGRO = MenagerieLayout(
    robot="wonik_allegro",
    entry="right_hand",
    wrist_body="palm",
    palm_body="palm",
    distal_bodies=("th_tip", "ff_tip", "mf_tip", "rf_tip"),
    middle_third_joint_body="mf_distal",
    middle_flex_joints=("mfj1", "mfj2", "mfj3"),
    open_pose=(("thj0", 1.2), ("thj1", 0.3)),
)
LEAP = MenagerieLayout(
    robot="leap_hand",
    entry="right_hand",
    wrist_body="palm",
    palm_body="palm",
    distal_bodies=("th_ds", "if_ds", "mf_ds", "rf_ds"),
    middle_third_joint_body="mf_ds",
    middle_flex_joints=("mf_mcp", "mf_pip", "mf_dip"),
    open_pose=(("th_cmc", 1.0), ("th_axl", 0.4)),
    # Menagerie outlines each link with 3-10 thin plates (67 boxes); one box per link, and
    # capsules for the four fingertip meshes, make its collision 7x cheaper (docs/hands.md).
    merge_boxes=True,
    meshes_as_capsules=True,
)


def load_menagerie_spec(robot: str, entry: str) -> mujoco.MjSpec:
    """The raw Menagerie spec, with an actionable error when it cannot be had."""
    try:
        import mujoco_menagerie
    except ImportError as e:  # pragma: no cover - a dependency of the package
        raise HandError("mujoco-menagerie is not installed: pip install mujoco-menagerie") from e
    try:
        return mujoco_menagerie.get(robot).spec(entry)
    except mujoco_menagerie.MenagerieError as e:
        root = os.environ.get("MENAGERIE_ROOT")
        hint = (
            f"MENAGERIE_ROOT={root} does not hold '{robot}'."
            if root
            else "No network? Point MENAGERIE_ROOT at a local mujoco_menagerie checkout "
            "(e.g. `git clone https://github.com/google-deepmind/mujoco_menagerie` and "
            "`export MENAGERIE_ROOT=$PWD/mujoco_menagerie`)."
        )
        raise HandError(f"could not load Menagerie hand '{robot}' ({e}). {hint}") from e


def _body_tip_offset(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    """Far end of a distal body's collision geometry, in the body frame: ``(3,)``.

    "Far" is along the direction from the nearest ancestor at a distinct position to this body.
    """
    parent = model.body_parentid[body]
    while np.linalg.norm(data.xpos[body] - data.xpos[parent]) < 1e-6 and parent > 0:
        parent = model.body_parentid[parent]
    axis = data.xpos[body] - data.xpos[parent]
    axis = data.xmat[body].reshape(3, 3).T @ (axis / np.linalg.norm(axis))
    best, best_proj = np.zeros(3), 0.0
    for g in np.flatnonzero(model.geom_bodyid == body):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        rot = data.geom_xmat[g].reshape(3, 3)
        centre = data.geom_xpos[g]
        # Corners of the geom's local AABB, in the body frame.
        c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        world = centre + (c + BOX_CORNER_SIGNS * h) @ rot.T
        local = (world - data.xpos[body]) @ data.xmat[body].reshape(3, 3)
        proj = local @ axis
        i = int(np.argmax(proj))
        if proj[i] > best_proj:
            best, best_proj = axis * proj[i], proj[i]
    return best


def _canonical_root_pose(spec: mujoco.MjSpec, layout: MenagerieLayout) -> tuple[np.ndarray, ...]:
    """Root body (pos, quat) that puts the hand in the canonical frame (see spec.py)."""
    root = spec.worldbody.first_body()
    root.pos, root.quat = [0, 0, 0], [1, 0, 0, 0]
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    wrist = data.xpos[model.body(layout.wrist_body).id].copy()
    tip_body = model.body(layout.middle_third_joint_body).id
    tip_local = _body_tip_offset(model, data, tip_body)

    def tip() -> np.ndarray:
        return data.xpos[tip_body] + data.xmat[tip_body].reshape(3, 3) @ tip_local

    straight = tip()
    z = straight - wrist
    z /= np.linalg.norm(z)
    for j in layout.middle_flex_joints:
        jid = model.joint(j).id
        lo, hi = model.jnt_range[jid]
        data.qpos[model.jnt_qposadr[jid]] = lo + 0.5 * (hi - lo)
    mujoco.mj_forward(model, data)
    x = tip() - straight
    x -= (x @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rot = np.stack([x, y, z])  # rows: canonical axes in the model's root frame
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    return -rot @ wrist, quat


def build_menagerie_hand(layout: MenagerieLayout, max_hull_vertices: int = 32) -> mujoco.MjSpec:
    """A bare Menagerie hand: canonical pose, fingertip/midpoint sites, MJX-friendly collisions.

    Sites added: ``tip_<distal body>`` at each fingertip and ``midpoint_middle`` at the middle
    finger's third joint.
    """
    spec = load_menagerie_spec(layout.robot, layout.entry)
    pos, quat = _canonical_root_pose(spec, layout)
    root = spec.worldbody.first_body()
    root.pos, root.quat = pos, quat
    if layout.merge_boxes:
        merge_boxes(spec)
    sanitize_collisions(spec, max_hull_vertices, layout.meshes_as_capsules)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name in layout.distal_bodies:
        offset = _body_tip_offset(model, data, model.body(name).id)
        spec.body(name).add_site(name=f"tip_{name}", pos=offset, size=[0.004, 0, 0], group=4)
    spec.body(layout.middle_third_joint_body).add_site(
        name="midpoint_middle", pos=[0, 0, 0], size=[0.004, 0, 0], group=4
    )
    return spec


def link_bodies(spec: mujoco.MjSpec, layout: MenagerieLayout) -> tuple[str, ...]:
    """Bodies the policy sees: the palm, then every other body that has collision geoms."""
    bodies = [layout.palm_body]
    for b in spec.bodies:
        has_collision = any(g.contype or g.conaffinity for g in b.geoms)
        if has_collision and b.name not in bodies and b.name not in layout.skip_link_bodies:
            bodies.append(b.name)
    return tuple(bodies)
