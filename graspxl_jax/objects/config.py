"""`ObjectConfig`: every parameter of the objects pipeline, validated on construction."""

from __future__ import annotations

import dataclasses
import json

SCALE_CLASSES = {"small": (0.03, 0.05), "medium": (0.05, 0.07), "large": (0.07, 0.09)}
"""Objaverse rule of the paper: target minimum bounding-box dimension (m) per size class."""


@dataclasses.dataclass(frozen=True)
class ObjectConfig:
    """Parameters of `prepare`. Every field takes part in the cache key.

    Attributes:
      max_pieces: P, most convex pieces per object.
      max_hull_vertices: V, most vertices per piece hull.
      n_points: N, surface samples (with normals and graspable labels).
      density: kg/m^3 (the paper uses one fixed density without giving it; we use water's).
      friction: sliding friction coefficient (3.0 on all contacts in the original code).
      scale: ``"keep"``, a factor such as ``"0.001"``, ``"objaverse"`` (size class drawn per
        object) or ``"objaverse:small"`` / ``":medium"`` / ``":large"``.
      apply_filter: reject objects outside the paper's size rules (status ``filtered``).
      min_width_range: allowed minimum bounding-box dimension (m), paper: 1-10 cm.
      max_extent: largest allowed bounding-box dimension (m), paper: 30 cm.
      min_volume: smallest allowed volume (m^3), paper: 8 cm^3.
      plausible_extent: a scaled mesh wider than this (m) or narrower than 1/1000 of it is a
        failure (wrong units), whatever ``apply_filter`` says.
      min_piece_thickness: flat pieces are thickened to this (m) so MuJoCo gets volume > 0.
      coacd_threshold: coacd concavity threshold (lower = more, finer pieces, slower).
      coacd_resolution: coacd surface samples per cut evaluation.
      coacd_mcts_iterations: coacd tree-search iterations per cut.
      coacd_mcts_nodes: coacd tree-search children per node.
      coacd_mcts_max_depth: coacd tree-search depth.
      coacd_preprocess: ``"auto"`` (remesh only non-manifold input), ``"on"`` or ``"off"``.
      coacd_preprocess_resolution: voxel resolution of coacd's remeshing.
      seed: seeds coacd, surface sampling and the Objaverse scale draw.
    """

    max_pieces: int = 8
    max_hull_vertices: int = 32
    n_points: int = 200
    density: float = 1000.0
    friction: float = 3.0
    scale: str = "keep"
    apply_filter: bool = True
    min_width_range: tuple[float, float] = (0.01, 0.10)
    max_extent: float = 0.30
    min_volume: float = 8e-6
    plausible_extent: float = 2.0
    min_piece_thickness: float = 1e-3
    coacd_threshold: float = 0.08
    coacd_resolution: int = 500
    coacd_mcts_iterations: int = 20
    coacd_mcts_nodes: int = 10
    coacd_mcts_max_depth: int = 2
    coacd_preprocess: str = "auto"
    coacd_preprocess_resolution: int = 30
    seed: int = 0

    def __post_init__(self):
        if self.max_pieces < 1:
            raise ValueError(f"max_pieces must be >= 1, got {self.max_pieces}")
        if self.max_hull_vertices < 4:
            raise ValueError(f"max_hull_vertices must be >= 4, got {self.max_hull_vertices}")
        if self.n_points < 1:
            raise ValueError(f"n_points must be >= 1, got {self.n_points}")
        if not self.density > 0 or not self.friction >= 0:
            raise ValueError(
                f"need density > 0 and friction >= 0, got {self.density}, {self.friction}"
            )
        if self.coacd_preprocess not in ("auto", "on", "off"):
            raise ValueError(f"coacd_preprocess must be auto|on|off, got {self.coacd_preprocess!r}")
        object.__setattr__(self, "min_width_range", tuple(float(x) for x in self.min_width_range))
        parse_scale(self.scale)

    def to_dict(self) -> dict:
        """JSON-able dict of all fields (tuples become lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def replace(self, **changes) -> ObjectConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def parse_scale(scale: str | float) -> tuple[str, float | None]:
    """Split a scale policy into ``(kind, value)``.

    Returns:
      ``("keep", None)``, ``("factor", f)``, ``("objaverse", None)`` (class drawn per object)
      or ``("objaverse:<class>", None)``.

    Raises:
      ValueError: for anything else.
    """
    text = str(scale).strip().lower()
    if text == "keep":
        return "keep", None
    if text == "objaverse" or text.removeprefix("objaverse:") in SCALE_CLASSES:
        return text, None
    try:
        factor = float(text)
    except ValueError:
        factor = float("nan")
    if not factor > 0 or factor == float("inf"):
        raise ValueError(
            f"scale must be 'keep', a positive factor, 'objaverse' or "
            f"'objaverse:small|medium|large', got {scale!r}"
        )
    return "factor", factor
