"""Convex decomposition with coacd, then at most P pieces of at most V hull vertices each.

coacd runs without its own decimation: its ``decimate=True`` vertex cap shrank box-like pieces
by 20-30 % of their volume here, while farthest-point selection of the hull vertices
(`reduce_hull`) keeps about 90-97 % and costs milliseconds.
"""

from __future__ import annotations

import coacd
import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from graspxl_jax.objects.config import ObjectConfig

coacd.set_log_level("error")


def coacd_params(config: ObjectConfig) -> dict:
    """Keyword arguments of ``coacd.run_coacd`` for ``config`` (one-part meshes)."""
    return dict(
        threshold=config.coacd_threshold,
        max_convex_hull=config.max_pieces,
        preprocess_mode=config.coacd_preprocess,
        preprocess_resolution=config.coacd_preprocess_resolution,
        resolution=config.coacd_resolution,
        mcts_nodes=config.coacd_mcts_nodes,
        mcts_iterations=config.coacd_mcts_iterations,
        mcts_max_depth=config.coacd_mcts_max_depth,
        merge=True,
        decimate=False,
        seed=config.seed,
    )


def decompose(
    vertices: np.ndarray,
    faces: np.ndarray,
    config: ObjectConfig,
    face_part: np.ndarray | None = None,
) -> tuple[list[np.ndarray], np.ndarray]:
    """Split a mesh into convex pieces that fit the budget.

    A mesh of 2 to P parts, each closed, is decomposed part by part (each with a budget of P
    minus the other parts), so that pieces follow part boundaries; then the smallest pieces
    are merged, within their part when possible, until at most P remain.

    Args:
      vertices: ``(n, 3)`` float64, metres.
      faces: ``(m, 3)`` int.
      config: ``max_pieces`` (P), ``max_hull_vertices`` (V), ``min_piece_thickness`` and the
        coacd parameters.
      face_part: ``(m,)`` int part index per face, or None for one part.

    Returns:
      ``pieces``: at most P arrays ``(V_i, 3)`` float64 of hull vertices, 4 <= V_i <= V, each
      hull with volume > 0; ``piece_part``: ``(len(pieces),)`` int part index of each piece.
    """
    vertices, faces = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    face_part = np.zeros(len(faces), np.int64) if face_part is None else np.asarray(face_part)
    part_ids = np.unique(face_part)
    subs = [_submesh(vertices, faces[face_part == part]) for part in part_ids]
    if not (
        2 <= len(part_ids) <= config.max_pieces
        and all(trimesh.Trimesh(*sub, process=False).is_watertight for sub in subs)
    ):  # decompose as one part
        part_ids, subs = part_ids[:1], [(vertices, faces)]
    budget = config.max_pieces - (len(part_ids) - 1)
    pieces, piece_part = [], []
    for part, (sub_vertices, sub_faces) in zip(part_ids, subs, strict=True):
        for p in _run_coacd(sub_vertices, sub_faces, config, budget):
            pieces.append(solid_hull(p, config.min_piece_thickness))
            piece_part.append(part)
    pieces, piece_part = merge_pieces(
        pieces, np.asarray(piece_part), config.max_pieces, config.min_piece_thickness
    )
    pieces = [reduce_hull(p, config.max_hull_vertices, config.min_piece_thickness) for p in pieces]
    return pieces, piece_part


def _submesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    used, sub_faces = np.unique(faces, return_inverse=True)
    return vertices[used], sub_faces.reshape(-1, 3)


def _run_coacd(vertices, faces, config: ObjectConfig, max_pieces: int) -> list[np.ndarray]:
    """coacd's piece vertices (the input's own vertices when coacd returns nothing)."""
    params = coacd_params(config) | dict(max_convex_hull=max_pieces)
    parts = coacd.run_coacd(coacd.Mesh(vertices, faces.astype(np.int32)), **params)
    pieces = [np.asarray(p[0], np.float64) for p in parts if len(p[0])]
    return pieces or [vertices]


def solid_hull(points: np.ndarray, min_thickness: float) -> np.ndarray:
    """Vertices of the convex hull of ``points``, thickened so that the hull has volume.

    Along each principal axis where the points span less than ``min_thickness``, the points are
    copied to both sides so that they span exactly ``min_thickness`` (flat coacd pieces,
    sheets, sticks and single points all become solids MuJoCo accepts).

    Args:
      points: ``(k, 3)``, k >= 1.
      min_thickness: metres.

    Returns:
      ``(h, 3)`` hull vertices.
    """
    pts = np.unique(np.asarray(points, np.float64), axis=0)
    centre = pts.mean(axis=0)
    for axis in _principal_axes(pts - centre):
        span = np.ptp((pts - centre) @ axis)
        if span < min_thickness:
            half = 0.5 * (min_thickness - span)
            pts = np.concatenate([pts + half * axis, pts - half * axis])
    try:
        return pts[ConvexHull(pts).vertices]
    except QhullError:
        return _box_corners(pts, min_thickness)


def reduce_hull(points: np.ndarray, max_vertices: int, min_thickness: float) -> np.ndarray:
    """At most ``max_vertices`` hull vertices spread over the hull of ``points``.

    Farthest-point selection starting at the vertex farthest from the centroid, then the hull
    of the selection (a subset of the hull vertices, so the reduced hull lies inside).

    Args:
      points: ``(k, 3)``.
      max_vertices: V >= 4.
      min_thickness: metres, passed to `solid_hull`.

    Returns:
      ``(h, 3)`` with 4 <= h <= V.
    """
    hull = solid_hull(points, min_thickness)
    if len(hull) <= max_vertices:
        return hull
    chosen = [int(np.argmax(np.sum((hull - hull.mean(axis=0)) ** 2, axis=1)))]
    dist = np.sum((hull - hull[chosen[0]]) ** 2, axis=1)
    for _ in range(max_vertices - 1):
        j = int(np.argmax(dist))
        chosen.append(j)
        dist = np.minimum(dist, np.sum((hull - hull[j]) ** 2, axis=1))
    reduced = solid_hull(hull[chosen], min_thickness)
    return reduced if len(reduced) <= max_vertices else _box_corners(reduced, min_thickness)


def hull_volume(points: np.ndarray) -> float:
    """Volume of the convex hull of ``points`` ``(k, 3)`` (0 when degenerate)."""
    try:
        return float(ConvexHull(points).volume)
    except (QhullError, ValueError):
        return 0.0


def merge_pieces(
    pieces: list[np.ndarray], piece_part: np.ndarray, max_pieces: int, min_thickness: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Merge pieces until at most ``max_pieces`` remain.

    The smallest piece (by hull volume) of a part with several pieces joins the piece of its
    part whose hull-of-union adds the least volume; once every part has one piece, the
    smallest piece joins whichever piece adds the least volume.

    Args:
      pieces: list of ``(k_i, 3)`` hull vertices.
      piece_part: ``(len(pieces),)`` int part of each piece.
      max_pieces: P >= 1.
      min_thickness: metres, passed to `solid_hull`.

    Returns:
      ``(pieces, piece_part)`` with at most P pieces.
    """
    pieces, parts = list(pieces), list(piece_part)
    volumes = [hull_volume(p) for p in pieces]
    while len(pieces) > max_pieces:
        shared = [parts.count(q) > 1 for q in parts]  # merge within parts while any can
        i = int(
            np.argmin(
                [
                    v if s or not any(shared) else np.inf
                    for v, s in zip(volumes, shared, strict=True)
                ]
            )
        )
        small, small_v, part = pieces.pop(i), volumes.pop(i), parts.pop(i)
        same_part = part in parts
        added = [
            hull_volume(np.concatenate([small, p])) - v - small_v
            if (q == part or not same_part)
            else np.inf
            for p, v, q in zip(pieces, volumes, parts, strict=True)
        ]
        j = int(np.argmin(added))
        pieces[j] = solid_hull(np.concatenate([small, pieces[j]]), min_thickness)
        volumes[j] = hull_volume(pieces[j])
    return pieces, np.asarray(parts, np.int64)


def _box_corners(points: np.ndarray, min_thickness: float) -> np.ndarray:
    """``(8, 3)`` corners of the principal-axes box of ``points``, each side >= min_thickness."""
    centre = points.mean(axis=0)
    axes = _principal_axes(points - centre)
    local = (points - centre) @ axes.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    pad = np.maximum(min_thickness - (hi - lo), 0.0) / 2
    lo, hi = lo - pad, hi + pad
    signs = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    return centre + (lo + signs * (hi - lo)) @ axes


def _principal_axes(centred: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rows: principal axes of centred points ``(k, 3)``, largest spread first."""
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return vectors.T[::-1]
