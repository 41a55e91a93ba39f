"""Turn command-line SRC arguments (files, folders, list files, procedural names) into inputs."""

from __future__ import annotations

import importlib.util
import json
import os
import pathlib
import re
import xml.etree.ElementTree as ET

from graspxl_jax.objects.load import MESH_SUFFIXES
from graspxl_jax.objects.procedural import PROCEDURAL_PREFIX

PYBULLET_DATA_PREFIX = "pybullet_data:"
"""``pybullet_data:<path>``: a file of the pip package pybullet's data (`pybullet_data_path`)."""


SOURCE_TERMS = {
    "graspxl_mixed_train": (
        "the paper's training objects (graspxl_mixed_train): CC BY-NC 4.0 and PartNet's terms, "
        "non-commercial use only"
    ),
}
"""Data folders whose objects carry terms beyond the package's Apache-2.0: a folder name (a
path component of a source) and the terms a policy trained on them inherits."""


def source_terms(sources) -> list[str]:
    """The `SOURCE_TERMS` notes of ``sources`` (source strings, e.g. a run's objects), each
    once, in `SOURCE_TERMS` order; empty when none applies."""
    parts = {part for s in sources for part in pathlib.PurePath(str(s)).parts}
    return [note for folder, note in SOURCE_TERMS.items() if folder in parts]


def pybullet_data_path(src: str) -> str:
    """The file that ``pybullet_data:<path>`` names in the installed ``pybullet_data`` package
    (``pip install pybullet``), e.g. ``pybullet_data:random_urdfs/042/042.urdf``.

    Returns:
      The absolute path, or ``src`` unchanged when the package is not installed (the source
      then gets its own ``missing_file`` line).
    """
    spec = importlib.util.find_spec("pybullet_data")  # finds the package, imports nothing
    if spec is None or not spec.submodule_search_locations:
        return src
    root = pathlib.Path(next(iter(spec.submodule_search_locations)))
    return str(root / src.removeprefix(PYBULLET_DATA_PREFIX))


def expand_sources(srcs: list[str]) -> list[str]:
    """List the inputs named by ``srcs``, in a stable order.

    Rules: a ``procedural:<family>-<seed>`` name passes through; ``pybullet_data:<path>`` is
    that file of the pybullet package (`pybullet_data_path`); a ``.txt`` file lists one SRC
    per line (``#`` comments, paths relative to the file); any other file is one input. A folder
    is searched recursively: every ``.urdf`` is one input and the meshes it references are not
    inputs of their own; in a folder holding a mesh named ``model.*`` (the scanned-object
    layout, e.g. Google Scanned Objects) only that mesh is taken; otherwise every mesh file
    (``.obj .stl .ply .off .glb .gltf``) is an input. Duplicates are dropped.

    Args:
      srcs: command-line arguments.

    Returns:
      Sources as strings. A missing path is kept, so that it gets its own ``failed`` line.
    """
    out: list[str] = []
    for src in srcs:
        if src.startswith(PYBULLET_DATA_PREFIX):
            src = pybullet_data_path(src)
        path = pathlib.Path(src)
        if src.startswith(PROCEDURAL_PREFIX) or not path.is_dir():
            if path.suffix == ".txt" and path.is_file():
                lines = [ln.split("#")[0].strip() for ln in path.read_text().splitlines()]
                out += expand_sources(
                    [
                        ln
                        if ln.startswith((PROCEDURAL_PREFIX, PYBULLET_DATA_PREFIX))
                        else str(path.parent / ln)
                        for ln in lines
                        if ln
                    ]
                )
            else:
                out.append(src)
            continue
        if (path / "manifest.jsonl").is_file():  # a `prepare --out DIR` folder: its assets
            out += _prepared_assets(path)
            continue
        out += _scan_folder(path)
    return list(dict.fromkeys(out))


def _prepared_assets(root: pathlib.Path) -> list[str]:
    """The ``.npz`` of every ``ok`` line of a prepared folder's ``manifest.jsonl``."""
    out = []
    for text in (root / "manifest.jsonl").read_text().splitlines():
        line = json.loads(text) if text.strip() else {}
        if line.get("status") == "ok" and line.get("asset"):
            out.append(str(root / f"{line['asset']}.npz"))
    return out


def _scan_folder(root: pathlib.Path) -> list[str]:
    urdfs, meshes_by_dir = [], {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        for name in sorted(filenames):
            p = pathlib.Path(dirpath) / name
            if p.suffix.lower() == ".urdf":
                urdfs.append(p)
            elif p.suffix.lower() in MESH_SUFFIXES:
                meshes_by_dir.setdefault(p.parent, []).append(p)
    referenced = {ref.resolve() for u in urdfs for ref in _urdf_mesh_refs(u)}
    out = [str(u) for u in urdfs]
    for _, meshes in sorted(meshes_by_dir.items()):
        meshes = [m for m in meshes if m.resolve() not in referenced]
        models = [m for m in meshes if m.stem == "model"]
        out += [str(m) for m in (models or meshes)]
    return sorted(out)


def _urdf_mesh_refs(urdf: pathlib.Path) -> list[pathlib.Path]:
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return []
    refs = []
    for m in root.iter("mesh"):
        rel = re.sub(r"^(package|file)://", "", m.get("filename", ""))
        refs += [urdf.parent / rel, urdf.parent / pathlib.Path(rel).name]
    return refs
