"""prepare(), the cache, the CLI and its parallel backends, on tiny generated meshes."""

import json

import coacd
import mujoco
import numpy as np
import pytest
import trimesh

from graspxl_jax.objects import (
    FilteredError,
    ObjectAsset,
    ObjectConfig,
    ObjectError,
    expand_sources,
    prepare,
    prepare_entry,
)
from graspxl_jax.objects.cli import main

pytestmark = pytest.mark.xdist_group("objects")

BOX = (0.04, 0.05, 0.06)
SOLID = ObjectConfig(mass_rule="paper", density=1000.0)  # mass = 1000 x the solid's volume
BAD = {  # file name -> expected failure code
    "empty.obj": "empty_file",
    "garbage.ply": "unreadable",
    "nan.obj": "bad_vertices",
    "flat.stl": "flat_mesh",
    "huge.stl": "implausible_size",
    "missing.urdf": "missing_mesh",
}


def _ell() -> trimesh.Trimesh:
    """An L of two boxes (8 x 2 x 2 cm arms): needs at least two convex pieces."""
    a = trimesh.creation.box((0.08, 0.02, 0.02))
    b = trimesh.creation.box((0.02, 0.08, 0.02))
    b.apply_translation((0.03, 0.03, 0))
    return trimesh.boolean.union([a, b], engine="manifold")


@pytest.fixture(scope="session")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    trimesh.creation.box(BOX).export(d / "box.stl")
    trimesh.creation.cylinder(0.02, 0.08, sections=48).export(d / "cyl.ply")
    _ell().export(d / "ell.obj")
    (d / "empty.obj").write_bytes(b"")
    (d / "garbage.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01" * 20)
    (d / "nan.obj").write_text("v nan 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 2 4\n")
    flat = trimesh.creation.box((0.1, 0.1, 0.1))
    flat.vertices[:, 2] = 0
    flat.export(d / "flat.stl")
    trimesh.creation.box((100.0, 3.0, 2.0)).export(d / "huge.stl")
    (d / "missing.urdf").write_text(
        '<robot name="r"><link name="a"><collision><geometry><mesh filename="nowhere.obj"/>'
        "</geometry></collision></link></robot>"
    )
    return d


@pytest.fixture
def coacd_calls(monkeypatch):
    """Counts calls of coacd.run_coacd (the pipeline's only coacd entry)."""
    calls = []
    real = coacd.run_coacd

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(coacd, "run_coacd", counting)
    return calls


@pytest.fixture(scope="session")
def ell_asset(inputs, tmp_path_factory):
    return prepare(inputs / "ell.obj", SOLID, cache_dir=tmp_path_factory.mktemp("cache"))


def test_cache_hit_skips_coacd(inputs, tmp_path, coacd_calls, monkeypatch):
    monkeypatch.setenv("GRASPXL_CACHE", str(tmp_path / "env_cache"))
    first = prepare(inputs / "box.stl")
    assert len(coacd_calls) == 1
    assert list((tmp_path / "env_cache").rglob(f"{first.id}.npz"))
    second = prepare(inputs / "box.stl")
    assert len(coacd_calls) == 1  # measured: no second coacd run
    assert second.id == first.id
    for a, b in zip(first.pieces, second.pieces, strict=True):
        np.testing.assert_array_equal(a, b)
    # Another config is another id: coacd runs again.
    assert prepare(inputs / "box.stl", ObjectConfig(max_hull_vertices=16)).id != first.id
    assert len(coacd_calls) == 2


def test_box_and_cylinder_mass_through_prepare(inputs, tmp_path):
    box = prepare(inputs / "box.stl", SOLID, cache_dir=tmp_path)
    assert box.mass == pytest.approx(1000 * np.prod(BOX), rel=0.02)
    cyl = prepare(inputs / "cyl.ply", SOLID, cache_dir=tmp_path)
    assert cyl.mass == pytest.approx(1000 * np.pi * 0.02**2 * 0.08, rel=0.02)
    np.testing.assert_allclose(np.sort(box.extents), np.sort(BOX), rtol=1e-5)


@pytest.mark.parametrize("scale", ["0.5", "objaverse:large", "objaverse"])
def test_scale_policies_through_prepare(inputs, tmp_path, scale):
    a = prepare(inputs / "box.stl", SOLID.replace(scale=scale), cache_dir=tmp_path)
    if scale == "0.5":
        np.testing.assert_allclose(np.sort(a.extents), np.sort(BOX) / 2, rtol=1e-5)
    else:
        lo, hi = {"large": (0.07, 0.09)}.get(a.meta["size_class"], (0.03, 0.07))
        assert lo <= a.extents.min() <= hi and a.meta["size_class"]
    assert a.mass == pytest.approx(1000 * np.prod(a.extents), rel=1e-4)


def test_asset_contract(ell_asset, tmp_path):
    a = ell_asset
    config = ObjectConfig()
    assert 2 <= a.n_pieces <= config.max_pieces and a.max_hull_vertices <= config.max_hull_vertices
    assert a.points.shape == a.normals.shape == (config.n_points, 3)
    np.testing.assert_allclose(np.linalg.norm(a.normals, axis=1), 1, atol=1e-5)
    assert a.point_graspable.all() and a.piece_graspable.shape == (a.n_pieces,)
    # Origin at the centre of mass: the L's vertices average far from it, its volume does not.
    assert a.mass == pytest.approx(1000 * (0.08 * 0.02 * 0.02 * 2 - 0.02**3), rel=0.02)
    assert 0.5 < a.meta["fidelity"] <= 1.0
    a.save(tmp_path / "ell")
    b = ObjectAsset.load(tmp_path / "ell")
    assert b.id == a.id and b.meta == a.meta and b.n_pieces == a.n_pieces


def test_pieces_compile_in_mujoco_with_the_asset_mass(ell_asset):
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="obj")
    body.add_freejoint()
    volume = 0.0
    for i, piece in enumerate(ell_asset.pieces):
        spec.add_mesh(name=f"p{i}", uservert=piece.astype(np.float64).ravel().tolist())
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"p{i}", density=1000.0)
        volume += trimesh.Trimesh(piece).convex_hull.volume
    model = spec.compile()
    assert model.nmesh == ell_asset.n_pieces
    # Overlapping hulls count twice in MuJoCo: its mass bounds the asset's from above.
    assert ell_asset.mass * 0.9 < model.body_mass[1] == pytest.approx(1000 * volume, rel=1e-3)
    np.testing.assert_allclose(model.body_ipos[1], 0, atol=0.01)


def test_graspable_selector_labels_and_empty_selection(inputs, tmp_path, coacd_calls):
    top = {"halfspace": {"normal": [0, 0, 1], "offset": 0.0}}
    a = prepare(inputs / "box.stl", graspable=top, cache_dir=tmp_path)
    frac = a.point_graspable.mean()
    assert 0.2 < frac < 0.6
    assert (a.points[a.point_graspable][:, 2] >= -0.005).all()  # centred box: z >= 0 is top
    nothing = {"sphere": {"center": [1, 1, 1], "radius": 0.01}}
    n_calls = len(coacd_calls)
    with pytest.raises(ObjectError, match="select none") as err:
        prepare(inputs / "box.stl", graspable=nothing, cache_dir=tmp_path)
    assert err.value.code == "empty_graspable" and len(coacd_calls) == n_calls
    line = prepare_entry(inputs / "box.stl", graspable=nothing, cache_dir=tmp_path).line
    assert line["status"] == "failed" and line["code"] == "empty_graspable"


def test_per_face_labels(inputs, tmp_path):
    box = trimesh.load(inputs / "box.stl", process=False)
    labels = box.triangles_center[:, 0] > 0.019  # the +x side only
    a = prepare(inputs / "box.stl", labels=labels, cache_dir=tmp_path)
    assert a.point_graspable.any() and not a.point_graspable.all()
    np.testing.assert_allclose(a.normals[a.point_graspable] @ [1, 0, 0], 1, atol=1e-5)


def test_filtered_object(tmp_path):
    tiny = trimesh.creation.box((0.005, 0.05, 0.05))
    with pytest.raises(FilteredError) as err:
        prepare(tiny, cache_dir=tmp_path)
    assert err.value.code == "too_thin"
    assert prepare_entry(tiny, cache_dir=tmp_path).line["status"] == "filtered"


def test_cli_writes_a_line_per_input(inputs, tmp_path):
    out = tmp_path / "out"
    code = main(["prepare", str(inputs), "--out", str(out), "--jobs", "1", "--quiet",
                 "--cache-dir", str(tmp_path / "cache")])  # fmt: skip
    assert code == 0
    lines = {pathlib_name(x["source"]): x for x in map(json.loads, open(out / "manifest.jsonl"))}
    assert set(lines) == set(BAD) | {"box.stl", "cyl.ply", "ell.obj"}
    for name, expected in BAD.items():
        assert lines[name]["status"] == "failed" and lines[name]["code"] == expected, name
        assert lines[name]["reason"].startswith(expected + ": ")
    for name in ("box.stl", "cyl.ply", "ell.obj"):
        line = lines[name]
        assert line["status"] == "ok" and line["n_pieces"] <= 8 and line["max_hull_vertices"] <= 32
        assert ObjectAsset.load(out / line["asset"]).id == line["id"]
        assert line["mass_kg"] > 0 and len(line["extents_m"]) == 3
    assert json.loads((out / "summary.json").read_text())["inputs"] == len(lines)
    # The output folder is a source of its own: its ok assets, loaded as they are (no coacd).
    sources = expand_sources([str(out)])
    assert sorted(sources) == sorted(str(out / f"{x['asset']}.npz") for x in lines.values()
                                     if x["status"] == "ok")  # fmt: skip
    assert {prepare(s).id for s in sources} == {x["id"] for x in lines.values() if x["id"]}
    (out / "assets" / "broken.npz").write_bytes(b"not a zip")
    ok_json = next(out / f"{x['asset']}.json" for x in lines.values() if x["asset"])
    (out / "assets" / "broken.json").write_text(ok_json.read_text())
    line = prepare_entry(out / "assets" / "broken.npz").line
    assert line["status"] == "failed" and line["code"] == "unreadable"


def pathlib_name(source: str) -> str:
    return source.rsplit("/", 1)[-1]


def test_process_pool_and_ray_give_identical_manifests(inputs, tmp_path):
    pytest.importorskip("ray")
    srcs = [str(inputs / n) for n in ("box.stl", "ell.obj", "empty.obj", "huge.stl")]
    common = ["--jobs", "2", "--quiet", "--no-cache"]
    assert main(["prepare", *srcs, "--out", str(tmp_path / "pool"), *common]) == 0
    assert main(["prepare", *srcs, "--out", str(tmp_path / "ray"), "--ray", *common]) == 0
    pool = (tmp_path / "pool" / "manifest.jsonl").read_text()
    assert pool == (tmp_path / "ray" / "manifest.jsonl").read_text()
    assert len(pool.splitlines()) == 4
