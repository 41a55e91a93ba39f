"""`ObjectAsset`: everything the scene and env need about one prepared object.

All arrays are float32/bool NumPy, in the *object frame*: origin at the centre of mass, axes
those of the (scaled) source mesh. Produced by the objects pipeline (CPU), consumed by
``graspxl_jax.scene``. Never imported by jitted code.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np

ASSET_VERSION = 1


@dataclasses.dataclass(frozen=True)
class ObjectAsset:
    """One object, decomposed into convex pieces, with physics and graspable labels.

    Attributes:
      id: content id (hash of source bytes + preparation parameters).
      name: human name (file stem or procedural family + seed).
      pieces: tuple of P arrays ``(V_i, 3)``: hull vertices of each convex piece, V_i <= V.
      mass: kg.
      inertia: ``(3,)`` principal moments (kg m^2) about the centre of mass.
      inertia_quat: ``(4,)`` w,x,y,z rotation from the object frame to the principal axes.
      friction: sliding friction coefficient.
      points: ``(N, 3)`` surface samples.
      normals: ``(N, 3)`` outward unit normals at ``points``.
      point_graspable: ``(N,)`` bool.
      piece_graspable: ``(P,)`` bool: a piece is graspable if most of its surface is.
      extents: ``(3,)`` axis-aligned bounding-box size (m).
      meta: free JSON-able metadata (source path, scale, fidelity, part names, ...).
    """

    id: str
    name: str
    pieces: tuple[np.ndarray, ...]
    mass: float
    inertia: np.ndarray
    inertia_quat: np.ndarray
    friction: float
    points: np.ndarray
    normals: np.ndarray
    point_graspable: np.ndarray
    piece_graspable: np.ndarray
    extents: np.ndarray
    meta: dict = dataclasses.field(default_factory=dict)

    @property
    def n_pieces(self) -> int:
        return len(self.pieces)

    @property
    def max_hull_vertices(self) -> int:
        return max(len(p) for p in self.pieces)

    def save(self, path: str | pathlib.Path) -> None:
        """Write ``<path>.npz`` (arrays) and ``<path>.json`` (scalars and metadata)."""
        path = pathlib.Path(path)
        arrays = {f"piece_{i}": p for i, p in enumerate(self.pieces)}
        arrays.update(
            inertia=self.inertia,
            inertia_quat=self.inertia_quat,
            points=self.points,
            normals=self.normals,
            point_graspable=self.point_graspable,
            piece_graspable=self.piece_graspable,
            extents=self.extents,
        )
        np.savez(path.with_suffix(".npz"), **arrays)
        info = dict(
            version=ASSET_VERSION,
            id=self.id,
            name=self.name,
            n_pieces=self.n_pieces,
            mass=float(self.mass),
            friction=float(self.friction),
            meta=self.meta,
        )
        path.with_suffix(".json").write_text(json.dumps(info, indent=1))

    @classmethod
    def load(cls, path: str | pathlib.Path) -> ObjectAsset:
        """Read an asset written by `save` (``path`` with or without suffix)."""
        path = pathlib.Path(path)
        info = json.loads(path.with_suffix(".json").read_text())
        if info.get("version") != ASSET_VERSION:
            raise ValueError(f"{path}: asset version {info.get('version')} != {ASSET_VERSION}")
        with np.load(path.with_suffix(".npz")) as z:
            pieces = tuple(z[f"piece_{i}"] for i in range(info["n_pieces"]))
            return cls(
                id=info["id"],
                name=info["name"],
                pieces=pieces,
                mass=info["mass"],
                inertia=z["inertia"],
                inertia_quat=z["inertia_quat"],
                friction=info["friction"],
                points=z["points"],
                normals=z["normals"],
                point_graspable=z["point_graspable"],
                piece_graspable=z["piece_graspable"],
                extents=z["extents"],
                meta=info["meta"],
            )
