"""Evaluation objectives: pre-sampled with a fixed seed, or read from a JSON file.

File format (JSON): ``{"objectives": [entry, ...]}`` or a bare list of entries; other top-level
keys are ignored, so an evaluation's own JSON output can be fed back. An entry::

    {"object": "procedural:mug-0100",    # source as listed, or the asset's name
     "heading": [0.0, 0.0, -1.0],        # approach direction, world frame (mandatory)
     "roll": 0.5,                        # wrist roll about the heading (rad), optional
     "midpoint": [0.01, 0.0, 0.58],      # target hand midpoint, world frame, optional
     "graspable": {"part": "handle"},    # graspable-area selector (objects.areas), optional
     "frame": "world"}                   # or "source", optional (default "world")

Frame ``world`` = the env's: the object resting on the table at its settled rest pose. Frame
``source`` = the object's source file (its units, axes and origin, as a graspable selector's;
a URDF's links posed at zero joint angles): heading and midpoint are carried to the world with
the object, ``p_world = R_rest (p_source - com_in_source) * scale + pos_rest`` (`to_world`),
and ``roll`` is measured as in the world frame but from `rotations.perpendicular` of the
source-frame heading (the source's z axis in place of the world's). An objective in the source
frame follows the object however it settles (a tipped object takes its objectives along).
Missing ``roll`` and ``midpoint`` take `graspxl_jax.env.make_objective`'s defaults.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import zlib
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax import rotations as rot
from graspxl_jax.env.objectives import HandExtent, ObjectData, Objective, sample_objective
from graspxl_jax.errors import ObjectiveError
from graspxl_jax.objects.asset import ObjectAsset

_KEYS = {"object", "heading", "roll", "midpoint", "graspable", "frame"}
FRAMES = ("world", "source")


@dataclasses.dataclass(frozen=True)
class ObjectiveSpec:
    """One objective as a file gives it (checked for form, not yet against the object).

    Attributes:
      object: the object it belongs to (source or asset name).
      heading: ``(3,)`` approach direction (not normalised).
      roll: wrist roll (rad), or None for the default.
      midpoint: ``(3,)`` target midpoint, or None for the default.
      graspable: a graspable-area selector, or None for the object's own labels.
      frame: ``"world"`` or ``"source"`` (the module docstring).
    """

    object: str
    heading: tuple[float, float, float]
    roll: float | None = None
    midpoint: tuple[float, float, float] | None = None
    graspable: dict | list | None = None
    frame: str = "world"


def _vector(entry: dict, key: str, where: str) -> tuple[float, float, float] | None:
    value = entry.get(key)
    if value is None:
        return None
    try:
        v = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ObjectiveError(f"{where}: {key} must be 3 finite numbers, got {value!r}")
    return tuple(float(x) for x in v)


def parse_entries(entries, where: str = "objectives") -> list[ObjectiveSpec]:
    """Check the form of a list of objective entries (see the module docstring).

    Raises:
      ObjectiveError: not a list, an entry that is not an object, unknown keys, a missing
        object or heading, a zero heading, non-finite numbers, a selector of the wrong type.
    """
    if isinstance(entries, dict) and "objectives" in entries:
        entries = entries["objectives"]
    if not isinstance(entries, list):
        raise ObjectiveError(f"{where}: expected a list of objectives or {{'objectives': [...]}}")
    out = []
    for i, entry in enumerate(entries):
        at = f"{where}[{i}]"
        if not isinstance(entry, dict):
            raise ObjectiveError(f"{at}: an objective is a JSON object, got {entry!r}")
        unknown = sorted(set(entry) - _KEYS)
        if unknown:
            raise ObjectiveError(f"{at}: unknown keys {unknown}; allowed: {sorted(_KEYS)}")
        name = entry.get("object")
        if not isinstance(name, str) or not name:
            raise ObjectiveError(f"{at}: 'object' (the object's source or name) is required")
        heading = _vector(entry, "heading", at)
        if heading is None:
            raise ObjectiveError(f"{at}: 'heading' is required")
        if np.linalg.norm(heading) < 1e-6:
            raise ObjectiveError(f"{at}: heading must be non-zero")
        roll = entry.get("roll")
        if roll is not None:
            if isinstance(roll, bool) or not isinstance(roll, int | float) or not np.isfinite(roll):
                raise ObjectiveError(f"{at}: roll must be a finite number, got {roll!r}")
            roll = float(roll)
        selector = entry.get("graspable")
        if selector is not None and not isinstance(selector, dict | list):
            raise ObjectiveError(f"{at}: graspable must be a selector object, got {selector!r}")
        frame = entry.get("frame", "world")
        if frame not in FRAMES:
            raise ObjectiveError(f"{at}: frame must be one of {list(FRAMES)}, got {frame!r}")
        midpoint = _vector(entry, "midpoint", at)
        out.append(ObjectiveSpec(name, heading, roll, midpoint, selector, frame))
    return out


def to_world(spec: ObjectiveSpec, asset: ObjectAsset, rest_pos, rest_quat) -> ObjectiveSpec:
    """A source-frame objective in the world frame of ``asset`` at its rest pose.

    Args:
      spec: an objective with ``frame="source"`` (others are returned as they are).
      asset: its object (``meta`` ``scale`` and ``com_in_source``, 1 and 0 when absent).
      rest_pos: ``(3,)``; rest_quat: ``(4,)`` w,x,y,z: the object frame's settled world pose.
    """
    if spec.frame != "source":
        return spec
    r = np.asarray(rot.quat_to_mat(jnp.asarray(rest_quat, jnp.float32)), np.float64)
    scale = float(asset.meta.get("scale", 1.0))
    com = np.asarray(asset.meta.get("com_in_source", (0.0, 0.0, 0.0)), np.float64)
    h_src = np.asarray(spec.heading, np.float64) / np.linalg.norm(spec.heading)
    heading = r @ h_src
    roll = None
    if spec.roll is not None:
        frame = np.asarray(rot.heading_roll_frame(jnp.asarray(h_src), jnp.asarray(spec.roll)))
        y = r @ frame[:, 1]
        roll = float(rot.roll_about(jnp.asarray(heading), jnp.asarray(y)))
    midpoint = None
    if spec.midpoint is not None:
        p = r @ ((np.asarray(spec.midpoint, np.float64) - com) * scale)
        midpoint = tuple(float(x) for x in p + np.asarray(rest_pos, np.float64))
    return dataclasses.replace(
        spec,
        heading=tuple(float(x) for x in heading),
        roll=roll,
        midpoint=midpoint,
        frame="world",
    )


def read_objectives(path: str | pathlib.Path) -> list[ObjectiveSpec]:
    """`parse_entries` of a JSON file.

    Raises:
      ObjectiveError: a missing or unreadable file, or malformed entries.
    """
    path = pathlib.Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ObjectiveError(f"objectives file {path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ObjectiveError(f"objectives file {path} is not valid JSON: {e}") from None
    return parse_entries(data, str(path))


def match_objects(
    specs: Sequence[ObjectiveSpec], aliases: Sequence[set[str]], skipped: set[str] = frozenset()
) -> list[int | None]:
    """The object index of each spec: the object whose aliases hold its ``object``.

    Args:
      specs: parsed entries.
      aliases: per object, the names it answers to (source, normalised path, asset name).
      skipped: names of objects that were dropped (failed or filtered): their specs get None.

    Raises:
      ObjectiveError: a spec naming no object, or more than one.
    """
    out = []
    for i, spec in enumerate(specs):
        hits = [k for k, names in enumerate(aliases) if spec.object in names]
        if len(hits) > 1:
            raise ObjectiveError(f"objective {i}: {spec.object!r} names {len(hits)} objects")
        if not hits and spec.object not in skipped:
            known = sorted(min(a, key=len) for a in aliases)
            raise ObjectiveError(
                f"objective {i}: no object {spec.object!r} is evaluated; objects: {known[:10]}"
            )
        out.append(hits[0] if hits else None)
    return out


def object_seed(asset_id: str) -> int:
    """A 31-bit integer from an asset id: objectives depend on the object, not its position."""
    return zlib.crc32(asset_id.encode()) & 0x7FFFFFFF


def trial_keys(seed: int, asset_ids: Sequence[str], trial: Sequence[int]) -> jax.Array:
    """PRNG keys ``(N, 2)`` of trials: ``fold_in(fold_in(key(seed), object), trial index)``."""
    base = jax.random.PRNGKey(seed)
    keys = [
        jax.random.fold_in(jax.random.fold_in(base, object_seed(a)), j)
        for a, j in zip(asset_ids, trial, strict=True)
    ]
    return jax.numpy.stack(keys)


RETRY_STREAM = 0x7E7A
"""Folded into a trial's key before the attempt: retries draw apart from the objectives."""


def retry_keys(seed: int, asset_ids: Sequence[str], trial: Sequence[int], attempt: int):
    """PRNG keys ``(N, 2)`` of the trials' attempt ``attempt`` (>= 1): `trial_keys` folded
    with `RETRY_STREAM`, then the attempt. A trial's draws depend on it alone, never on the
    other trials retried beside it."""
    keys = trial_keys(seed, asset_ids, trial)
    fold = jax.vmap(lambda k: jax.random.fold_in(jax.random.fold_in(k, RETRY_STREAM), attempt))
    return fold(keys)


def sample_objectives(keys: jax.Array, objects: ObjectData, cfg, extent: HandExtent) -> Objective:
    """The env's objective heuristics (`sample_objective`) for each world: leaves ``(N, ...)``.

    Args:
      keys: ``(N, 2)`` PRNG keys (`trial_keys`).
      objects: per-world `ObjectData`, leading axis N.
      cfg: env config; extent: the env's `GraspEnv.hand_extent`.
    """
    fn = jax.vmap(lambda k, o: sample_objective(k, o, cfg, extent))
    return jax.jit(fn)(keys, objects)


def to_entries(objective: Objective, names: Sequence[str]) -> list[dict]:
    """Objectives ``(N, ...)`` as file entries (without graspable selectors)."""
    o = jax.tree.map(np.asarray, objective)
    return [
        {
            "object": name,
            "heading": [float(x) for x in o.heading[i]],
            "roll": float(o.roll[i]),
            "midpoint": [float(x) for x in o.midpoint[i]],
        }
        for i, name in enumerate(names)
    ]
