"""`ObjectConfig`: every parameter of the objects pipeline, validated on construction."""

from __future__ import annotations

import dataclasses
import json

MASS_RULES = ("shell", "paper", "urdf")
"""How `prepare` gives an object its mass (``ObjectConfig.mass_rule``; docs/objects.md, Physics)."""

SHELL_DENSITY = 1000.0
"""kg/m^3, the wall material of the ``shell`` rule when ``ObjectConfig.density`` is None."""

PAPER_DENSITY = 980.0
"""kg/m^3, the one solid density of the paper's protocol (``mass_rule="paper"``)."""

SCALE_CLASSES = {"small": (0.03, 0.05), "medium": (0.05, 0.07), "large": (0.07, 0.09)}
"""Objaverse rule of the paper: target minimum bounding-box dimension (m) per size class."""


@dataclasses.dataclass(frozen=True)
class ObjectConfig:
    """Parameters of `prepare`. Every field takes part in the cache key.

    Attributes:
      max_pieces: P, most convex pieces per object.
      max_hull_vertices: V, most vertices per piece hull.
      n_points: N, surface samples (with normals and graspable labels).
      mass_rule: ``"shell"`` (default): the object's own solid, hollowed to a wall of
        ``wall_thickness`` where it is thicker, or for an open surface a wall of that thickness
        behind each face, at ``density``; ``"paper"``: the paper's protocol, its solid (the
        convex hull of an open mesh) at one density, 980 kg/m^3 unless ``density`` is given;
        ``"urdf"``: a URDF's own ``<inertial>`` of each link (mass, centre of mass, inertia),
        the links joined as one rigid body, as the paper's simulator reads its objects (a
        source without one on every link takes the ``shell`` rule).
      density: kg/m^3 the user gives, or None for the rule's (``shell``, ``urdf``: 1000,
        ``paper``: 980).
        A given density wins over a mass the source states.
      wall_thickness: m, the wall of the ``shell`` rule (4 mm: fitted on the YCB masses).
      mass: kg the user gives, or None. It wins over everything; the rule's mass distribution
        (centre of mass, inertia) is scaled to it. One value for every object of a run.
      source_mass: use the mass a source states (a URDF's ``<inertial><mass>``, summed over its
        links) when neither ``mass`` nor ``density`` is given.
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
    mass_rule: str = "shell"
    density: float | None = None
    wall_thickness: float = 0.004
    mass: float | None = None
    source_mass: bool = True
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
        if not self.friction >= 0:
            raise ValueError(f"need friction >= 0, got {self.friction}")
        for name in ("density", "mass"):
            value = getattr(self, name)
            if value is not None and not (0 < value < float("inf")):
                raise ValueError(f"{name} must be a positive number or None, got {value!r}")
        if not 0 < self.wall_thickness < float("inf"):
            raise ValueError(f"wall_thickness must be > 0 (m), got {self.wall_thickness!r}")
        if self.mass_rule not in MASS_RULES:
            raise ValueError(f"mass_rule must be one of {MASS_RULES}, got {self.mass_rule!r}")
        if self.coacd_preprocess not in ("auto", "on", "off"):
            raise ValueError(f"coacd_preprocess must be auto|on|off, got {self.coacd_preprocess!r}")
        object.__setattr__(self, "min_width_range", tuple(float(x) for x in self.min_width_range))
        parse_scale(self.scale)

    def material_density(self) -> float:
        """kg/m^3: ``density``, else the rule's (`SHELL_DENSITY` or `PAPER_DENSITY`)."""
        if self.density is not None:
            return float(self.density)
        return PAPER_DENSITY if self.mass_rule == "paper" else SHELL_DENSITY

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
