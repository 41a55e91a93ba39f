"""Mass properties, fidelity and the piece budget (coacd only on tiny meshes)."""

import numpy as np
import pytest
import trimesh

from graspxl_jax.objects import ObjectConfig, ObjectError, decompose
from graspxl_jax.objects.decompose import hull_volume, merge_pieces, reduce_hull, solid_hull
from graspxl_jax.objects.physics import (
    close_holes,
    fidelity,
    mass_properties,
    reference_solid,
    union_of_pieces,
)

RHO = 1000.0


def _props(mesh):
    closed = close_holes(mesh, np.zeros(len(mesh.faces), int))
    solid, method = reference_solid(closed[0] if closed else mesh)
    return mass_properties(solid, RHO, method), method


def test_box_mass_and_inertia_match_analytic():
    a, b, c = 0.04, 0.06, 0.1
    props, method = _props(trimesh.creation.box((a, b, c)))
    m = RHO * a * b * c
    assert method == "mesh" and props.mass == pytest.approx(m, rel=0.02)
    expected = m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(np.sort(props.inertia), np.sort(expected), rtol=0.02)
    np.testing.assert_allclose(props.com, 0, atol=1e-9)


def test_cylinder_mass_within_two_percent():
    r, h = 0.03, 0.1
    props, _ = _props(trimesh.creation.cylinder(r, h, sections=64))
    assert props.mass == pytest.approx(RHO * np.pi * r * r * h, rel=0.02)
    m = props.mass
    expected = [0.5 * m * r * r] + [m * (3 * r * r + h * h) / 12] * 2
    np.testing.assert_allclose(np.sort(props.inertia), expected, rtol=0.02)


@pytest.mark.parametrize("shape", ["box", "cylinder"])
def test_meshes_with_holes_are_closed(shape):
    """A mesh with holes (not watertight) still gets the analytic mass within 2 %."""
    if shape == "box":
        mesh, analytic = trimesh.creation.box((0.04, 0.06, 0.1)), RHO * 0.04 * 0.06 * 0.1
    else:
        mesh, analytic = trimesh.creation.cylinder(0.03, 0.1, sections=64), RHO * np.pi * 9e-5
    top = np.flatnonzero(np.isclose(mesh.triangles_center[:, 2], 0.05))  # a whole cap / side
    mesh.update_faces(~np.isin(np.arange(len(mesh.faces)), [*top, len(mesh.faces) // 2]))
    assert not mesh.is_watertight
    props, method = _props(mesh)
    assert method == "mesh" and props.mass == pytest.approx(analytic, rel=0.02)


def test_unclosable_mesh_falls_back_to_the_hull():
    """A fin inside a box makes an edge with three faces: no inside but the hull's."""
    box = trimesh.creation.box((0.04, 0.06, 0.1))
    e = box.edges_unique[0]
    verts = np.vstack([box.vertices, [[0, 0, 0]]])
    faces = np.vstack([box.faces, [[e[0], e[1], len(box.vertices)]]])
    props, method = _props(trimesh.Trimesh(verts, faces, process=False))
    assert method == "convex_hull" and props.mass == pytest.approx(0.24, rel=1e-6)


def test_overlapping_parts_are_counted_once():
    a = trimesh.creation.box((0.1, 0.1, 0.1))
    b = a.copy()
    b.apply_translation((0.05, 0, 0))
    solid, method = reference_solid(trimesh.util.concatenate([a, b]))
    assert method == "union_of_parts" and solid.volume == pytest.approx(1.5e-3, rel=1e-6)


def test_flat_mesh_fails():
    plane = trimesh.creation.box((0.1, 0.1, 0.1))
    plane.vertices[:, 2] = 0
    with pytest.raises(ObjectError) as err:
        reference_solid(plane)
    assert err.value.code == "flat_mesh"


def test_fidelity_is_one_for_a_convex_object():
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    assert fidelity(union_of_pieces([box.vertices]), box) == pytest.approx(1.0, abs=1e-6)


def test_decompose_respects_piece_budget_and_vertex_cap():
    """An L of two boxes plus a sphere: tiny, but more than 2 pieces and > 8 hull vertices."""
    parts = [
        trimesh.creation.box((0.1, 0.02, 0.02)),
        trimesh.creation.box((0.02, 0.1, 0.02)),
        trimesh.creation.icosphere(1, 0.02),
    ]
    parts[1].apply_translation((0.04, 0.04, 0))
    parts[2].apply_translation((-0.05, 0, 0))
    mesh = trimesh.boolean.union(parts, engine="manifold")
    config = ObjectConfig(max_pieces=2, max_hull_vertices=8)
    pieces, piece_part = decompose(mesh.vertices, mesh.faces, config)
    assert 1 <= len(pieces) <= 2 and len(piece_part) == len(pieces)
    assert all(4 <= len(p) <= 8 and hull_volume(p) > 0 for p in pieces)


def test_flat_and_degenerate_pieces_get_volume():
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float) * 0.05
    hull = solid_hull(square, 1e-3)
    assert hull_volume(hull) == pytest.approx(0.05 * 0.05 * 1e-3, rel=1e-6)
    assert hull_volume(solid_hull(np.zeros((1, 3)), 1e-3)) == pytest.approx(1e-9, rel=1e-6)
    disk = np.c_[
        np.cos(np.linspace(0, 6.28, 100)), np.sin(np.linspace(0, 6.28, 100)), np.zeros(100)
    ]
    reduced = reduce_hull(disk * 0.05, 16, 1e-3)
    assert len(reduced) <= 16 and hull_volume(reduced) > 0


def test_merge_keeps_pieces_within_their_part():
    cube = trimesh.creation.box((1, 1, 1)).vertices
    pieces = [cube, cube + [1.1, 0, 0], cube * 0.5 + [0, 3, 0], cube * 0.4 + [0, 1.2, 0]]
    merged, parts = merge_pieces(pieces, np.array([0, 0, 1, 1]), 2, 1e-3)
    assert parts.tolist() == [0, 1]
    assert hull_volume(merged[1]) > hull_volume(pieces[2])
