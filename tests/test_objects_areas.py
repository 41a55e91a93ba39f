"""Graspable areas: selectors, per-face / per-vertex labels, piece labels (no coacd)."""

import json

import numpy as np
import pytest
import trimesh

from graspxl_jax.objects import ObjectError, evaluate_selector, parse_selector
from graspxl_jax.objects.areas import label_points, piece_labels
from graspxl_jax.objects.load import from_parts

PTS = np.array([[0.0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
PART = np.array([0, 0, 1, 1])
NAMES = ("body", "handle")


def sel(s):
    return evaluate_selector(parse_selector(s), PTS, PART, NAMES).tolist()


def test_primitive_selectors():
    assert sel({"part": "handle"}) == [False, False, True, True]
    assert sel({"part": ["body", "handle"]}) == [True] * 4
    assert sel({"halfspace": {"normal": [2, 0, 0], "offset": 0.05}}) == [False, True, False, False]
    assert sel({"box": {"min": [-1, -1, -1], "max": [0.01, 0.2, 0.01]}}) == [
        True,
        False,
        True,
        False,
    ]
    assert sel({"sphere": {"center": [0, 0, 0.1], "radius": 0.01}}) == [False, False, False, True]


def test_combinators_and_json_forms(tmp_path):
    s = {"all": [{"part": "body"}, {"not": {"sphere": {"center": [0, 0, 0], "radius": 0.01}}}]}
    assert sel(s) == [False, True, False, False]
    assert sel(
        json.dumps([{"part": "handle"}, {"halfspace": {"normal": [1, 0, 0], "offset": 0.05}}])
    ) == [
        False,
        True,
        True,
        True,
    ]
    path = tmp_path / "s.json"
    path.write_text(json.dumps(s))
    assert sel(str(path)) == [False, True, False, False]


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"part": "lid"}, "unknown part"),
        ({"cone": {}}, "unknown selector"),
        ({"box": {"min": [0, 0]}}, "box"),
        ("{not json", "not valid JSON"),
        ({"a": 1, "b": 2}, "one-key"),
    ],
)
def test_bad_selectors(bad, match):
    with pytest.raises(ObjectError, match=match) as err:
        sel(bad)
    assert err.value.code == "bad_selector"


def test_face_and_vertex_labels():
    box = trimesh.creation.box((1, 1, 1))
    mesh = from_parts({"m": box}, "box")
    top_vertices = box.vertices[:, 2] > 0
    by_vertex = mesh.with_labels(top_vertices).face_label
    top_faces = box.vertices[box.faces][:, :, 2].min(axis=1) > 0
    assert (by_vertex == (top_vertices[box.faces].sum(axis=1) >= 2)).all()  # majority rule
    assert (mesh.with_labels(top_faces).face_label == top_faces).all()
    with pytest.raises(ObjectError, match="match neither"):
        mesh.with_labels(np.ones(5))
    labels = label_points(
        np.array([0, 1, 2]), PTS[:3], mesh.face_part, mesh.part_names, top_faces, None
    )
    assert labels.tolist() == top_faces[:3].tolist()


def test_piece_labels_follow_majority():
    left = trimesh.creation.box((1, 1, 1)).vertices - [1, 0, 0]
    right = left + [2, 0, 0]
    points = np.array([[-1.0, 0, 0.5], [-1, 0.5, 0], [1, 0, 0.5], [1.6, 0, 0]])
    labels = np.array([True, True, False, True])
    out = piece_labels([left, right], points, labels)
    assert out.tolist() == [True, True]  # right: 1 of 2 graspable -> ties count as graspable
    assert piece_labels([left, right], points, np.array([1, 1, 0, 0], bool)).tolist() == [
        True,
        False,
    ]
