"""Make a hand's collision geometry MJX-friendly.

MJX's jax implementation collides capsules, spheres, boxes and convex meshes; it cannot pair
cylinders (or ellipsoids) with boxes or meshes, and mesh-mesh collisions cost grow with the hull
size. `sanitize_collisions` rewrites a bare hand spec in place so that every collision geom is a
primitive MJX handles or a convex mesh of at most ``max_vertices`` hull vertices.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial import ConvexHull


def reduce_hull(points: np.ndarray, max_vertices: int) -> np.ndarray:
    """Convex hull vertices of ``points``, thinned to at most ``max_vertices``.

    Thinning is farthest-point sampling over the hull vertices, starting from the vertex farthest
    from their centroid, so the extremes (which decide contact) are kept first.

    Args:
      points: ``(n, 3)`` points.
      max_vertices: cap on the returned vertex count (>= 4).

    Returns:
      ``(k, 3)`` hull vertices, ``k <= max_vertices``.
    """
    hull = points[ConvexHull(points).vertices]
    if len(hull) <= max_vertices:
        return hull
    centre = hull.mean(axis=0)
    chosen = [int(np.argmax(np.linalg.norm(hull - centre, axis=1)))]
    dist = np.linalg.norm(hull - hull[chosen[0]], axis=1)
    while len(chosen) < max_vertices:
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(hull - hull[nxt], axis=1))
    kept = hull[chosen]
    return kept[ConvexHull(kept).vertices]


def _is_collision(geom: mujoco.MjsGeom) -> bool:
    return bool(geom.contype or geom.conaffinity)


def sanitize_collisions(spec: mujoco.MjSpec, max_vertices: int = 32) -> dict[str, int]:
    """Rewrite collision geoms in place: cylinders -> capsules, big meshes -> small hulls.

    A cylinder of radius r and half-height h becomes a capsule of radius r and half-length
    ``max(h - r, 1e-4)`` (same extent along its axis). A collision mesh with more than
    ``max_vertices`` vertices is replaced by a new mesh asset holding its thinned convex hull,
    placed at the compiled geom pose so the body frame does not move.

    Args:
      spec: a bare hand spec; compiled once here to read mesh vertices.
      max_vertices: hull vertex cap for collision meshes.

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
            if n <= max_vertices:
                continue
            verts = reduce_hull(model.mesh_vert[start : start + n].astype(np.float64), max_vertices)
            name = f"{geom.meshname}_hull{max_vertices}"
            if spec.mesh(name) is None:
                spec.add_mesh(name=name, uservert=verts.ravel().tolist())
            geom.meshname = name
            geom.pos = model.geom_pos[gid]
            geom.quat = model.geom_quat[gid]
            changed["meshes"] += 1
    return changed
