"""Synthetic convex-piece objects for benchmarks and tests: no coacd, no files, no network."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from graspxl_jax.objects.asset import ObjectAsset


def synthetic_assets(k: int, n_pieces: int, n_vertices: int = 32, seed: int = 0):
    """K convex-piece objects (P, P-1, ..., 1, P, ... pieces of <= V hull vertices), no coacd.

    Object 0 uses all P slots, so a K = 1 batch is the single-object worst case.

    Each piece is the hull of random points in a box 2-5 cm wide; pieces are stacked along z,
    so object sizes vary from 3 to ~20 cm. Mass and inertia are those of the pieces' boxes at
    500 kg/m^3 (approximate, fine for throughput).
    """
    rng = np.random.default_rng(seed)
    assets = []
    for i in range(k):
        p = n_pieces - i % n_pieces
        pieces, z = [], 0.0
        for _ in range(p):
            half = rng.uniform(0.01, 0.025, 3)
            pts = rng.uniform(-half, half, (200, 3)) + [0, 0, z + half[2]]
            hull = pts[ConvexHull(pts).vertices]
            if len(hull) > n_vertices:
                hull = hull[rng.choice(len(hull), n_vertices, replace=False)]
            pieces.append(hull)
            z += 2 * half[2]
        allv = np.concatenate(pieces)
        com = allv.mean(0)
        pieces = tuple((pc - com).astype(np.float32) for pc in pieces)
        ext = np.ptp(allv, axis=0)
        mass = 500.0 * float(np.prod(ext)) * 0.6
        inertia = (
            mass
            / 12.0
            * np.array(
                [ext[1] ** 2 + ext[2] ** 2, ext[0] ** 2 + ext[2] ** 2, ext[0] ** 2 + ext[1] ** 2]
            )
        )
        surf = np.concatenate(pieces)
        idx = rng.choice(len(surf), 200)
        pts = surf[idx]
        normals = pts / np.maximum(np.linalg.norm(pts, axis=1, keepdims=True), 1e-6)
        assets.append(
            ObjectAsset(
                id=f"synthetic-{seed}-{i}",
                name=f"synthetic_{i}",
                pieces=pieces,
                mass=mass,
                inertia=inertia,
                inertia_quat=np.array([1.0, 0, 0, 0]),
                friction=1.0,
                points=pts.astype(np.float32),
                normals=normals.astype(np.float32),
                point_graspable=np.ones(len(pts), bool),
                piece_graspable=np.ones(p, bool),
                extents=ext.astype(np.float32),
            )
        )
    return assets
