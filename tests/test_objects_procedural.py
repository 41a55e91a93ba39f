"""Procedural part-labelled families and their split lists."""

import pathlib

import numpy as np
import pytest

from graspxl_jax.objects import (
    FAMILIES,
    ObjectConfig,
    ObjectError,
    make_procedural,
    prepare,
    split_names,
)
from graspxl_jax.objects.physics import reference_solid
from graspxl_jax.objects.procedural import PAPER_FAMILIES, SPLIT_SEEDS
from graspxl_jax.objects.scale import check_filter

OBJECTS = pathlib.Path(__file__).resolve().parents[1] / "objects" / "procedural"
PARTS = {
    "mug": {"body", "handle"},
    "knife": {"blade", "handle"},
    "wine_glass": {"bowl", "stem", "base"},
    "bottle": {"body", "cap"},
    "scissors": {"blades", "rings"},
    "hammer": {"head", "handle"},
    "box": {"body", "lid"},
    "can": {"body", "lid"},
    "bowl": {"bowl", "base"},
    "flat_tool": {"handle", "head"},
    "shoe": {"sole", "upper"},
    "large": {"body", "handle"},
}
SIZES = {
    # family: (smallest, largest) extent range (m) over seeds; the filter allows 1-10 cm, 30 cm
    "box": ((0.012, 0.095), (0.04, 0.29)),
    "can": ((0.035, 0.098), (0.06, 0.205)),
    "bowl": ((0.04, 0.085), (0.12, 0.26)),
    "flat_tool": ((0.011, 0.036), (0.18, 0.29)),
    "shoe": ((0.08, 0.096), (0.25, 0.29)),
    "large": ((0.04, 0.098), (0.22, 0.295)),
}
SEED0 = {
    # sha256 of procedural:<family>-0000 and -0130 before the families of issue 45: the
    # behaviour check and the lists depend on them staying byte-identical
    "mug": ("98f18a8144c71b18", "b37f8ebe2c14488d"),
    "knife": ("33d15ddad3aa337a", "a383082576ff7794"),
    "wine_glass": ("4f915b3002996bc5", "3b3824338cc284df"),
    "bottle": ("ee4cfb97e957878a", "4516f45c6e96d4c5"),
    "scissors": ("77afc0658c3dae2d", "7be6bf60796866b8"),
    "hammer": ("294ee36bbb96e69d", "266585063765bfb4"),
}


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_family_parts_sizes_and_seeds(family):
    meshes = [make_procedural(f"{family}-{seed}") for seed in (0, 1, 57)]
    for mesh in meshes:
        assert set(mesh.part_names) == PARTS[family]
        assert set(np.unique(mesh.face_part)) == set(range(len(mesh.part_names)))
        solid, _ = reference_solid(mesh.to_trimesh())
        check_filter(mesh.extents, solid.volume, ObjectConfig())  # passes the paper's filter
    assert len({m.digest for m in meshes}) == 3  # seeds change dimensions
    assert make_procedural(f"procedural:{family}-0001").digest == meshes[1].digest


def test_paper_families_are_unchanged():
    assert tuple(FAMILIES)[: len(PAPER_FAMILIES)] == PAPER_FAMILIES == tuple(SEED0)
    for family, digests in SEED0.items():
        got = tuple(make_procedural(f"{family}-{s:04d}").digest[:16] for s in (0, 130))
        assert got == digests, family


@pytest.mark.parametrize("family", sorted(set(FAMILIES) - set(PAPER_FAMILIES)))
def test_new_families_sizes_watertight_parts_and_seeds(family):
    """Over 40 seeds: plausible sizes inside the filter, every part closed (a bowl's cavity is
    a wall of real thickness, not an open sheet), the same mesh for the same seed."""
    (lo_small, hi_small), (lo_large, hi_large) = SIZES[family]
    digests = set()
    for seed in range(40):
        mesh = make_procedural(f"{family}-{seed:04d}")
        small, _, large = sorted(mesh.extents)
        assert lo_small - 1e-9 <= small <= hi_small + 1e-9, (seed, mesh.extents)
        assert lo_large - 1e-9 <= large <= hi_large + 1e-9, (seed, mesh.extents)
        tm = mesh.to_trimesh()
        for i, part in enumerate(mesh.part_names):
            sub = tm.submesh([np.flatnonzero(mesh.face_part == i)], append=True)
            assert sub.is_watertight and sub.volume > 0, (seed, part)
        solid, method = reference_solid(tm)
        assert method != "convex_hull", seed
        check_filter(mesh.extents, solid.volume, ObjectConfig())
        digests.add(mesh.digest)
    assert len(digests) == 40  # seeds change dimensions (test_family_parts_sizes_and_seeds:
    # the same seed gives the same digest, that is the same vertices and faces)


def test_bowl_is_open_with_a_thin_wall():
    """The bowl's volume is a thin shell: far below that of its convex hull (its cavity)."""
    for seed in range(5):
        tm = make_procedural(f"bowl-{seed:04d}").to_trimesh()
        assert tm.volume < 0.3 * tm.convex_hull.volume, seed


def test_shoes_pass_the_filter_and_are_shoe_like():
    from graspxl_jax.objects import splits

    for seed in range(10):
        m = splits.measure(f"procedural:shoe-{seed:04d}")
        assert m.status == "ok", (seed, m.code)
        assert "shoe" in splits.categories(m), seed
        assert min(m.extents) < 0.10 and m.extents[2] < max(m.extents)


def test_unknown_procedural_name():
    with pytest.raises(ObjectError, match="family"):
        make_procedural("teapot-3")


def test_split_lists_match_the_generator():
    seen = set()
    for split, seeds in SPLIT_SEEDS.items():
        lines = (OBJECTS / f"{split}.txt").read_text().splitlines()
        names = [ln for ln in lines if ln and not ln.startswith("#")]
        assert names == split_names(split) and len(names) == len(PAPER_FAMILIES) * len(seeds)
        assert not seen & set(names)
        seen |= set(names)


@pytest.mark.xdist_group("objects")
def test_part_selector_labels_pieces(tmp_path):
    a = prepare("procedural:hammer-0003", graspable={"part": "handle"}, cache_dir=tmp_path)
    assert sorted(a.meta["piece_part"]) == ["handle", "head"]
    by_part = dict(zip(a.meta["piece_part"], a.piece_graspable.tolist(), strict=True))
    assert by_part == {"handle": True, "head": False}
    head_top = a.points[:, 2].max()
    assert not a.point_graspable[a.points[:, 2] > head_top - 0.01].any()
