"""Pure helpers of the page: arrow frames, clicks on the mesh, graspable selectors, poses.

Frames: world (z up, table top at z = 0.5 m), object (centre of mass at the origin, the scaled
source mesh's axes; `ObjectAsset`), source (the mesh file's own units and frame, where
graspable-area selectors are evaluated: ``p_source = p_object / scale + com_in_source``).
Quaternions are w,x,y,z.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from graspxl_jax.objects.asset import ObjectAsset

ARROW_AXIS = np.array([1.0, 0.0, 0.0])
"""The heading arrow points along its frame's +x."""


def rotation(quat) -> np.ndarray:
    """``(4,)`` w,x,y,z -> ``(3, 3)`` rotation matrix."""
    q = np.asarray(quat, np.float64)
    return Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()


def quat_of(matrix: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation -> ``(4,)`` w,x,y,z."""
    q = Rotation.from_matrix(matrix).as_quat()
    return np.asarray(q[[3, 0, 1, 2]])


def quat_from_heading(heading) -> np.ndarray:
    """The ``(4,)`` w,x,y,z rotation taking `ARROW_AXIS` onto ``heading (3,)`` (non-zero)."""
    h = np.asarray(heading, np.float64)
    h = h / np.linalg.norm(h)
    axis = np.cross(ARROW_AXIS, h)
    s, c = np.linalg.norm(axis), float(ARROW_AXIS @ h)
    if s < 1e-9:
        axis, angle = np.array([0.0, 0.0, 1.0]), (0.0 if c > 0 else np.pi)
    else:
        axis, angle = axis / s, np.arctan2(s, c)
    return np.asarray(Rotation.from_rotvec(axis * angle).as_quat()[[3, 0, 1, 2]])


def heading_from_quat(quat) -> np.ndarray:
    """``(3,)`` unit heading of an arrow frame ``quat (4,)``: its `ARROW_AXIS` in the world."""
    return rotation(quat) @ ARROW_AXIS


def to_world(points: np.ndarray, pos, quat) -> np.ndarray:
    """``(n, 3)`` object-frame points at pose ``pos (3,)``, ``quat (4,)`` -> world."""
    return np.asarray(points, np.float64) @ rotation(quat).T + np.asarray(pos, np.float64)


def to_object(points: np.ndarray, pos, quat) -> np.ndarray:
    """``(n, 3)`` world points -> the frame of an object at ``pos``, ``quat``."""
    return (np.asarray(points, np.float64) - np.asarray(pos, np.float64)) @ rotation(quat)


def to_source(points: np.ndarray, asset: ObjectAsset) -> np.ndarray:
    """``(n, 3)`` object-frame points -> the source mesh's frame (selectors' frame)."""
    scale = float(asset.meta.get("scale", 1.0))
    com = np.asarray(asset.meta.get("com_in_source", (0.0, 0.0, 0.0)), np.float64)
    return np.asarray(points, np.float64) / scale + com


def ray_hit(mesh: trimesh.Trimesh, origin, direction) -> tuple[np.ndarray, int] | None:
    """The first hit of a ray on ``mesh``: ``(point (3,), face index)``, or None.

    Args:
      mesh: triangles, in the frame of ``origin (3,)`` and ``direction (3,)``.
    """
    origin = np.asarray(origin, np.float64)[None]
    direction = np.asarray(direction, np.float64)[None]
    points, _, faces = mesh.ray.intersects_location(origin, direction, multiple_hits=True)
    if len(points) == 0:
        return None
    i = int(np.argmin(np.linalg.norm(points - origin, axis=1)))
    return np.asarray(points[i]), int(faces[i])


def face_labels(mesh: trimesh.Trimesh, points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """``(m,)`` bool per face of ``mesh``: the label of the surface sample nearest its centre.

    Args:
      mesh: the object mesh; points: ``(n, 3)`` samples in its frame; labels: ``(n,)`` bool.
    """
    from scipy.spatial import cKDTree

    _, nearest = cKDTree(np.asarray(points, np.float64)).query(mesh.triangles_center)
    return np.asarray(labels, bool)[nearest]


def selector_of(parts: list[str] | None, spots: list[tuple[tuple, float]]) -> dict | None:
    """The graspable selector of picked parts and painted spots (None: nothing picked).

    Args:
      parts: part names (the union of their faces), or None for "parts not restricted".
      spots: ``(centre (3,), radius)`` spheres in the source frame.

    Returns:
      ``{"part": [...]}``, ``{"sphere": ...}``, ``{"any": [...]}`` of them, or None. An empty
      ``parts`` list gives ``{"part": []}``, which selects nothing (the pipeline's
      ``empty_graspable`` error, shown in the page).
    """
    terms = []
    if parts is not None:
        terms.append({"part": list(parts)})
    for centre, radius in spots:
        c = [round(float(x), 5) for x in centre]
        terms.append({"sphere": {"center": c, "radius": round(float(radius), 5)}})
    if not terms:
        return None
    return terms[0] if len(terms) == 1 else {"any": terms}


def body_poses(model, qpos: np.ndarray, bodies: list[int]) -> np.ndarray:
    """World poses of ``bodies`` at every row of ``qpos (F, nq)``: ``(F, B, 7)`` pos + w,x,y,z."""
    import mujoco

    d = mujoco.MjData(model)
    out = np.zeros((len(qpos), len(bodies), 7))
    for f, q in enumerate(np.nan_to_num(np.asarray(qpos, np.float64))):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        out[f, :, :3] = d.xpos[bodies]
        out[f, :, 3:] = d.xquat[bodies]
    return out


def start_qpos(scene, objective, k: int, distance: float) -> np.ndarray:
    """The scene qpos ``(nq,)`` of world ``k``'s start pose, as the env's reset puts it: the
    open hand with its wrist ``distance`` back along the heading
    (`graspxl_jax.env.poses.open_pose` and `wrist_pose`); the object is not placed.

    Args:
      scene: the `Scene`; objective: an `Objective` with leaves ``(K, ...)``.
    """
    import jax

    from graspxl_jax.env.poses import open_pose, wrist_pose

    qpos, _, mid_local = open_pose(scene)
    one = jax.tree.map(lambda x: np.asarray(x)[k], objective)
    wrist = np.asarray(wrist_pose(one, mid_local, distance), np.float64)
    qpos = qpos.copy()
    qpos[list(scene.index.wrist_qpos_adr)] = wrist
    return qpos


def body_meshes(model, geoms: list[int]) -> dict[int, trimesh.Trimesh]:
    """The given geoms as one mesh per body, each in its body's frame.

    Args:
      model: a native model; geoms: geom ids (e.g. `graspxl_jax.rollout.export.hand_geoms`).
    """
    from graspxl_jax.rollout.export import geom_mesh

    parts: dict[int, list[trimesh.Trimesh]] = {}
    for g in geoms:
        mesh = geom_mesh(model, g)
        if mesh is None:
            continue
        tf = np.eye(4)
        tf[:3, :3] = rotation(model.geom_quat[g])
        tf[:3, 3] = model.geom_pos[g]
        parts.setdefault(int(model.geom_bodyid[g]), []).append(mesh.apply_transform(tf))
    return {b: trimesh.util.concatenate(m) for b, m in parts.items()}
