"""Loaders, cleaning and source expansion of the objects pipeline (no coacd)."""

import numpy as np
import pytest
import trimesh

from graspxl_jax.errors import MeshError
from graspxl_jax.objects import ObjectError, clean_mesh, expand_sources, load_mesh


def _box(size=(0.04, 0.05, 0.06), at=(0, 0, 0)):
    return trimesh.creation.box(size, trimesh.transformations.translation_matrix(at))


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".off", ".glb"])
def test_single_mesh_formats(tmp_path, suffix):
    path = tmp_path / f"cube{suffix}"
    _box().export(path)
    mesh = load_mesh(path)
    np.testing.assert_allclose(mesh.extents, [0.04, 0.05, 0.06], atol=1e-6)
    assert len(mesh.part_names) == 1 and mesh.to_trimesh().is_watertight
    assert mesh.name == "cube" and len(mesh.digest) == 64


def test_gltf_with_separate_buffers(tmp_path):
    files = trimesh.Scene({"cube": _box()}).export(file_type="gltf")
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    mesh = load_mesh(tmp_path / "model.gltf")
    np.testing.assert_allclose(np.sort(mesh.extents), [0.04, 0.05, 0.06], atol=1e-6)


def test_gltf_scene_keeps_part_names(tmp_path):
    scene = trimesh.Scene({"lid": _box(at=(0, 0, 0.1)), "cup": _box()})
    scene.export(tmp_path / "thing.glb")
    mesh = load_mesh(tmp_path / "thing.glb")
    assert sorted(mesh.part_names) == ["cup", "lid"]
    lid = mesh.part_names.index("lid")
    lid_z = mesh.vertices[np.unique(mesh.faces[mesh.face_part == lid])][:, 2]
    assert lid_z.min() > 0.05  # node transforms applied


def test_obj_groups_become_parts(tmp_path):
    a, b = _box(at=(0, 0, 0)), _box(at=(0.1, 0, 0))
    lines = [f"v {x} {y} {z}" for x, y, z in np.concatenate([a.vertices, b.vertices])]
    lines += ["o body"] + [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in a.faces]
    lines += ["o handle"] + [f"f {i + 9} {j + 9} {k + 9}" for i, j, k in b.faces]
    (tmp_path / "mug.obj").write_text("\n".join(lines))
    mesh = load_mesh(tmp_path / "mug.obj")
    assert mesh.part_names == ("body", "handle")
    assert np.bincount(mesh.face_part).tolist() == [12, 12]


def test_urdf_mesh_scale_origin_and_primitives(tmp_path):
    _box((1.0, 2.0, 3.0)).export(tmp_path / "m.obj")
    (tmp_path / "o.urdf").write_text(
        """<robot name="r"><link name="base"><collision><origin xyz="1 0 0" rpy="0 0 0"/>
        <geometry><mesh filename="m.obj" scale="0.01 0.01 0.01"/></geometry></collision></link>
        <link name="knob"><visual><geometry><sphere radius="0.01"/></geometry></visual></link>
        <joint name="j" type="fixed"><parent link="base"/><child link="knob"/>
        <origin xyz="0 0 0.5"/></joint></robot>"""
    )
    mesh = load_mesh(tmp_path / "o.urdf")
    assert mesh.part_names == ("base", "knob")
    base = mesh.vertices[np.unique(mesh.faces[mesh.face_part == 0])]
    np.testing.assert_allclose(np.ptp(base, axis=0), [0.01, 0.02, 0.03], atol=1e-9)
    np.testing.assert_allclose(base.mean(axis=0), [1, 0, 0], atol=1e-9)
    knob = mesh.vertices[np.unique(mesh.faces[mesh.face_part == 1])]
    np.testing.assert_allclose(knob.mean(axis=0), [0, 0, 0.5], atol=1e-3)


@pytest.mark.parametrize(
    "make, code",
    [
        (lambda p: p.write_bytes(b""), "empty_file"),
        (lambda p: p.write_bytes(b"\x00\xff garbage \x13" * 50), "unreadable"),
        (lambda p: p.write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), "bad_vertices"),
    ],
)
def test_bad_files_raise_readable_errors(tmp_path, make, code):
    path = tmp_path / ("bad.ply" if code == "unreadable" else "bad.obj")
    make(path)
    with pytest.raises(ObjectError) as err:
        load_mesh(path)
    assert err.value.code == code and isinstance(err.value, MeshError)
    assert str(path) in str(err.value) or code == "bad_vertices"


def test_missing_urdf_mesh_and_missing_file(tmp_path):
    (tmp_path / "o.urdf").write_text(
        '<robot name="r"><link name="a"><collision><geometry><mesh filename="gone.obj"/>'
        "</geometry></collision></link></robot>"
    )
    with pytest.raises(ObjectError, match="gone.obj") as err:
        load_mesh(tmp_path / "o.urdf")
    assert err.value.code == "missing_mesh"
    with pytest.raises(ObjectError) as err:
        load_mesh(tmp_path / "nope.stl")
    assert err.value.code == "missing_file"


def test_clean_merges_seams_and_drops_degenerate_faces():
    box = _box()
    soup = box.vertices[box.faces].reshape(-1, 3)  # every face has its own 3 vertices
    faces = np.arange(len(soup)).reshape(-1, 3)
    faces = np.concatenate([faces, [[0, 0, 1]], faces[:1]])  # a degenerate and a repeated face
    raw = load_mesh.__globals__["from_parts"](
        {"m": trimesh.Trimesh(soup, faces, process=False)}, "m"
    )
    mesh = clean_mesh(raw)
    assert len(mesh.vertices) == 8 and len(mesh.faces) == 12
    assert mesh.to_trimesh().is_watertight


def test_expand_sources(tmp_path):
    (tmp_path / "urdf").mkdir()
    _box().export(tmp_path / "urdf" / "m.obj")
    (tmp_path / "urdf" / "m.urdf").write_text(
        '<robot name="r"><link name="a"><visual><geometry><mesh filename="m.obj"/></geometry>'
        "</visual></link></robot>"
    )
    (tmp_path / "scan").mkdir()
    for name in ("model.obj", "model_collision_0.obj"):
        _box().export(tmp_path / "scan" / name)
    _box().export(tmp_path / "loose.stl")
    (tmp_path / "list.txt").write_text("loose.stl  # a comment\nprocedural:mug-0001\n")
    found = expand_sources([str(tmp_path)])
    assert [p.replace(str(tmp_path), "") for p in found] == [
        "/loose.stl",
        "/scan/model.obj",
        "/urdf/m.urdf",
    ]
    assert expand_sources([str(tmp_path / "list.txt"), "missing.obj"]) == [
        str(tmp_path / "loose.stl"),
        "procedural:mug-0001",
        "missing.obj",
    ]
