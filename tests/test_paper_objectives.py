"""The paper's objectives (its label pickles) as ours: the safe unpickler, the conversion, its
errors, the source frame carried to the world (`to_world`), and, with the paper's PartNet test
set beside the repository, every one of its 1 200 objectives' midpoints on the part to grasp.
Host only: nothing is compiled."""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import json
import pathlib
import pickle
import sys
import types

import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

from graspxl_jax import rotations as rot
from graspxl_jax.errors import ObjectiveError
from graspxl_jax.evaluate import paper_objectives as po
from graspxl_jax.evaluate.objectives import ObjectiveSpec, parse_entries, to_world
from graspxl_jax.objects.asset import ObjectAsset

ROOT = pathlib.Path(__file__).resolve().parents[1]
PARTNET = ROOT.parent / "shared" / "objects" / "graspxl_partnet_test"


@contextlib.contextmanager
def _fake_torch():
    """A stand-in ``torch._utils._rebuild_tensor_v2`` so that a pickle can name it."""
    mod = types.ModuleType("torch._utils")

    def _rebuild_tensor_v2(*args):
        return None

    _rebuild_tensor_v2.__module__, _rebuild_tensor_v2.__qualname__ = (
        "torch._utils",
        "_rebuild_tensor_v2",
    )
    mod._rebuild_tensor_v2 = _rebuild_tensor_v2
    saved = {k: sys.modules.get(k) for k in ("torch", "torch._utils")}
    sys.modules["torch"], sys.modules["torch._utils"] = types.ModuleType("torch"), mod
    try:
        yield _rebuild_tensor_v2
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


class _Tensor:
    """Pickles as a call of torch's tensor rebuild, as a PyTorch tensor does."""

    def __init__(self, fn):
        self.fn = fn

    def __reduce__(self):
        return (self.fn, (1, 2))


class _Evil:
    def __reduce__(self):
        import os

        return (os.system, ("echo pwned > /dev/null",))


def _entry(direction, short, center=(0.01, 0.0, 0.02), offset=0.0) -> dict:
    return {
        "target_center": np.array([center]),
        "target_direction": np.array([direction], np.float64),
        "short_axis": np.array([short], np.float64),
        "rand_offset": np.array(offset),
        "init_pos": np.zeros((1, 3)),
    }


def _box_urdf(folder: pathlib.Path, name: str) -> None:
    """``folder/<name>/<name>.urdf``: a 4 cm cube ``top`` on a 4 x 4 x 2 cm ``bottom``."""
    d = folder / name
    d.mkdir(parents=True)
    trimesh.creation.box((0.04, 0.04, 0.04)).export(d / "top.obj")
    bottom = trimesh.creation.box((0.04, 0.04, 0.02))
    bottom.apply_translation((0, 0, -0.03))
    bottom.export(d / "bottom.obj")
    links = "".join(
        f'<link name="{n}"><collision><geometry><mesh filename="{n}.obj"/></geometry>'
        f"</collision></link>"
        for n in ("top", "bottom")
    )
    joint = '<joint name="j" type="fixed"><parent link="bottom"/><child link="top"/></joint>'
    (d / f"{name}.urdf").write_text(f'<robot name="{name}">{links}{joint}</robot>')


def test_the_unpickler_builds_arrays_and_drops_torch_tensors(tmp_path):
    path = tmp_path / "a_label.pkl"
    with _fake_torch() as rebuild:
        payload = {"a_0": {"target_center": np.arange(3.0), "validation": _Tensor(rebuild)}}
        path.write_bytes(pickle.dumps(payload))
    data = po.read_labels(path)  # no torch is importable here
    assert data["a_0"]["validation"] is None
    np.testing.assert_array_equal(data["a_0"]["target_center"], np.arange(3.0))
    # A pickled dict in a .npy (target_label*.npy), read without np.load(allow_pickle=True).
    np.save(tmp_path / "t.npy", np.array({"a_0": {"x": np.ones(2)}}, dtype=object))
    assert po.read_labels(tmp_path / "t.npy")["a_0"]["x"].tolist() == [1.0, 1.0]


def test_the_unpickler_refuses_anything_else(tmp_path):
    path = tmp_path / "evil_label.pkl"
    path.write_bytes(pickle.dumps({"evil_0": _Evil()}))
    with pytest.raises(ObjectiveError, match="arrays and dicts only, not posix.system"):
        po.read_labels(path)
    path.write_bytes(b"\x80\x04garbage")
    with pytest.raises(ObjectiveError, match="unreadable pickle"):
        po.read_labels(path)
    np.save(tmp_path / "f.npy", np.zeros(3))
    with pytest.raises(ObjectiveError, match="not a pickled dict"):
        po.read_labels(tmp_path / "f.npy")
    with pytest.raises(ObjectiveError, match="label file"):
        po.read_labels(tmp_path / "missing.pkl")


def test_an_entry_converts_to_the_hand_pose_the_paper_draws():
    d = np.array([0.0, 0.6, -0.8])
    short = np.array([1.0, 0.0, 0.0])
    for offset in (0.0, 0.7, -2.5):
        e = po.convert_entry(_entry(d, short, offset=offset), "a_0")
        heading = np.asarray(e["heading"])
        np.testing.assert_allclose(heading, -d, atol=1e-12)  # from the hand into the object
        y = np.asarray(rot.heading_roll_frame(jnp.asarray(heading), jnp.asarray(e["roll"])))[:, 1]
        want = po._turn(short, d, offset)  # short_axis turned by rand_offset about d
        np.testing.assert_allclose(y, want, atol=1e-5)
        assert e["midpoint"] == [0.01, 0.0, 0.02] and e["frame"] == "source"
        assert e["graspable"] == {"part": "top"}
    parse_entries([{"object": "a", **e}])  # a valid entry of ours


def test_an_entry_that_cannot_be_mapped_is_an_error():
    good = _entry([0, 0, 1], [1, 0, 0])
    for broken, match in (
        ({k: v for k, v in good.items() if k != "short_axis"}, "no 'short_axis'"),
        ({**good, "target_center": np.array([np.nan, 0, 0])}, "3 finite numbers"),
        ({**good, "short_axis": np.array([0.0, 0.6, 0.8])}, "not across"),
        ({**good, "target_direction": np.zeros(3)}, "non-zero"),
    ):
        with pytest.raises(ObjectiveError, match=match):
            po.convert_entry(broken, "a_0")


def test_convert_reads_each_objects_label_file_or_one_shared_file(tmp_path):
    for name in ("cube_1", "cube_2"):
        _box_urdf(tmp_path, name)
        labels = {f"{name}_{k}": _entry([0, 0, 1], [1, 0, 0], offset=0.1 * k) for k in range(3)}
        (tmp_path / f"{name}_label.pkl").write_bytes(pickle.dumps(labels))
    out = po.convert(tmp_path, per_object=2)
    objects = [e["object"] for e in out["objectives"]]
    assert len(objects) == 4 and objects[0].endswith("cube_1/cube_1.urdf")
    assert [e["roll"] for e in out["objectives"][:2]] != [out["objectives"][0]["roll"]] * 2
    with pytest.raises(ObjectiveError, match="fewer than 5"):
        po.convert(tmp_path, per_object=5)
    # One shared file: entries of objects the folder lacks are left out and listed.
    shared = {f"cube_1_{k}": _entry([0, 1, 0], [1, 0, 0]) for k in range(2)}
    shared.update({f"cube_2_{k}": _entry([0, 1, 0], [0, 0, 1]) for k in range(2)})
    shared["bowl_7_0"] = _entry([0, 1, 0], [1, 0, 0])
    np.save(tmp_path / "target_label_easy.npy", np.array(shared, dtype=object))
    out = po.convert(tmp_path, labels=str(tmp_path / "target_label_easy.npy"))
    assert len(out["objectives"]) == 4 and out["source"]["absent_objects"] == ["bowl_7"]
    shared["cube_2_last"] = shared.pop("bowl_7_0")  # a key that is not <name>_<k>
    np.save(tmp_path / "bad.npy", np.array(shared, dtype=object))
    with pytest.raises(ObjectiveError, match="not <name>_<k>"):
        po.convert(tmp_path, labels=str(tmp_path / "bad.npy"))
    # An object's own file with another object's entries; an object without a file.
    (tmp_path / "cube_2_label.pkl").write_bytes(pickle.dumps({"cube_1_0": shared["cube_1_0"]}))
    with pytest.raises(ObjectiveError, match="entries of another object"):
        po.convert(tmp_path)
    (tmp_path / "cube_2_label.pkl").unlink()
    with pytest.raises(ObjectiveError, match="cube_2 has no cube_2_label.pkl"):
        po.convert(tmp_path)


def test_the_cli_writes_an_objectives_file_and_exits_2_on_an_error(tmp_path, capsys):
    _box_urdf(tmp_path, "cube_1")
    labels = {"cube_1_0": _entry([1, 0, 0], [0, 1, 0])}
    (tmp_path / "cube_1_label.pkl").write_bytes(pickle.dumps(labels))
    out = tmp_path / "objectives.json"
    assert po.main([str(tmp_path), "--out", str(out)]) == 0
    (spec,) = parse_entries(json.loads(out.read_text()))
    assert spec.frame == "source" and spec.graspable == {"part": "top"}
    (tmp_path / "cube_1_label.pkl").write_bytes(pickle.dumps({"cube_1_0": _Evil()}))
    assert po.main([str(tmp_path), "--out", str(out)]) == 2
    assert "arrays and dicts only" in capsys.readouterr().err


def test_a_source_frame_objective_follows_the_object_to_its_rest_pose():
    asset = ObjectAsset(
        id="x", name="x", pieces=(np.zeros((4, 3)),), mass=0.1, inertia=np.ones(3),
        inertia_quat=np.array([1.0, 0, 0, 0]), friction=1.0, points=np.zeros((1, 3)),
        normals=np.zeros((1, 3)), point_graspable=np.ones(1, bool),
        piece_graspable=np.ones(1, bool), extents=np.ones(3),
        meta={"scale": 2.0, "com_in_source": [0.01, 0.02, 0.03]},
    )  # fmt: skip
    half = np.radians(70) / 2  # a tipped rest pose: 70 degrees about (1, 1, 0) / sqrt 2
    quat = np.array([np.cos(half), np.sin(half) / np.sqrt(2), np.sin(half) / np.sqrt(2), 0.0])
    pos = np.array([0.1, -0.2, 0.55])
    r = np.asarray(rot.quat_to_mat(jnp.asarray(quat)), np.float64)
    spec = ObjectiveSpec("x", (0.0, 0.0, -2.0), 0.4, (0.03, 0.0, 0.05), None, "source")
    w = to_world(spec, asset, pos, quat)
    assert w.frame == "world"
    np.testing.assert_allclose(w.heading, r @ [0, 0, -1], atol=1e-6)
    want = r @ ((np.array([0.03, 0, 0.05]) - [0.01, 0.02, 0.03]) * 2) + pos
    np.testing.assert_allclose(w.midpoint, want, atol=1e-6)
    y_source = np.asarray(rot.heading_roll_frame(jnp.asarray([0.0, 0, -1]), jnp.asarray(0.4)))[:, 1]
    y_world = np.asarray(rot.heading_roll_frame(jnp.asarray(w.heading), jnp.asarray(w.roll)))[:, 1]
    np.testing.assert_allclose(y_world, r @ y_source, atol=1e-5)  # the same hand, turned along
    world = ObjectiveSpec("x", (1.0, 0.0, 0.0))
    assert to_world(world, asset, pos, quat) is world
    bare = dataclasses.replace(spec, roll=None, midpoint=None)
    assert to_world(bare, asset, pos, quat).roll is None
    with pytest.raises(ObjectiveError, match="frame must be one of"):
        parse_entries([{"object": "x", "heading": [1, 0, 0], "frame": "object"}])


def test_no_module_the_app_imports_reads_label_pickles():
    """The unpickler is safe, but the label files are never read on a path a page reaches."""
    for path in (ROOT / "graspxl_jax" / "app").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom | ast.Import):
                names = [getattr(node, "module", None) or ""] + [a.name for a in node.names]
                assert not any("paper_objectives" in n for n in names), path


@pytest.mark.skipif(not PARTNET.is_dir(), reason=f"no paper test set beside the repo ({PARTNET})")
def test_the_partnet_objectives_put_every_midpoint_on_the_part_to_grasp():
    """All 48 objects x 25 objectives (each object's ``_label.pkl``, the paper's PartNet
    evaluation's): the midpoint within 1 cm of the ``top`` link's mesh, the heading along the
    minus direction from the midpoint to the paper's wrist start (``init_pos``)."""
    out = po.convert(PARTNET)
    assert len(out["objectives"]) == 48 * 25
    by_object: dict[str, list[dict]] = {}
    for e in out["objectives"]:
        by_object.setdefault(e["object"], []).append(e)
    for urdf, entries in by_object.items():
        folder = pathlib.Path(urdf).parent
        top = trimesh.load(folder / "top_watertight_tiny.obj", force="mesh")
        mid = np.array([e["midpoint"] for e in entries])
        _, gap, _ = trimesh.proximity.closest_point(top, mid)
        inside = top.contains(mid) if top.is_watertight else np.zeros(len(mid), bool)
        assert np.all((gap < 0.01) | inside), (folder.name, gap.max())
        labels = po.read_labels(PARTNET / f"{folder.name}_label.pkl")
        for k, e in enumerate(entries):
            start = np.ravel(labels[f"{folder.name}_{k}"]["init_pos"])
            away = start - np.asarray(e["midpoint"])
            np.testing.assert_allclose(-away / np.linalg.norm(away), e["heading"], atol=1e-3)
