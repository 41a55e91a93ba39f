"""Seeded, part-labelled procedural objects (our stand-in for PartNet, which is gated).

Each family draws its dimensions from a seeded RNG; every family's ranges pass the paper's size
filter. Names are ``<family>-<seed:04d>``; as a source they read ``procedural:<name>``.
Units are metres; z is up.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np
import trimesh

from graspxl_jax.objects.errors import ObjectError
from graspxl_jax.objects.load import LabelledMesh, from_parts

PROCEDURAL_PREFIX = "procedural:"
PROCEDURAL_VERSION = 1
SPLIT_SEEDS = {"train": range(0, 100), "validation": range(100, 110), "test": range(110, 130)}
"""Seeds of each split, the same for every family (disjoint ranges)."""


def _revolve(profile: list[tuple[float, float]], sections: int = 32) -> trimesh.Trimesh:
    """Solid of revolution about z of a closed ``(r, z)`` profile starting and ending at r=0."""
    mesh = trimesh.creation.revolve(np.asarray(profile, np.float64), sections=sections)
    mesh.fix_normals()
    return mesh


def _cylinder(radius: float, z0: float, z1: float, sections: int = 32) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius, z1 - z0, sections=sections)
    mesh.apply_translation((0, 0, 0.5 * (z0 + z1)))
    return mesh


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(hi - lo, trimesh.transformations.translation_matrix((lo + hi) / 2))


def _arc_tube(centre, radius: float, tube: float, angles, sides: int = 12) -> trimesh.Trimesh:
    """A capped tube of radius ``tube`` along an arc in the xz-plane around ``centre``."""
    centre = np.asarray(centre, float)
    rings = []
    for t in angles:
        radial = np.array([np.cos(t), 0.0, np.sin(t)])
        phi = np.linspace(0, 2 * np.pi, sides, endpoint=False)[:, None]
        rings.append(
            centre + radius * radial + tube * (np.cos(phi) * radial + np.sin(phi) * [0, 1, 0])
        )
    k = len(rings)
    verts = np.concatenate([*rings, [rings[0].mean(axis=0)], [rings[-1].mean(axis=0)]])
    faces = []
    for i in range(k - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            faces += [[a, b, b + sides], [a, b + sides, a + sides]]
    for j in range(sides):
        faces.append([k * sides, (j + 1) % sides, j])
        faces.append([k * sides + 1, (k - 1) * sides + j, (k - 1) * sides + (j + 1) % sides])
    mesh = trimesh.Trimesh(verts, faces, process=False)
    mesh.fix_normals()
    return mesh


def _mug(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    r, h = rng.uniform(0.035, 0.047), rng.uniform(0.08, 0.11)
    wall, bottom = rng.uniform(0.004, 0.006), rng.uniform(0.005, 0.008)
    body = _revolve([(0, 0), (r, 0), (r, h), (r - wall, h), (r - wall, bottom), (0, bottom)])
    tube = rng.uniform(0.005, 0.007)
    arc = min(rng.uniform(0.025, 0.035), 0.5 * h - tube - 0.005)
    handle = _arc_tube((r, 0, 0.5 * h), arc, tube, np.radians(np.linspace(-100, 100, 17)))
    return {"body": [body], "handle": [handle]}


def _knife(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    length, width, thick = (
        rng.uniform(0.10, 0.16),
        rng.uniform(0.018, 0.03),
        rng.uniform(2e-3, 3e-3),
    )
    outline = np.array([(-0.005, 0), (0.8 * length, 0), (length, 0.7 * width), (-0.005, width)])
    blade = trimesh.convex.convex_hull(
        np.concatenate(
            [np.c_[outline, np.full(4, -thick / 2)], np.c_[outline, np.full(4, thick / 2)]]
        )
    )
    h_len, h_wid, h_thk = (
        rng.uniform(0.09, 0.12),
        rng.uniform(0.02, 0.028),
        rng.uniform(0.012, 0.02),
    )
    y0 = 0.5 * width - 0.5 * h_wid
    handle = _box((-h_len, y0, -h_thk / 2), (0.0, y0 + h_wid, h_thk / 2))
    return {"blade": [blade], "handle": [handle]}


def _wine_glass(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    base_r, base_h = rng.uniform(0.03, 0.04), rng.uniform(0.004, 0.006)
    stem_r, stem_h = rng.uniform(0.004, 0.006), rng.uniform(0.05, 0.08)
    bowl_r, bowl_h = rng.uniform(0.035, 0.045), rng.uniform(0.06, 0.09)
    wall, bottom = rng.uniform(0.002, 0.003), rng.uniform(0.006, 0.01)
    z0 = base_h + stem_h
    t = np.linspace(0, 1, 12)
    outer = [(bowl_r * np.sqrt(1 - (1 - s) ** 2), z0 + bowl_h * s) for s in t]
    k = (bowl_r - wall) / bowl_r
    inner = [
        (k * rr, z0 + bottom + (bowl_h - bottom) * s) for (rr, _), s in zip(outer, t, strict=True)
    ]
    bowl = _revolve([(0, z0), *outer[1:], *inner[::-1][:-1], (0, z0 + bottom)])
    return {
        "bowl": [bowl],
        "stem": [_cylinder(stem_r, base_h - 1e-3, z0 + 2e-3, sections=16)],
        "base": [_cylinder(base_r, 0.0, base_h)],
    }


def _bottle(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    r, h = rng.uniform(0.025, 0.04), rng.uniform(0.12, 0.2)
    neck_r, neck = rng.uniform(0.01, 0.015), rng.uniform(0.02, 0.03)
    shoulder = rng.uniform(0.02, 0.04)
    h1 = h - neck - shoulder
    body = _revolve([(0, 0), (r, 0), (r, h1), (neck_r, h1 + shoulder), (neck_r, h), (0, h)])
    cap_h = rng.uniform(0.015, 0.025)
    return {"body": [body], "cap": [_cylinder(neck_r + 0.002, h - 0.5 * cap_h, h + 0.5 * cap_h)]}


def _scissors(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    length, angle = rng.uniform(0.08, 0.11), np.radians(rng.uniform(8, 15))
    thick, ring_r, ring_t = 3e-3, rng.uniform(0.012, 0.016), rng.uniform(0.0052, 0.0065)
    outline = np.array([(-0.01, -0.006), (length, -0.002), (length, 0.002), (-0.01, 0.006)])
    blades, rings = [], []
    for side, z in ((1, 0.0), (-1, thick)):
        pts = np.concatenate([np.c_[outline, np.full(4, z)], np.c_[outline, np.full(4, z + thick)]])
        turn = trimesh.transformations.rotation_matrix(side * angle, (0, 0, 1))
        blades.append(trimesh.convex.convex_hull(pts @ turn[:3, :3].T))
        # A finger ring behind the pivot, joined to it by a shank.
        back = turn[:3, :3] @ np.array([-1.0, 0.0, 0.0])
        ring = trimesh.creation.torus(ring_r, ring_t, major_sections=24, minor_sections=10)
        ring.apply_translation(back * (0.02 + ring_r) + [0, 0, thick])
        shank = _box((-0.011, -0.002, z), (0.011, 0.002, z + thick))
        shank.apply_transform(turn)
        shank.apply_translation(back * 0.011)
        rings += [ring, shank]
    return {"blades": blades, "rings": rings}


def _hammer(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    length = rng.uniform(0.18, 0.24)
    hx, hy = rng.uniform(0.02, 0.03), rng.uniform(0.015, 0.025)
    head_len, head_w = rng.uniform(0.08, 0.12), rng.uniform(0.025, 0.035)
    handle = _box((-hx / 2, -hy / 2, 0), (hx / 2, hy / 2, length))
    head = _box((-head_len / 2, -head_w / 2, length - head_w), (head_len / 2, head_w / 2, length))
    head.apply_translation((0, 0, 0.5 * head_w))
    return {"head": [head], "handle": [handle]}


FAMILIES: dict[str, Callable[[np.random.Generator], dict[str, list[trimesh.Trimesh]]]] = {
    "mug": _mug,
    "knife": _knife,
    "wine_glass": _wine_glass,
    "bottle": _bottle,
    "scissors": _scissors,
    "hammer": _hammer,
}
"""Family name -> builder of its named parts from an RNG."""


def make_procedural(name: str) -> LabelledMesh:
    """Build ``<family>-<seed>`` (e.g. ``mug-0007``; a ``procedural:`` prefix is allowed).

    Raises:
      ObjectError: ``unknown_procedural`` for an unknown family or a seed that is not an int.
    """
    name = name.removeprefix(PROCEDURAL_PREFIX)
    family, _, seed_text = name.rpartition("-")
    if family not in FAMILIES or not seed_text.isdigit():
        raise ObjectError(
            "unknown_procedural",
            f"{name!r}: expected <family>-<seed> with family in {list(FAMILIES)}",
        )
    seed = int(seed_text)
    rng = np.random.default_rng([zlib.crc32(family.encode()), seed, PROCEDURAL_VERSION])
    parts = {
        part: trimesh.util.concatenate(meshes) for part, meshes in FAMILIES[family](rng).items()
    }
    return from_parts(parts, f"{family}-{seed:04d}")


def split_names(split: str) -> list[str]:
    """Sources of one split (``train``, ``validation``, ``test``): every family x its seeds."""
    return [f"{PROCEDURAL_PREFIX}{f}-{s:04d}" for f in FAMILIES for s in SPLIT_SEEDS[split]]
