"""The dataset on disk: shard files (npz), written atomically (`graspxl_jax.atomic`: a unique
temporary file in the same folder, fsync, rename), and the index merged from them.

Layout of ``OUT/`` (see docs/generate.md for every field)::

    dataset.json            the settings that determine the content (checked on every rerun)
    shards/shard-000000.npz one file per shard; it exists only once complete
    index.jsonl             one line per sequence (merged from the shards at the end)
    failures.json           the objects that could not be prepared, with reasons
    summary.json            counts, success rate, timings of the last run

A shard holds n sequences of F = T + 1 frames (frame 0: the reset state; frame t: after
control step t). Per-sequence fields (`INDEX_FIELDS`) and frame fields (`FRAME_FIELDS`, each
``(n, F, ...)``) are plain arrays; ``meta`` is a 0-d string of JSON with the shard number, its
sequence range and the failed objects whose sequences it would have held. Everything loads with
``np.load(path)`` (no pickle).
"""

from __future__ import annotations

import json
import pathlib
import re
from collections.abc import Iterable, Mapping

import numpy as np

from graspxl_jax.atomic import remove_stale_temps, write_atomic, write_json
from graspxl_jax.generate.layout import shard_name

FORMAT = "graspxl_jax.generate/1"
"""Format tag stored in ``dataset.json`` and every shard's ``meta``."""

SHARDS = "shards"
DATASET = "dataset.json"
INDEX = "index.jsonl"
FAILURES = "failures.json"
SUMMARY = "summary.json"

INDEX_FIELDS = (
    "sequence",  # (n,) int64: global number (source_index * K + trial)
    "source_index",  # (n,) int32: index into dataset.json's sources
    "trial",  # (n,) int32: objective number k of the object (0..K-1)
    "object_id",  # (n,) str: the asset's content id (seeds the objective)
    "heading",  # (n, 3) float32: objective approach direction, world frame
    "roll",  # (n,) float32: objective wrist roll about the heading (rad)
    "midpoint",  # (n, 3) float32: objective hand midpoint, world frame (m)
    "success",  # (n,) bool: lifted, held, midpoint within range at the last step
    "unstable",  # (n,) bool: physics blew up at some step (then a failure, errors NaN)
    "lift",  # (n,) float32: object lift at the last step (m)
    "midpoint_error_cm",  # (n,) float32, last step
    "heading_error_rad",  # (n,) float32
    "heading_chord",  # (n,) float32
    "rotation_error_rad",  # (n,) float32
    "contact_ratio",  # (n,) float32
)
"""Per-sequence fields of a shard, also the columns of ``index.jsonl``."""

ATTEMPT_FIELD = "attempt"
"""``(n,) int32``: the attempt a sequence kept (0: the first), in a dataset made with
``--attempts`` above 1 only (after `INDEX_FIELDS`)."""


def index_fields(attempts: int = 1) -> tuple[str, ...]:
    """The per-sequence fields of a dataset made with ``attempts`` episodes per sequence."""
    return (*INDEX_FIELDS, ATTEMPT_FIELD) if attempts > 1 else INDEX_FIELDS


FRAME_FIELDS = (
    "qpos",  # (n, F, nq) float32: hand joints (wrist DoFs, fingers), then the object's 7
    "ctrl",  # (n, F, U) float32: PD targets
    "action",  # (n, F, U) float32: the action that led to the frame (frame 0: zeros)
    "wrist_pos",  # (n, F, 3) float32: wrist body position, world frame
    "wrist_quat",  # (n, F, 4) float32: wrist body orientation w,x,y,z
    "object_pos",  # (n, F, 3) float32: object position
    "object_quat",  # (n, F, 4) float32: object orientation w,x,y,z
    "contact_graspable",  # (n, F, L) uint8: link touches the graspable area
    "contact_non_graspable",  # (n, F, L) uint8: link touches the rest of the object
)
"""Per-frame fields of a shard (sequence-major)."""

_SHARD_RE = re.compile(r"^shard-(\d{6,})\.npz$")


def shard_path(out: str | pathlib.Path, shard: int) -> pathlib.Path:
    """``OUT/shards/shard-XXXXXX.npz``."""
    return pathlib.Path(out) / SHARDS / shard_name(shard)


def write_shard(
    out: str | pathlib.Path, shard: int, arrays: Mapping[str, np.ndarray], meta: dict
) -> pathlib.Path:
    """Write one shard atomically.

    Args:
      out: the dataset folder.
      shard: its number.
      arrays: every key of `INDEX_FIELDS` and `FRAME_FIELDS`, leading axis n (may be 0).
      meta: JSON-able; stored as the ``meta`` string with ``format`` and ``shard`` added.
    """
    missing = [k for k in (*INDEX_FIELDS, *FRAME_FIELDS) if k not in arrays]
    if missing:
        raise KeyError(f"shard arrays lack {missing}")
    meta = dict(format=FORMAT, shard=shard, **meta)
    payload = {k: np.asarray(v) for k, v in arrays.items()}
    payload["meta"] = np.array(json.dumps(meta))
    return write_atomic(shard_path(out, shard), lambda f: np.savez(f, **payload))


def finished_shards(out: str | pathlib.Path) -> set[int]:
    """Numbers of the shards present (complete) in ``OUT/shards``."""
    folder = pathlib.Path(out) / SHARDS
    if not folder.is_dir():
        return set()
    return {int(m.group(1)) for p in folder.iterdir() if (m := _SHARD_RE.match(p.name))}


def remove_stale_tmp(out: str | pathlib.Path) -> int:
    """Delete the shards' temporary files left by killed writers; call only when no writer
    runs. Returns how many."""
    return remove_stale_temps(pathlib.Path(out) / SHARDS, "shard-*")


def read_shard(path: str | pathlib.Path, fields: Iterable[str] | None = None) -> dict:
    """A shard's arrays (all, or only ``fields``) and its ``meta`` as a dict."""
    with np.load(path) as z:
        names = list(z.files) if fields is None else [*fields, "meta"]
        out = {k: z[k] for k in names}
    out["meta"] = json.loads(str(out["meta"]))
    return out


def _json_value(x):
    """A NumPy value as JSON: arrays as lists, NaN as None."""
    x = np.asarray(x)
    if x.ndim:
        return [_json_value(v) for v in x]
    if x.dtype.kind == "b":
        return bool(x)
    if x.dtype.kind in "iu":
        return int(x)
    if x.dtype.kind in "US":
        return str(x)
    v = float(x)
    return v if np.isfinite(v) else None


def index_rows(shard: int, data: Mapping[str, np.ndarray], sources) -> list[dict]:
    """The ``index.jsonl`` rows of one shard's `read_shard` data (``attempt`` too where the
    shard has it)."""
    fields = index_fields(2 if ATTEMPT_FIELD in data else 1)
    rows = []
    for i in range(len(data["sequence"])):
        row = dict(shard=shard, offset=i)
        row.update({k: _json_value(data[k][i]) for k in fields})
        row["source"] = sources[row["source_index"]]
        rows.append(row)
    return rows


def merge(out: str | pathlib.Path, n_shards: int, sources) -> dict:
    """Merge the shards' indexes into ``index.jsonl`` and their failures into ``failures.json``.

    Args:
      out: the dataset folder; n_shards: how many the layout has; sources: dataset.json's list.

    Returns:
      ``n_shards``, ``shards_done``, ``missing_shards`` (numbers), ``n_sequences``,
      ``n_success``, ``success_rate``, ``n_failed_objects``.
    """
    out = pathlib.Path(out)
    done = finished_shards(out)
    rows, failures, seen = [], [], set()
    for j in sorted(done):
        with np.load(shard_path(out, j)) as z:
            fields = index_fields(2 if ATTEMPT_FIELD in z.files else 1)
        data = read_shard(shard_path(out, j), fields)
        rows += index_rows(j, data, sources)
        for f in data["meta"].get("failures", []):
            if f["source_index"] not in seen:  # an object may straddle two shards
                seen.add(f["source_index"])
                failures.append(f)
    text = "".join(json.dumps(r) + "\n" for r in rows).encode()
    write_atomic(out / INDEX, lambda f: f.write(text))
    failures.sort(key=lambda f: f["source_index"])
    write_json(out / FAILURES, failures)
    n_success = sum(r["success"] for r in rows)
    return dict(
        n_shards=n_shards,
        shards_done=len(done),
        missing_shards=sorted(set(range(n_shards)) - done),
        n_sequences=len(rows),
        n_success=n_success,
        success_rate=n_success / len(rows) if rows else None,
        n_failed_objects=len(failures),
    )


def read_index(out: str | pathlib.Path) -> list[dict]:
    """The rows of ``OUT/index.jsonl``."""
    lines = (pathlib.Path(out) / INDEX).read_text().splitlines()
    return [json.loads(line) for line in lines if line]
