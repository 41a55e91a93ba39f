"""Make a hand's collision geometry MJX-friendly.

MJX's jax implementation collides capsules, spheres, boxes and convex meshes; it cannot pair
cylinders (or ellipsoids) with boxes or meshes, and mesh-mesh collisions cost grow with the hull
size. `sanitize_collisions` rewrites a bare hand spec in place so that every collision geom is a
primitive MJX handles or a convex mesh of at most ``max_vertices`` hull vertices;
`merge_boxes` replaces each body's collision boxes by their one bounding box.
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspxl_jax.objects.decompose import reduce_hull


def fit_capsule(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """A capsule around ``points`` ``(n, 3)``: its segment ends ``(3,)``, ``(3,)`` and radius.

    The axis is the points' principal direction; the radius covers 95 % of the points' distances
    from it, and the segment is shortened by the radius at both ends so the caps land on the
    extremes.
    """
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    axis = vt[0]
    t = (points - centre) @ axis
    radial = np.linalg.norm((points - centre) - np.outer(t, axis), axis=1)
    radius = float(np.percentile(radial, 95))
    mid = centre + axis * 0.5 * (t.max() + t.min())
    half = max(0.5 * (t.max() - t.min()) - radius, 1e-4)
    return mid - axis * half, mid + axis * half, radius


def _is_collision(geom: mujoco.MjsGeom) -> bool:
    return bool(geom.contype or geom.conaffinity)


BOX_CORNER_SIGNS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
"""``(8, 3)`` signs of a box's corners: corner = centre + signs * half-extents."""


def merge_boxes(spec: mujoco.MjSpec) -> int:
    """Replace each body's collision boxes, where it has two or more, by one box, in place.

    The box is the body-frame bounding box of the boxes' corners; it keeps the first box's name
    and attributes (friction, class, ...) and moves to geom group 3, which renders and mesh
    exports leave out, so that they show the visual meshes it wraps. MJX collides every hand
    geom with every object piece each step, so a body made of a shell of thin plates (LEAP's
    links: 3-10 boxes each) costs several times a solid one. The plates outline the link's
    outside, so the bounding box comes close to the link itself: 0.9-1.6 times its visual
    mesh's hull volume on LEAP.

    Args:
      spec: a bare hand spec; compiled once here to read the boxes' body-frame poses.

    Returns:
      The number of collision boxes removed.
    """
    model = spec.compile()
    by_body: dict[int, list[tuple[mujoco.MjsGeom, int]]] = {}
    for geom, gid in zip(spec.geoms, range(model.ngeom), strict=True):
        if _is_collision(geom) and geom.type == mujoco.mjtGeom.mjGEOM_BOX:
            by_body.setdefault(int(model.geom_bodyid[gid]), []).append((geom, gid))
    removed = 0
    for boxes in by_body.values():
        if len(boxes) < 2:
            continue
        corners = []
        for _, gid in boxes:
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, model.geom_quat[gid])
            local = BOX_CORNER_SIGNS * model.geom_size[gid]
            corners.append(local @ rot.reshape(3, 3).T + model.geom_pos[gid])
        corners = np.concatenate(corners)
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        keep = boxes[0][0]
        keep.fromto = [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]
        keep.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        keep.pos, keep.quat = 0.5 * (lo + hi), [1.0, 0.0, 0.0, 0.0]
        keep.size = 0.5 * (hi - lo)
        keep.group = 3
        for geom, _ in boxes[1:]:
            spec.delete(geom)
        removed += len(boxes) - 1
    return removed


def sanitize_collisions(
    spec: mujoco.MjSpec, max_vertices: int = 32, meshes_as_capsules: bool = False
) -> dict[str, int]:
    """Rewrite collision geoms in place: cylinders -> capsules, big meshes -> small hulls.

    A cylinder of radius r and half-height h becomes a capsule of radius r and half-length
    ``max(h - r, 1e-4)`` (same extent along its axis). A collision mesh with more than
    ``max_vertices`` vertices is replaced by a new mesh asset holding its thinned convex hull,
    placed at the compiled geom pose so the body frame does not move; with
    ``meshes_as_capsules`` every collision mesh becomes its `fit_capsule` instead (mesh-mesh
    pairs are the costliest collisions MJX runs).

    Args:
      spec: a bare hand spec; compiled once here to read mesh vertices.
      max_vertices: hull vertex cap for collision meshes.
      meshes_as_capsules: replace collision meshes by capsules rather than hulls.

    Returns:
      Counts of what was changed: ``{"cylinders": n, "meshes": n}``.
    """
    model = spec.compile()
    changed = {"cylinders": 0, "meshes": 0}
    for geom, gid in zip(spec.geoms, range(model.ngeom), strict=True):
        if not _is_collision(geom):
            continue
        if geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            r, h = geom.size[0], geom.size[1]
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.size = [r, max(h - r, 1e-4), 0.0]
            changed["cylinders"] += 1
        elif geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            mid = model.geom_dataid[gid]
            start, n = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
            local = model.mesh_vert[start : start + n].astype(np.float64)
            if meshes_as_capsules:
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, model.geom_quat[gid])
                body = local @ rot.reshape(3, 3).T + model.geom_pos[gid]
                p0, p1, radius = fit_capsule(body)
                geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
                geom.meshname = ""
                geom.fromto = np.concatenate([p0, p1])
                geom.size = [radius, 0.0, 0.0]
                changed["meshes"] += 1
                continue
            if n <= max_vertices:
                continue
            verts = reduce_hull(local, max_vertices, min_thickness=1e-3)
            name = f"{geom.meshname}_hull{max_vertices}"
            if spec.mesh(name) is None:
                spec.add_mesh(name=name, uservert=verts.ravel().tolist())
            geom.meshname = name
            geom.pos = model.geom_pos[gid]
            geom.quat = model.geom_quat[gid]
            changed["meshes"] += 1
    return changed
