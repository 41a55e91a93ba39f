"""Surface samples and graspable areas: part names, per-face/vertex labels, JSON selectors.

A selector is JSON (a dict, a JSON string or a ``.json`` file), evaluated on points in the
*source* frame (the mesh as `load_mesh` returns it, before scaling and centring):

- ``{"part": "handle"}`` or ``{"part": ["blade", "handle"]}``: faces of those parts;
- ``{"halfspace": {"normal": [nx, ny, nz], "offset": d}}``: points with ``n . p >= d``
  (``n`` is normalised first);
- ``{"box": {"min": [x, y, z], "max": [x, y, z]}}``;
- ``{"sphere": {"center": [x, y, z], "radius": r}}``;
- ``{"any": [...]}``, ``{"all": [...]}``, ``{"not": selector}``; a bare list means ``any``.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from graspxl_jax.objects.errors import ObjectError

Selector = dict | list | str | None


def parse_selector(selector: Selector) -> dict | list | None:
    """A selector as Python data: JSON text and ``.json`` paths are read, dicts pass through.

    Raises:
      ObjectError: ``bad_selector`` for unreadable JSON.
    """
    if selector is None or isinstance(selector, dict | list):
        return selector
    text = str(selector)
    if text.endswith(".json") and pathlib.Path(text).is_file():
        text = pathlib.Path(text).read_text()
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise ObjectError("bad_selector", f"selector is not valid JSON: {e}") from e


def evaluate_selector(
    selector: dict | list, points: np.ndarray, point_part: np.ndarray, part_names: tuple
) -> np.ndarray:
    """Which points a selector picks.

    Args:
      selector: parsed selector (see the module docstring).
      points: ``(n, 3)`` in the source frame.
      point_part: ``(n,)`` int part index of each point.
      part_names: names indexed by ``point_part``.

    Returns:
      ``(n,)`` bool.

    Raises:
      ObjectError: ``bad_selector`` for unknown keys, malformed values or unknown part names.
    """

    def vec(x, name) -> np.ndarray:
        v = np.asarray(x, np.float64)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise ObjectError("bad_selector", f"{name} must be 3 finite numbers, got {x!r}")
        return v

    if isinstance(selector, list):
        selector = {"any": selector}
    if not isinstance(selector, dict) or len(selector) != 1:
        raise ObjectError("bad_selector", f"a selector is a one-key object, got {selector!r}")
    ((kind, arg),) = selector.items()
    try:
        if kind == "part":
            names = [arg] if isinstance(arg, str) else list(arg)
            unknown = [n for n in names if n not in part_names]
            if unknown:
                raise ObjectError(
                    "bad_selector", f"unknown part(s) {unknown}; this object has {list(part_names)}"
                )
            ids = [part_names.index(n) for n in names]
            return np.isin(point_part, ids)
        if kind == "halfspace":
            normal = vec(arg["normal"], "halfspace.normal")
            normal = normal / np.linalg.norm(normal)
            return points @ normal >= float(arg.get("offset", 0.0))
        if kind == "box":
            lo, hi = vec(arg["min"], "box.min"), vec(arg["max"], "box.max")
            return np.all((points >= lo) & (points <= hi), axis=1)
        if kind == "sphere":
            centre = vec(arg["center"], "sphere.center")
            return np.linalg.norm(points - centre, axis=1) <= float(arg["radius"])
        if kind in ("any", "all"):
            masks = [evaluate_selector(s, points, point_part, part_names) for s in arg]
            if not masks:
                return np.full(len(points), kind == "all")
            return np.any(masks, axis=0) if kind == "any" else np.all(masks, axis=0)
        if kind == "not":
            return ~evaluate_selector(arg, points, point_part, part_names)
    except (KeyError, TypeError, ValueError, ZeroDivisionError) as e:
        raise ObjectError("bad_selector", f"malformed {kind!r} selector {arg!r}: {e}") from e
    raise ObjectError(
        "bad_selector",
        f"unknown selector {kind!r}; use part, halfspace, box, sphere, any, all or not",
    )


def outward_mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    """A trimesh with consistent, outward winding where it can be found (same face order)."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    with np.errstate(invalid="ignore", divide="ignore"):  # flat meshes fail later, readably
        trimesh.repair.fix_normals(mesh)
    return mesh


def sample_surface(
    mesh: trimesh.Trimesh, n: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Area-uniform random surface samples.

    Args:
      mesh: outward-wound triangles (see `outward_mesh`).
      n: number of samples.
      seed: RNG seed.

    Returns:
      ``points (n, 3)``, unit ``normals (n, 3)`` and ``face_index (n,)``.
    """
    points, face_index = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(points), np.asarray(mesh.face_normals[face_index]), np.asarray(face_index)


def label_points(
    face_index: np.ndarray,
    source_points: np.ndarray,
    face_part: np.ndarray,
    part_names: tuple,
    face_label: np.ndarray | None,
    selector: dict | list | None,
) -> np.ndarray:
    """Graspable label of each sample: the per-face label AND the selector (each if given).

    Args:
      face_index: ``(n,)`` face of each sample.
      source_points: ``(n, 3)`` samples in the source frame.
      face_part: ``(m,)`` part index per face.
      part_names: part names.
      face_label: ``(m,)`` bool or None.
      selector: parsed selector or None.

    Returns:
      ``(n,)`` bool; all True when neither labels nor selector is given.
    """
    labels = np.ones(len(face_index), bool)
    if face_label is not None:
        labels &= face_label[face_index]
    if selector is not None:
        labels &= evaluate_selector(selector, source_points, face_part[face_index], part_names)
    return labels


def piece_labels(pieces: list[np.ndarray], points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """A piece is graspable when most of the labelled samples nearest to it are.

    Each sample goes to the piece whose hull it is inside of, or nearest outside of (largest
    signed plane distance, smallest over pieces). A piece without samples takes the label of
    the sample nearest its centroid.

    Args:
      pieces: P arrays ``(k_i, 3)`` of hull vertices, same frame as ``points``.
      points: ``(n, 3)``.
      labels: ``(n,)`` bool.

    Returns:
      ``(P,)`` bool.
    """
    dist = np.stack(
        [
            np.max(points @ eq[:, :3].T + eq[:, 3], axis=1)
            for eq in (ConvexHull(p).equations for p in pieces)
        ]
    )
    owner = np.argmin(dist, axis=0)
    out = np.zeros(len(pieces), bool)
    for i, piece in enumerate(pieces):
        mine = labels[owner == i]
        if len(mine):
            out[i] = mine.mean() >= 0.5
        else:
            out[i] = labels[np.argmin(np.linalg.norm(points - piece.mean(axis=0), axis=1))]
    return out
