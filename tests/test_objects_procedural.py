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
from graspxl_jax.objects.procedural import SPLIT_SEEDS
from graspxl_jax.objects.scale import check_filter

OBJECTS = pathlib.Path(__file__).resolve().parents[1] / "objects" / "procedural"
PARTS = {
    "mug": {"body", "handle"},
    "knife": {"blade", "handle"},
    "wine_glass": {"bowl", "stem", "base"},
    "bottle": {"body", "cap"},
    "scissors": {"blades", "rings"},
    "hammer": {"head", "handle"},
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


def test_unknown_procedural_name():
    with pytest.raises(ObjectError, match="family"):
        make_procedural("teapot-3")


def test_split_lists_match_the_generator():
    seen = set()
    for split, seeds in SPLIT_SEEDS.items():
        lines = (OBJECTS / f"{split}.txt").read_text().splitlines()
        names = [ln for ln in lines if ln and not ln.startswith("#")]
        assert names == split_names(split) and len(names) == len(FAMILIES) * len(seeds)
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
