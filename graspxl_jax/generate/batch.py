"""One batch's inputs: its prepared objects as a `WorldBatch`, reset keys and objectives.

World ``i < n`` of a batch is the batch's i-th sequence whose object was prepared, in sequence
order; worlds ``n..N-1`` repeat world 0 (padding to the fixed batch size, dropped afterwards),
so every batch of a run has the same N and, objects alike, one compiled program.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax.env import WorldBatch, build_worlds
from graspxl_jax.env.objectives import HandExtent, ObjectData, Objective, sample_objective
from graspxl_jax.env.worlds import DEFAULT_BACKEND
from graspxl_jax.errors import SceneError
from graspxl_jax.evaluate.objectives import object_seed
from graspxl_jax.generate.layout import ShardLayout
from graspxl_jax.objects import ObjectAsset, PrepareResult
from graspxl_jax.scene.build import Scene


def sequence_keys(seed: int, asset_ids, trials) -> jax.Array:
    """``(N, 2)`` PRNG keys, equal to `graspxl_jax.evaluate.objectives.trial_keys` (vectorised).

    ``fold_in(fold_in(key(seed), object_seed(id)), trial)``: a sequence's objective depends on
    its object's content and trial number only, never on its batch, shard or position.
    """
    base = jax.random.PRNGKey(seed)
    objects = jnp.asarray([object_seed(a) for a in asset_ids], jnp.uint32)
    trials = jnp.asarray(np.asarray(trials), jnp.uint32)
    fold = jax.vmap(lambda o, t: jax.random.fold_in(jax.random.fold_in(base, o), t))
    return fold(objects, trials)


def make_sampler(cfg, extent: HandExtent):
    """A jitted ``(keys (N, 2), objects) -> Objective`` of the env's objective heuristics (the
    same as `graspxl_jax.evaluate.objectives.sample_objectives`, compiled once per run)."""

    def sample(keys: jax.Array, objects: ObjectData) -> Objective:
        return jax.vmap(lambda k, o: sample_objective(k, o, cfg, extent))(keys, objects)

    return jax.jit(sample)


def failure(source_index: int, source: str, status: str, code: str, reason: str) -> dict:
    """A failures-file record."""
    return dict(source_index=source_index, source=source, status=status, code=code, reason=reason)


def check_fits(asset: ObjectAsset, scene: Scene) -> str | None:
    """Why ``asset`` does not fit the scene's object slots, or None."""
    cfg = scene.config
    if asset.n_pieces > cfg.n_pieces:
        return f"{asset.n_pieces} convex pieces; the scene has {cfg.n_pieces} slots (--pieces)"
    worst = max(len(p) for p in asset.pieces)
    if worst > cfg.max_hull_vertices:
        return f"a piece hull has {worst} vertices; the scene allows {cfg.max_hull_vertices}"
    return None


@dataclasses.dataclass(frozen=True)
class BatchInputs:
    """What the device needs for one batch, and what its worlds are.

    Attributes:
      batch: its number in the layout.
      env: the `WorldBatch` (N worlds), or None when no object of the batch was usable.
      keys: ``(N, 2)`` reset/objective keys.
      objective: leaves ``(N, ...)``.
      sequence: ``(n,)`` global sequence numbers of the real worlds 0..n-1.
      source_index: ``(n,)``; trial: ``(n,)``; object_id: ``(n,)`` str.
      failures: records of the batch's objects that could not be used.
      seconds: host time spent building it (objects prepared before not included).
    """

    batch: int
    env: WorldBatch | None
    keys: jax.Array | None
    objective: Objective | None
    sequence: np.ndarray
    source_index: np.ndarray
    trial: np.ndarray
    object_id: np.ndarray
    failures: list[dict]
    seconds: float = 0.0


def build_batch(
    layout: ShardLayout,
    batch: int,
    results: dict[int, PrepareResult],
    scene: Scene,
    cfg,
    sampler,
    seed: int,
    n_worlds: int,
    backend: str = DEFAULT_BACKEND,
    threads: int | None = None,
) -> BatchInputs:
    """The inputs of batch ``batch``.

    Args:
      layout: the dataset layout.
      batch: the batch number.
      results: `PrepareResult` of every source index of ``layout.batch_sources(batch)``.
      scene: the scene (hand, P piece slots).
      cfg: the env config.
      sampler: `make_sampler` of ``cfg``.
      seed: the dataset seed.
      n_worlds: N, worlds of every batch (>= ``layout.batch_size``, a multiple of the devices).
      backend, threads: the physics (`graspxl_jax.env.build_worlds`).
    """
    failures, usable = [], {}
    for i in layout.batch_sources(batch):
        r, source = results[i], layout.sources[i]
        if r.asset is None:
            line = r.line
            failures.append(failure(i, source, line["status"], line["code"], line["reason"]))
            continue
        why = check_fits(r.asset, scene)
        if why is not None:
            failures.append(failure(i, source, "failed", "scene", why))
            continue
        usable[i] = r.asset
    rows = [g for g in layout.batch_sequences(batch) if layout.locate(g)[0] in usable]
    located = [layout.locate(g) for g in rows]
    source_index = np.array([s for s, _ in located], np.int32)
    trial = np.array([t for _, t in located], np.int32)
    object_id = np.array([usable[s].id for s, _ in located], dtype=str)
    empty = BatchInputs(
        batch,
        None,
        None,
        None,
        np.zeros(0, np.int64),
        source_index[:0],
        trial[:0],
        object_id[:0],
        failures,
    )
    if not rows:
        return empty
    order = list(usable)
    assets = [usable[i] for i in order]
    pad = n_worlds - len(rows)
    world_object = np.array([order.index(s) for s in source_index], np.int32)
    assignment = np.concatenate([world_object, np.full(pad, world_object[0], np.int32)])
    try:
        env = build_worlds(
            scene.hand,
            assets,
            n_worlds,
            cfg,
            scene=scene,
            assignment=assignment,
            backend=backend,
            threads=threads,
        )
    except SceneError as e:  # objects that cannot share one program: the batch's objects fail
        failures += [failure(i, layout.sources[i], "failed", "scene", str(e)) for i in order]
        failures.sort(key=lambda f: f["source_index"])
        return dataclasses.replace(empty, failures=failures)
    keys = sequence_keys(
        seed,
        list(object_id) + [object_id[0]] * pad,
        np.concatenate([trial, np.full(pad, trial[0], np.int32)]),
    )
    objective = sampler(keys, env.objects)
    return BatchInputs(
        batch,
        env,
        keys,
        objective,
        np.asarray(rows, np.int64),
        source_index,
        trial,
        object_id,
        failures,
    )
