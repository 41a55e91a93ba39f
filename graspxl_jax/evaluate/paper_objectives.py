"""The paper's evaluation objectives (GraspXL's label files) as an objectives file of ours.

``python -m graspxl_jax.evaluate.paper_objectives DIR [--labels FILE] [--per-object K]
--out OUT.json`` reads the objectives the paper evaluates its objects with and writes them in
the format `graspxl_jax.evaluate.objectives` reads (``evaluate --objectives OUT.json``).

What the paper's code uses (github.com/zdchan/GraspXL at e7f81ca): its PartNet evaluation
(``raisimGymTorch/env/envs/ours_test/partnet_eval.py``) reads ``DIR/<name>_label.pkl`` for each
object folder ``DIR/<name>/`` and takes the entries ``<name>_0`` to ``<name>_24``, one per
round, of which it uses ``target_center`` (the target midpoint) and ``init_pos`` /
``init_axis_angle`` (the wrist's start pose, which sets the heading and the rotation it scores).
``target_label.npy`` holds the same 25 objectives per object (the same ``target_center``,
``target_direction``, ``short_axis`` and ``rand_offset``) and ``target_label_easy.npy`` 5 per
object with ``rand_offset`` 0. Each entry was drawn by the paper's
``helper/initial_pose_final.py``: a direction ``d`` uniform on the sphere, the wrist placed at
``target_center + 0.3 d`` with the hand's grasp axis along ``-d``, and the hand's closing axis
along the object's narrowest axis across ``d`` (``short_axis``) turned by ``rand_offset`` about
``d``.

The conversion, in the object's source frame (the URDF's, which is the mesh files' frame for the
paper's objects; evaluate carries it to the world at the object's settled rest pose,
`graspxl_jax.evaluate.objectives.to_world`):

- heading = ``-target_direction`` (ours points from the hand into the object);
- the hand's y axis (thumb to fingers, across the grasp) = ``short_axis`` turned by
  ``rand_offset`` about ``target_direction``, and roll = its angle about the heading
  (`graspxl_jax.rotations.roll_about`);
- midpoint = ``target_center``;
- graspable = the link ``top`` (the paper's part to grasp; ``bottom`` is the rest of the object).

Any object, key or field it cannot map is a `graspxl_jax.errors.ObjectiveError`: a label file
for no object folder or an object folder without one, a key that is not ``<name>_<k>``, an
object's own file holding another object's entries, a missing or non-finite field, a
``short_axis`` not across the direction. Entries of a shared label file for objects that the
folder does not hold are left out and listed (``source["absent_objects"]``).

The label files are Python pickles (``target_label*.npy`` a pickled dict in a ``.npy``, the
``_label.pkl`` files written by joblib with a PyTorch tensor inside). They are read here alone,
never on a path the app reaches, with an unpickler that builds NumPy arrays and dicts only and
turns PyTorch's tensors into None (a field the conversion never uses): any other object in the
stream is refused, so a crafted file cannot run code.
"""

from __future__ import annotations

import argparse
import collections
import functools
import hashlib
import io
import os
import pathlib
import pickle
import re
import sys

import numpy as np

from graspxl_jax.errors import GraspXLError, ObjectiveError

GRASPABLE_PART = "top"
"""The link the paper's objects are grasped by (``bottom`` is the rest of the object)."""


@functools.cache
def _numpy_globals() -> dict:
    """The NumPy names a pickled array refers to (under NumPy 1's and 2's module names)."""
    try:
        from numpy._core import multiarray
    except ImportError:  # NumPy 1
        from numpy.core import multiarray
    names = {"_reconstruct": multiarray._reconstruct, "scalar": multiarray.scalar}
    out = {("numpy", "ndarray"): np.ndarray, ("numpy", "dtype"): np.dtype}
    for module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        out.update({(module, k): v for k, v in names.items()})
    return out


def _dropped(*args, **kwargs):
    """What a PyTorch tensor or storage in a label file becomes: None."""
    return None


class _LabelUnpickler(pickle.Unpickler):
    """Builds NumPy arrays, dicts and lists; PyTorch's tensors become None; nothing else."""

    def find_class(self, module: str, name: str):
        allowed = _numpy_globals()
        if (module, name) in allowed:
            return allowed[(module, name)]
        if (module, name) == ("collections", "OrderedDict"):
            return collections.OrderedDict
        if (module, name) in (
            ("torch._utils", "_rebuild_tensor_v2"),
            ("torch.storage", "_load_from_bytes"),
        ):
            return _dropped
        raise ObjectiveError(f"a label file may hold arrays and dicts only, not {module}.{name}")

    def persistent_load(self, pid):
        raise ObjectiveError("a label file may not refer to outside objects (persistent ids)")


def read_labels(path: str | pathlib.Path) -> dict:
    """The dict of a label file: a pickle (``.pkl``) or a pickled dict in a ``.npy``.

    Raises:
      ObjectiveError: a missing or unreadable file, one that is not a dict, or one holding
        objects other than arrays, dicts and PyTorch tensors.
    """
    path = pathlib.Path(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ObjectiveError(f"label file {path}: {e.strerror or e}") from None
    stream = io.BytesIO(raw)
    if path.suffix == ".npy":
        try:
            version = np.lib.format.read_magic(stream)
            read = {(1, 0): np.lib.format.read_array_header_1_0}.get(
                version, np.lib.format.read_array_header_2_0
            )
            _, _, dtype = read(stream)
        except ValueError as e:
            raise ObjectiveError(f"label file {path}: not a .npy file: {e}") from None
        if dtype != np.dtype(object):
            raise ObjectiveError(f"label file {path}: a .npy of {dtype}, not a pickled dict")
    try:
        data = _LabelUnpickler(stream).load()
    except ObjectiveError as e:
        raise ObjectiveError(f"label file {path}: {e}") from None
    except Exception as e:  # a truncated or corrupt pickle raises many kinds
        raise ObjectiveError(f"label file {path}: unreadable pickle: {e}") from None
    if isinstance(data, np.ndarray) and data.shape == () and data.dtype == object:
        data = data.item()
    if not isinstance(data, dict):
        raise ObjectiveError(f"label file {path}: holds a {type(data).__name__}, not a dict")
    return data


def _field(entry: dict, key: str, name: str, size: int) -> np.ndarray:
    if key not in entry:
        raise ObjectiveError(f"{name}: no {key!r} (fields: {sorted(entry)})")
    try:
        v = np.asarray(entry[key], np.float64).reshape(-1)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (size,) or not np.isfinite(v).all():
        raise ObjectiveError(f"{name}: {key} must be {size} finite numbers, got {entry[key]!r}")
    return v


def _turn(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v`` turned by ``angle`` (rad) about unit ``axis`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1 - c)


def convert_entry(entry: dict, name: str) -> dict:
    """One paper entry as a source-frame objective of ours (the module docstring).

    Raises:
      ObjectiveError: a missing or non-finite field, a zero direction, a ``short_axis`` not
        across the direction (more than 0.05 of it along it).
    """
    import jax.numpy as jnp

    from graspxl_jax import rotations as rot

    if not isinstance(entry, dict):
        raise ObjectiveError(f"{name}: an entry is a dict, got {type(entry).__name__}")
    center = _field(entry, "target_center", name, 3)
    direction = _field(entry, "target_direction", name, 3)
    short = _field(entry, "short_axis", name, 3)
    offset = float(_field(entry, "rand_offset", name, 1)[0])
    if np.linalg.norm(direction) < 1e-6 or np.linalg.norm(short) < 1e-6:
        raise ObjectiveError(f"{name}: target_direction and short_axis must be non-zero")
    d = direction / np.linalg.norm(direction)
    short = short / np.linalg.norm(short)
    if abs(short @ d) > 0.05:
        raise ObjectiveError(f"{name}: short_axis is not across target_direction ({short @ d:.2f})")
    y = _turn(short - (short @ d) * d, d, offset)
    heading = -d
    roll = float(rot.roll_about(jnp.asarray(heading), jnp.asarray(y / np.linalg.norm(y))))
    return {
        "heading": [float(x) for x in heading],
        "roll": roll,
        "midpoint": [float(x) for x in center],
        "graspable": {"part": GRASPABLE_PART},
        "frame": "source",
    }


_KEY = re.compile(r".+_[0-9]+")


def _index(key: str, name: str) -> int | None:
    """``k`` of a key ``<name>_<k>``, or None for another object's key."""
    head, _, tail = key.rpartition("_")
    return int(tail) if head == name and tail.isdigit() else None


def object_folders(root: pathlib.Path) -> dict[str, pathlib.Path]:
    """``{name: DIR/<name>/<name>.urdf}`` of every object folder under ``root``.

    Raises:
      ObjectiveError: no object folder, or a folder without its URDF.
    """
    folders = sorted(p for p in root.iterdir() if p.is_dir())
    if not folders:
        raise ObjectiveError(f"{root}: no object folders (<name>/<name>.urdf)")
    out = {}
    for folder in folders:
        urdf = folder / f"{folder.name}.urdf"
        if not urdf.is_file():
            raise ObjectiveError(f"{folder}: no {urdf.name}")
        out[folder.name] = urdf
    return out


def convert(
    root: str | pathlib.Path, labels: str | None = None, per_object: int | None = None
) -> dict:
    """The paper's objectives of every object under ``root`` (an objectives file's dict).

    Args:
      root: a folder of the paper's objects (``<name>/<name>.urdf``), e.g.
        ``../shared/objects/graspxl_partnet_test``.
      labels: a label file holding every object's entries (``target_label_easy.npy``), or None
        for each object's own ``<name>_label.pkl`` (what the paper's PartNet evaluation reads).
      per_object: the first K entries of each object (by ``k``), or None for all.

    Returns:
      ``{"objectives": [entry, ...], "source": {...}}``: entries object by object, ``k`` in
      order, each naming its object by the URDF's absolute path; ``source["absent_objects"]``
      the objects a shared label file has entries for that ``root`` does not hold
      (``target_label.npy`` covers 87 objects, the PartNet test set's 48 among them).

    Raises:
      ObjectiveError: an object or key that cannot be mapped (the module docstring), or an
        object with fewer than ``per_object`` entries.
    """
    root = pathlib.Path(root)
    folders = object_folders(root)
    shared, absent = None, []
    files = []
    if labels is not None:
        files.append(pathlib.Path(labels))
        shared = read_labels(labels)
        bad = sorted(k for k in shared if not _KEY.fullmatch(str(k)))
        if bad:
            raise ObjectiveError(f"{labels}: keys that are not <name>_<k>: {bad[:3]}")
        absent = sorted({str(k).rpartition("_")[0] for k in shared} - set(folders))
    else:
        extra = sorted(
            p.name
            for p in root.glob("*_label.pkl")
            if p.name.removesuffix("_label.pkl") not in folders
        )
        if extra:
            raise ObjectiveError(f"{root}: label files of no object folder: {extra[:5]}")
    out = []
    for name, urdf in folders.items():
        if shared is None:
            path = root / f"{name}_label.pkl"
            if not path.is_file():
                raise ObjectiveError(f"{root}: object {name} has no {path.name}")
            files.append(path)
            data = read_labels(path)
            wrong = sorted(k for k in data if _index(k, name) is None)
            if wrong:
                raise ObjectiveError(f"{path}: entries of another object: {wrong[:3]}")
        else:
            data = {k: v for k, v in shared.items() if _index(k, name) is not None}
        entries = sorted((_index(k, name), k) for k in data)
        if not entries:
            raise ObjectiveError(f"{name}: no objectives in {labels or f'{name}_label.pkl'}")
        if per_object is not None:
            if len(entries) < per_object:
                raise ObjectiveError(f"{name}: {len(entries)} objectives, fewer than {per_object}")
            entries = entries[:per_object]
        for _, key in entries:
            out.append({"object": str(urdf.resolve()), **convert_entry(data[key], key)})
    digests = {str(f): hashlib.sha256(f.read_bytes()).hexdigest()[:16] for f in files}
    return {
        "objectives": out,
        "source": {
            "root": str(root.resolve()),
            "labels": labels or "<name>_label.pkl",
            "per_object": per_object,
            "objects": len(folders),
            "absent_objects": absent,
            "sha256": digests,
            "conversion": "graspxl_jax.evaluate.paper_objectives (its docstring)",
        },
    }


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status (2 on an ObjectiveError)."""
    from graspxl_jax.atomic import write_json

    p = argparse.ArgumentParser(
        prog="python -m graspxl_jax.evaluate.paper_objectives",
        description="Convert the paper's objectives of its own objects into an objectives file "
        "(evaluate --objectives).",
    )
    p.add_argument("root", help="folder of the paper's objects, <name>/<name>.urdf")
    p.add_argument(
        "--labels",
        default=None,
        help="one label file of every object (e.g. DIR/target_label_easy.npy); default: each "
        "object's <name>_label.pkl, what the paper's PartNet evaluation reads",
    )
    p.add_argument("--per-object", type=int, default=None, metavar="K", help="first K of each")
    p.add_argument("--out", required=True, help="the objectives file to write (JSON)")
    args = p.parse_args(argv)
    try:
        result = convert(args.root, args.labels, args.per_object)
    except GraspXLError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    write_json(args.out, result)
    n, src = len(result["objectives"]), result["source"]
    print(f"{args.out}: {n} objectives of {src['objects']} objects")
    if src["absent_objects"]:
        print(f"left out the entries of {len(src['absent_objects'])} objects not in {args.root}")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    raise SystemExit(main())
