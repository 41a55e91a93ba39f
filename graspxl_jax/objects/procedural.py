"""Seeded, part-labelled procedural objects (our stand-in for PartNet, which is gated).

Each family draws its dimensions from a seeded RNG; every family's ranges pass the paper's size
filter. Names are ``<family>-<seed:04d>``; as a source they read ``procedural:<name>``.
Units are metres; z is up.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence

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


# --- The families of issue 45 (what users bring) ---------------------------------------------


def _hull(points) -> trimesh.Trimesh:
    mesh = trimesh.convex.convex_hull(np.asarray(points, np.float64))
    mesh.fix_normals()
    return mesh


def _ellipse(centre, semi, n: int = 24) -> np.ndarray:
    """``(n, 2)`` points of an axis-aligned ellipse in the xy-plane."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[centre[0] + semi[0] * np.cos(t), centre[1] + semi[1] * np.sin(t)]


def _half_ellipsoid(centre, semi, n: int = 16) -> np.ndarray:
    """Points of the upper half (z >= centre z) of an axis-aligned ellipsoid."""
    theta, phi = np.meshgrid(
        np.linspace(0, 0.5 * np.pi, n // 2 + 1), np.linspace(0, 2 * np.pi, n, endpoint=False)
    )
    unit = np.c_[
        (np.cos(theta) * np.cos(phi)).ravel(),
        (np.cos(theta) * np.sin(phi)).ravel(),
        np.sin(theta).ravel(),
    ]
    return np.asarray(centre, float) + unit * np.asarray(semi, float)


BOX_KINDS = {
    "cube": ((0.04, 0.095), (0.04, 0.095), (0.04, 0.095)),
    "cereal": ((0.18, 0.28), (0.05, 0.08), (0.24, 0.29)),
    "carton": ((0.07, 0.095), (0.07, 0.095), (0.18, 0.25)),
    "flat": ((0.12, 0.25), (0.08, 0.18), (0.012, 0.04)),
    "stick": ((0.12, 0.25), (0.025, 0.05), (0.025, 0.05)),
    "brick": ((0.1, 0.2), (0.05, 0.095), (0.04, 0.095)),
}
"""Box kinds: ``(x, y, z)`` size ranges (m); z is up, so cereal boxes and cartons stand."""


def _box_family(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    kind = list(BOX_KINDS)[rng.integers(len(BOX_KINDS))]
    size = np.array([rng.uniform(lo, hi) for lo, hi in BOX_KINDS[kind]])
    if kind == "cube":  # nearly equal sides
        size = size[0] * rng.uniform(0.9, 1.0, 3)
    # A lid: the top 10-20 % of the box, a separate part (a flap or a cap).
    lid = rng.uniform(0.1, 0.2) * size[2]
    return {
        "body": [_box((-size[0] / 2, -size[1] / 2, 0), (size[0] / 2, size[1] / 2, size[2] - lid))],
        "lid": [_box((-size[0] / 2, -size[1] / 2, size[2] - lid), size * [0.5, 0.5, 1])],
    }


CAN_KINDS = {
    "tuna": ((0.04, 0.049), (0.035, 0.05)),
    "soda": ((0.031, 0.034), (0.11, 0.16)),
    "food": ((0.036, 0.049), (0.09, 0.14)),
    "tall": ((0.026, 0.033), (0.15, 0.2)),
    "paint": ((0.042, 0.049), (0.1, 0.15)),
}
"""Can kinds: ``(radius, height)`` ranges (m) of the body."""


def _can(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    kind = list(CAN_KINDS)[rng.integers(len(CAN_KINDS))]
    (r_lo, r_hi), (h_lo, h_hi) = CAN_KINDS[kind]
    r, h = rng.uniform(r_lo, r_hi), rng.uniform(h_lo, h_hi)
    rim = rng.uniform(0.003, 0.005)  # the lid's raised rim, slightly inside the body
    return {
        "body": [_cylinder(r, 0.0, h, sections=40)],
        "lid": [_cylinder(r * rng.uniform(0.92, 0.97), h - 1e-3, h + rim, sections=40)],
    }


def _bowl(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    rim_r, depth = rng.uniform(0.06, 0.13), rng.uniform(0.04, 0.085)
    wall, bottom = rng.uniform(0.003, 0.006), rng.uniform(0.004, 0.008)
    foot_r, foot_h = rim_r * rng.uniform(0.35, 0.55), rng.uniform(0.004, 0.01)
    # The outer wall rises from the foot ring to the rim; the inner wall follows it ``wall``
    # inside (horizontally) from ``bottom`` above the floor: a cavity with walls of real
    # thickness, closed along the rim.
    s = np.linspace(0, 1, 14)
    spread = (rim_r - foot_r) * np.sqrt(1 - (1 - s) ** 2)
    outer = np.c_[foot_r + spread, foot_h + (depth - foot_h) * s]
    inner = np.c_[foot_r - wall + spread, foot_h + bottom + (depth - foot_h - bottom) * s]
    z0 = foot_h
    bowl = _revolve(
        [(0, z0), *map(tuple, outer), *map(tuple, inner[::-1]), (0, z0 + bottom)], sections=48
    )
    return {"bowl": [bowl], "base": [_cylinder(foot_r, 0.0, z0 + 1e-3, sections=48)]}


def _flat_tool(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    """A tool lying on the table along x: a spatula, a screwdriver or an open-end wrench."""
    kind = ("spatula", "screwdriver", "wrench")[rng.integers(3)]
    if kind == "spatula":
        h_len, h_wid, h_thk = (
            rng.uniform(0.12, 0.18),
            rng.uniform(0.02, 0.028),
            rng.uniform(0.011, 0.018),
        )
        b_len, b_wid, b_thk = (
            rng.uniform(0.07, 0.11),
            rng.uniform(0.06, 0.09),
            rng.uniform(0.002, 0.003),
        )
        handle = _box((0, -h_wid / 2, 0), (h_len, h_wid / 2, h_thk))
        # The blade: a plate tapering to the handle, overlapping it by 1 cm.
        outline = np.array(
            [
                (h_len - 0.01, -h_wid / 3),
                (h_len + b_len, -b_wid / 2),
                (h_len + b_len, b_wid / 2),
                (h_len - 0.01, h_wid / 3),
            ]
        )
        head = _hull(np.r_[np.c_[outline, np.zeros(4)], np.c_[outline, np.full(4, b_thk)]])
    elif kind == "screwdriver":
        h_len, h_r = rng.uniform(0.09, 0.13), rng.uniform(0.012, 0.018)
        s_len, s_r = rng.uniform(0.08, 0.15), rng.uniform(0.003, 0.004)
        turn = trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0))
        handle = trimesh.creation.cylinder(h_r, h_len, sections=24, transform=turn)
        handle.apply_translation((h_len / 2, 0, h_r))
        head = trimesh.creation.cylinder(s_r, s_len + 0.01, sections=16, transform=turn)
        head.apply_translation((h_len + s_len / 2 - 0.005, 0, h_r))
    else:
        length, wid, thk = (
            rng.uniform(0.15, 0.25),
            rng.uniform(0.018, 0.026),
            rng.uniform(0.011, 0.015),
        )
        jaw, head_w = rng.uniform(0.012, 0.022), rng.uniform(0.04, 0.055)
        prong = 0.5 * (head_w - jaw)
        handle = _box((0, -wid / 2, 0), (length, wid / 2, thk))
        # An open-end head: a block and two prongs around the jaw.
        x0, x1 = length - 0.005, length + rng.uniform(0.012, 0.018)
        x2 = x1 + rng.uniform(0.018, 0.028)
        head = trimesh.util.concatenate(
            [
                _box((x0, -head_w / 2, 0), (x1, head_w / 2, thk)),
                _box((x1 - 1e-3, -head_w / 2, 0), (x2, -head_w / 2 + prong, thk)),
                _box((x1 - 1e-3, head_w / 2 - prong, 0), (x2, head_w / 2, thk)),
            ]
        )
    return {"handle": [handle], "head": [head]}


def _shoe(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    """A closed shoe: a sole under an upper hulled from a heel-and-ankle and a toe ellipsoid.

    Narrower (8.5-9.6 cm) than the size filter's 10 cm smallest extent, which the scanned GSO
    shoes (10.3-11 cm) exceed.
    """
    length, width = rng.uniform(0.25, 0.29), rng.uniform(0.085, 0.096)
    height = rng.uniform(0.08, 0.12)
    heel_sole, toe_sole = rng.uniform(0.02, 0.035), rng.uniform(0.012, 0.02)
    # The footprint: a narrow heel and a wide forefoot, hulled.
    foot = np.r_[
        _ellipse((0.16 * length, 0), (0.16 * length, rng.uniform(0.3, 0.36) * width)),
        _ellipse((0.68 * length, 0), (0.32 * length, 0.5 * width)),
    ]
    # The sole's top slopes from the heel down to the toe.
    top = heel_sole + (toe_sole - heel_sole) * foot[:, 0] / length
    sole = _hull(np.r_[np.c_[foot, np.zeros(len(foot))], np.c_[foot, top]])
    toe_h = rng.uniform(0.045, 0.06)
    upper_width = rng.uniform(0.84, 0.92) * width
    ankle = _half_ellipsoid(
        (0.24 * length, 0, heel_sole - 0.005),
        (0.2 * length, 0.5 * upper_width * 0.9, height - heel_sole + 0.005),
    )
    toe = _half_ellipsoid(
        (0.68 * length, 0, toe_sole - 0.005),
        (0.29 * length, 0.5 * upper_width, toe_h - toe_sole + 0.005),
    )
    return {"sole": [sole], "upper": [_hull(np.r_[ankle, toe])]}


def _large(rng: np.random.Generator) -> dict[str, list[trimesh.Trimesh]]:
    """Large objects up to the size filter's limits: a tall jug or a long-handled pan."""
    if rng.integers(2) == 0:  # jug: up to 9.8 cm across, 29.5 cm tall
        r, h = rng.uniform(0.04, 0.049), rng.uniform(0.22, 0.295)
        wall, bottom = rng.uniform(0.003, 0.005), rng.uniform(0.005, 0.008)
        body = _revolve([(0, 0), (r, 0), (r, h), (r - wall, h), (r - wall, bottom), (0, bottom)])
        tube = rng.uniform(0.007, 0.01)
        arc = rng.uniform(0.06, 0.09)
        handle = _arc_tube(
            (r - 0.5 * tube, 0, 0.55 * h), arc, tube, np.radians(np.linspace(-80, 80, 17))
        )
        # Squash the handle's arc along x so that it stays within a hand's reach of the body.
        handle.apply_transform(np.diag([0.5, 1, 1, 1]))
        handle.apply_translation((0.5 * (r - 0.5 * tube), 0, 0))
        return {"body": [body], "handle": [handle]}
    # pan: up to 29.5 cm with its handle
    r, depth = rng.uniform(0.08, 0.1), rng.uniform(0.04, 0.06)
    wall, bottom = rng.uniform(0.003, 0.005), rng.uniform(0.004, 0.006)
    flare = rng.uniform(0.0, 0.015)
    body = _revolve(
        [
            (0, 0),
            (r - flare, 0),
            (r, depth),
            (r - wall, depth),
            (r - flare - wall, bottom),
            (0, bottom),
        ],
        sections=48,
    )
    h_len = min(rng.uniform(0.08, 0.11), 0.295 - 2 * r)
    h_wid, h_thk = rng.uniform(0.022, 0.03), rng.uniform(0.012, 0.018)
    z = depth - h_thk - rng.uniform(0.0, 0.01)
    handle = _box((r - wall - 0.005, -h_wid / 2, z), (r + h_len, h_wid / 2, z + h_thk))
    return {"body": [body], "handle": [handle]}


FAMILIES: dict[str, Callable[[np.random.Generator], dict[str, list[trimesh.Trimesh]]]] = {
    "mug": _mug,
    "knife": _knife,
    "wine_glass": _wine_glass,
    "bottle": _bottle,
    "scissors": _scissors,
    "hammer": _hammer,
    "box": _box_family,
    "can": _can,
    "bowl": _bowl,
    "flat_tool": _flat_tool,
    "shoe": _shoe,
    "large": _large,
}
"""Family name -> builder of its named parts from an RNG."""
PAPER_FAMILIES = ("mug", "knife", "wine_glass", "bottle", "scissors", "hammer")
"""The first six families: those of ``objects/procedural/*.txt`` and the paper tables."""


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


def split_names(split: str, families: Sequence[str] = PAPER_FAMILIES) -> list[str]:
    """Sources of one split (``train``, ``validation``, ``test``): each family x its seeds.

    Args:
      split: a key of `SPLIT_SEEDS`.
      families: by default `PAPER_FAMILIES`, those of ``objects/procedural/*.txt``; pass
        `FAMILIES` for every family.
    """
    return [f"{PROCEDURAL_PREFIX}{f}-{s:04d}" for f in families for s in SPLIT_SEEDS[split]]
