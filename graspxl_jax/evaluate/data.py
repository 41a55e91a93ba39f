"""Object sources of an evaluation: list files, folders and names, prepared through the cache.

The lists in ``objects/`` (``train.txt``, ``validation.txt``) name data files by paths relative
to the list file, as `graspxl_jax.objects.expand_sources` reads them: ``../../shared/objects/...``
from ``objects/``, i.e. the ``shared/`` folder beside the repository (`DEFAULT_DATA_ROOT`).
A ``data_root`` re-roots every source under that folder elsewhere.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence

from graspxl_jax.objects import ObjectAsset, ObjectConfig, expand_sources, run_prepare
from graspxl_jax.objects.procedural import PROCEDURAL_PREFIX

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_DATA_ROOT = REPO_ROOT.parent / "shared"
"""Where the relative paths of the ``objects/`` lists point (``../shared`` from the repo)."""


def reroot(src: str, old: str | pathlib.Path, new: str | pathlib.Path) -> str:
    """``src`` moved from under the folder ``old`` to under ``new`` (other sources kept)."""
    if src.startswith(PROCEDURAL_PREFIX):
        return src
    old = os.path.normpath(os.path.abspath(old))
    path = os.path.normpath(os.path.abspath(src))
    if path.startswith(old + os.sep):
        return str(pathlib.Path(new) / os.path.relpath(path, old))
    return src


def resolve_sources(srcs: Sequence[str], data_root: str | pathlib.Path | None = None) -> list[str]:
    """`expand_sources` with sources under `DEFAULT_DATA_ROOT` moved under ``data_root``: the
    given ones before expanding (a folder is listed where it is) and a list file's entries.

    Args:
      srcs: list files, folders, mesh/URDF paths or procedural names.
      data_root: where the shared data lives, if not at `DEFAULT_DATA_ROOT`; None keeps paths.
    """
    if data_root is None:
        return expand_sources(list(srcs))
    moved = [reroot(s, DEFAULT_DATA_ROOT, data_root) for s in srcs]
    return [reroot(s, DEFAULT_DATA_ROOT, data_root) for s in expand_sources(moved)]


def aliases(source: str, asset: ObjectAsset) -> set[str]:
    """Names an objectives file may use for an object: its source, absolute path and name."""
    names = {source, asset.name}
    if not source.startswith(PROCEDURAL_PREFIX):
        names.add(os.path.normpath(os.path.abspath(source)))
    return names


def prepare_objects(
    sources: Sequence[str],
    cache_dir: str | pathlib.Path | None = None,
    jobs: int = 1,
    config: ObjectConfig | None = None,
    graspable=None,
) -> tuple[list[tuple[str, ObjectAsset]], list[dict]]:
    """Prepare (or fetch from the cache) every source with the default pipeline settings.

    The same settings as training (`graspxl_jax.train.load_objects`), so the cache is shared.

    Args:
      sources: resolved sources (`resolve_sources`).
      cache_dir: the objects cache (default: the pipeline's).
      jobs: worker processes for objects not in the cache.
      config: other pipeline settings (e.g. ``ObjectConfig(scale="objaverse:small")``).
      graspable: a graspable-area selector applied to every source, or None.

    Returns:
      ``(source, asset)`` pairs of the usable objects, in source order, and one record
      ``{source, status, code, reason}`` per object that failed or was filtered.
    """
    results = dict(
        run_prepare(
            list(sources),
            config or ObjectConfig(),
            graspable=graspable,
            cache_dir=cache_dir,
            jobs=jobs,
        )
    )
    ok, dropped = [], []
    for i, source in enumerate(sources):
        r = results[i]
        if r.asset is not None:
            ok.append((source, r.asset))
        else:
            dropped.append({k: r.line[k] for k in ("source", "status", "code", "reason")})
    return ok, dropped
