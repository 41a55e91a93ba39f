"""The paper's evaluation protocol: pre-sampled objectives, grasp + hold + lift, final metrics.

Every trial (object x objective) is one world of a `WorldBatch`; all trials run in as few
batches as ``max_worlds`` allows. An episode is ``grasp_steps + hold_steps + lift_steps``
control steps (100 + 30 + 50 in evaluation, phase ``free``) from the env's start pose for the
objective; the controller (a policy or the PD baseline) acts on the batched state. The
rollout keeps only the metrics of `metrics.RECORD_KEYS` per step. With ``resume_dir`` each
finished batch is kept on disk (written atomically), so an interrupted evaluation resumes at its
first unfinished batch and gives the same result as an uninterrupted one; a kept batch belongs
to the policy whose parameters made it (`evaluate`'s ``policy_digest``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pathlib
import sys
import time
import zipfile
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from graspxl_jax import atomic
from graspxl_jax.control import Controller
from graspxl_jax.env import WorldBatch, build_worlds, episode_steps, make_objective
from graspxl_jax.env.objectives import Objective, world_points
from graspxl_jax.env.worlds import fitted_scene_config, refused_objects
from graspxl_jax.errors import GraspXLError, MeshError, ObjectiveError
from graspxl_jax.evaluate import metrics
from graspxl_jax.evaluate.objectives import (
    ObjectiveSpec,
    retry_keys,
    sample_objectives,
    to_entries,
    to_world,
    trial_keys,
)
from graspxl_jax.hands import HandSpec, hand_id
from graspxl_jax.objects import ObjectAsset, ObjectConfig, prepare_contained
from graspxl_jax.physics import resolve_backend
from graspxl_jax.scene.build import SceneConfig

MAX_CHUNK = 30
"""Most control steps per jitted call (the progress bar moves once per call)."""

COMPONENTS = ("heading", "roll", "midpoint")
"""Objective components a sampled objective can give; the others take `make_objective`'s
defaults (roll: narrowest grasp width; midpoint: graspable centroid)."""


@dataclasses.dataclass(frozen=True)
class Trial:
    """One evaluation episode.

    Attributes:
      object: index of its object.
      index: its number among its object's trials (picks the sampled objective).
      spec: the objective from a file, or None for a sampled one.
    """

    object: int
    index: int
    spec: ObjectiveSpec | None = None


def plan_trials(
    n_objects: int,
    per_object: int,
    specs: Sequence[ObjectiveSpec] = (),
    matched: Sequence[int | None] = (),
) -> list[Trial]:
    """Trials, object by object: the file's objectives of an object, else ``per_object``
    sampled ones.

    Args:
      n_objects: K.
      per_object: sampled objectives of each object without file objectives.
      specs: objectives read from a file; matched: their object indices (None: skip).
    """
    from_file: dict[int, list[ObjectiveSpec]] = {}
    for spec, k in zip(specs, matched, strict=True):
        if k is not None:
            from_file.setdefault(k, []).append(spec)
    trials = []
    for k in range(n_objects):
        listed = from_file.get(k)
        if listed:
            trials += [Trial(k, j, s) for j, s in enumerate(listed)]
        else:
            trials += [Trial(k, j) for j in range(per_object)]
    return trials


def graspable_mask(source: str, asset: ObjectAsset, selector, cache_dir=None) -> np.ndarray:
    """The ``(N,)`` graspable mask of a selector on an asset's surface samples.

    The object is prepared again with the selector (cached; in a contained worker) and the
    pipeline settings the asset was made with (its ``meta["config"]``: an object kept with
    ``--no-filter`` stays kept), which samples the same points.

    Raises:
      MeshError: the selector does not fit the object, or the samples differ.
    """
    labelled = prepare_contained(
        source, _asset_config(asset), graspable=selector, cache_dir=cache_dir
    )
    if labelled.points.shape != asset.points.shape or not np.allclose(
        labelled.points, asset.points, atol=1e-6
    ):
        raise MeshError(f"{source}: the selector's asset does not sample the same points")
    return np.asarray(labelled.point_graspable, np.float32)


def _asset_config(asset: ObjectAsset) -> ObjectConfig:
    """The pipeline settings an asset records, or the defaults (an asset without them)."""
    stored = asset.meta.get("config")
    fields = {f.name for f in dataclasses.fields(ObjectConfig)}
    if not isinstance(stored, dict) or set(stored) != fields:
        return ObjectConfig()
    return ObjectConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in stored.items()})


def build_objectives(
    env: WorldBatch,
    trials: Sequence[Trial],
    objects: Sequence[tuple[str, ObjectAsset]],
    seed: int,
    cache_dir=None,
    given: Sequence[str] = COMPONENTS,
) -> Objective:
    """Every world's objective: sampled (seeded per object and trial) or from its spec.

    ``given``: the components of an objective that are kept (the heading always is), sampled
    or from a file; the others take their defaults, as for a file entry without them (the
    paper's Table 7).

    Returns:
      `Objective` with leaves ``(N, ...)``.

    Raises:
      ObjectiveError: a file objective that does not fit its object (e.g. a far midpoint).
    """
    cfg, extent = env.unwrapped.config, env.unwrapped.hand_extent
    ids = [objects[t.object][1].id for t in trials]
    keys = trial_keys(seed, ids, [t.index for t in trials])
    out = jax.tree.map(np.array, sample_objectives(keys, env.objects, cfg, extent))
    masks: dict[tuple[int, str], np.ndarray] = {}  # (object, selector): one prepare each
    for w, trial in enumerate(trials):
        spec, (source, asset) = trial.spec, objects[trial.object]
        if spec is not None:
            spec = dataclasses.replace(
                spec,
                roll=spec.roll if "roll" in given else None,
                midpoint=spec.midpoint if "midpoint" in given else None,
            )
        else:
            if set(given) >= set(COMPONENTS):
                continue
            spec = ObjectiveSpec(
                source,
                tuple(float(x) for x in out.heading[w]),
                float(out.roll[w]) if "roll" in given else None,
                tuple(float(x) for x in out.midpoint[w]) if "midpoint" in given else None,
            )
        obj = jax.tree.map(lambda x, w=w: x[w], env.objects)
        spec = to_world(spec, asset, np.asarray(obj.rest_pos), np.asarray(obj.rest_quat))
        points = np.asarray(world_points(obj)[0])
        if spec.graspable is None:
            mask = np.asarray(obj.graspable)
        else:
            key = (trial.object, json.dumps(spec.graspable, sort_keys=True))
            if key not in masks:
                masks[key] = graspable_mask(source, asset, spec.graspable, cache_dir)
            mask = masks[key]
        try:
            o = make_objective(points, mask, spec.heading, spec.roll, spec.midpoint)
        except ObjectiveError as e:
            raise ObjectiveError(f"objective {trial.index} of {source}: {e}") from None
        for name, value in o._asdict().items():
            getattr(out, name)[w] = np.asarray(value)
    return jax.tree.map(jnp.asarray, out)


def _chunk_length(n_steps: int) -> int:
    """The largest divisor of ``n_steps`` up to `MAX_CHUNK` (one compiled chunk length)."""
    return max(c for c in range(1, min(n_steps, MAX_CHUNK) + 1) if n_steps % c == 0)


def rollout(
    env: WorldBatch,
    controller: Controller,
    objective: Objective,
    n_steps: int,
    seed: int = 0,
    bar: tqdm | None = None,
) -> dict[str, np.ndarray]:
    """Run one batch of episodes and record `metrics.RECORD_KEYS` at every step.

    Args:
      env: the batch (N worlds); controller: batched state -> ``(N, U)`` actions.
      objective: leaves ``(N, ...)``; n_steps: T control steps.
      seed: the reset's key (stored in ``state.info``; reset itself is deterministic).
      bar: a progress bar advanced by the control steps done.

    Returns:
      Each key of `metrics.RECORD_KEYS` as ``(T, N)`` NumPy.
    """
    chunk = _chunk_length(n_steps)

    def advance(state):
        def body(s, _):
            s = env.step(s, controller(s))
            return s, {k: s.metrics[k] for k in metrics.RECORD_KEYS}

        return jax.lax.scan(body, state, None, length=chunk)

    advance = jax.jit(advance)
    state = jax.jit(env.reset_to)(jax.random.PRNGKey(seed), objective)
    parts = []
    for _ in range(n_steps // chunk):
        state, m = advance(state)
        parts.append(jax.tree.map(np.asarray, m))
        if bar is not None:
            bar.update(chunk)
    return {k: np.concatenate([p[k] for p in parts]) for k in metrics.RECORD_KEYS}


def batch_fingerprint(key: str, hand: HandSpec, objects, cfg, trials, seed: int, **more) -> str:
    """What one evaluation's batches depend on, as a hex digest (see `evaluate`'s ``resume_dir``).

    ``key`` names the controller (the caller's: a policy checkpoint, the baseline's settings);
    the rest is the hand (its description and `hand_id`, so an edited grasp pose, gain or
    MJCF counts as another hand), the objects' sources and content ids, the env config, the
    trials and their objectives' seed, and ``more`` (batch size, scene settings, given
    components).
    """
    parts = dict(
        key=key,
        hand=repr(hand),
        hand_id=hand_id(hand),
        objects=[(source, asset.id) for source, asset in objects],
        cfg=cfg.to_dict(),
        trials=[(t.object, t.index, repr(t.spec)) for t in trials],
        seed=seed,
        **more,
    )
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=repr).encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class KeptBatch:
    """A batch read back from ``resume_dir`` (`load_batch`).

    Attributes:
      recorded: `metrics.RECORD_KEYS` -> ``(T, n)`` per-step metrics of its n trials.
      entries: its n objectives as file entries.
      policy: the parameter digest it records ("" for a baseline), or None where it was
        written before batches recorded one.
    """

    recorded: dict
    entries: list
    policy: str | None


def load_batch(path: pathlib.Path, fingerprint: str, note=None) -> KeptBatch | None:
    """A kept batch of the evaluation ``fingerprint`` names, or None: missing, another
    evaluation's, or unreadable (a truncated file, an empty one, another format), which
    ``note`` (``str -> None``; default stderr) is told in one line since it is recomputed."""
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["fingerprint"]) != fingerprint:
                return None
            recorded = {k: z[k] for k in metrics.RECORD_KEYS}
            policy = str(z["policy"]) if "policy" in z.files else None
            entries = json.loads(str(z["entries"]))
    except EOFError:
        why = "empty"
    except zipfile.BadZipFile as e:
        why = f"truncated or damaged: {e}"
    except (OSError, KeyError, ValueError) as e:
        why = f"unreadable: {e}"
    else:
        return KeptBatch(recorded, entries, policy)
    (note or _stderr)(f"note: kept batch {path} is {why}; recomputing it")
    return None


def _stderr(text: str) -> None:
    tqdm.write(text, file=sys.stderr)


def save_batch(
    path: pathlib.Path, fingerprint: str, recorded: dict, entries: list, policy: str = ""
) -> None:
    """Write a batch atomically (`graspxl_jax.atomic`), with the digest of the policy that made
    it (``policy``; "" for a baseline)."""
    arrays = dict(fingerprint=fingerprint, policy=policy, entries=json.dumps(entries), **recorded)
    atomic.write_atomic(path, lambda f: np.savez(f, **arrays))


def claim_batches(resume_dir, kept: Sequence[KeptBatch | None], policy: str) -> list[int]:
    """Check that kept batches belong to the policy of parameter digest ``policy`` ("" for a
    baseline); return the indices of those to adopt.

    The migration rule: a batch written before batches recorded a digest is adopted as the
    given policy's (the evaluation's other settings, its fingerprint, already match); a batch
    of the same settings but another digest is refused: the policy changed under the same
    name and step (retrained or replaced in place), and its results are not this policy's.

    Raises:
      GraspXLError: a batch made by other parameters.
    """
    adopt = []
    for i, k in enumerate(kept):
        if k is None:
            continue
        if k.policy is None:
            if policy:  # a baseline's old batches have nothing to claim
                adopt.append(i)
        elif k.policy != policy:
            raise GraspXLError(
                f"{resume_dir} holds batches of this evaluation made by other parameters "
                f"(digest {k.policy[:12] or 'none: a baseline'}; the policy now given has "
                f"{policy[:12] or 'none'}): it changed since they were written. Remove the "
                "folder or pass another --resume-dir"
            )
    return adopt


def _drop_unbuildable(hand: HandSpec, objects, matched, scene_config: SceneConfig | None):
    """``(objects, matched, unbuildable)``: the objects whose scene builds, the file
    objectives' indices into them (None for a dropped object's), and a record per dropped one
    (``source``, ``status`` "scene", ``reason``), each also said on stderr.

    Raises:
      MeshError: no object's scene builds.
    """
    keep, unbuildable = refused_objects(hand, scene_config or SceneConfig(), objects)
    if not unbuildable:
        return objects, matched, []
    if not keep:
        raise MeshError(f"no object's scene builds: {unbuildable[0]['reason']}")
    new = {old: j for j, old in enumerate(keep)}
    return (
        [objects[i] for i in keep],
        [None if k is None else new.get(k) for k in matched],
        unbuildable,
    )


def evaluate(
    hand: HandSpec,
    objects: Sequence[tuple[str, ObjectAsset]],
    cfg,
    make_controller: Callable[[WorldBatch], Controller],
    *,
    per_object: int = 5,
    specs: Sequence[ObjectiveSpec] = (),
    matched: Sequence[int | None] = (),
    seed: int = 0,
    max_worlds: int = 4096,
    cache_dir=None,
    progress: bool = True,
    given: Sequence[str] = COMPONENTS,
    scene_config: SceneConfig | None = None,
    resume_dir: str | os.PathLike | None = None,
    resume_key: str = "",
    backend: str = "auto",
    threads: int | None = None,
    policy_digest: str = "",
    attempts: int = 1,
    make_retry: Callable[[WorldBatch, jax.Array], Controller] | None = None,
    retry_key: str = "",
) -> dict:
    """Evaluate a controller on objects with the paper's protocol.

    Args:
      hand: the hand.
      objects: ``(source, asset)`` pairs (K); summary keys are the sources.
      cfg: the env config (phase ``free``, ``lift_steps`` 50 for the paper's protocol).
      make_controller: ``env -> controller`` (e.g. the PD baseline, or a trained policy after
        checking the env's observation size).
      per_object: sampled objectives per object (objects without file objectives).
      specs, matched: objectives from a file and their object indices (`match_objects`).
      seed: objective sampling seed.
      max_worlds: most worlds per batch (each batch compiles once).
      cache_dir: objects cache (for graspable selectors of file objectives).
      progress: show a progress bar.
      given: components of the sampled objectives kept (see `build_objectives`).
      scene_config: scene settings (``n_pieces`` is set from the objects); None: the
        defaults. A policy's are its run's: pass ``ControllerChoice.scene_config()``
        (`graspxl_jax.control`), where other physics can only be asked for by name.
        ``object_friction=None`` takes each asset's own friction.
      resume_dir: keep each finished batch here (``batch-NNNN.npz``, written atomically) and
        reuse the ones an earlier call of the same evaluation left: same ``resume_key``, hand
        (`hand_id` included), objects, config, trials, seed and batch size
        (`batch_fingerprint`); files of any other evaluation are overwritten. The caller
        removes the folder when it is done with it.
        A kept batch that is truncated or empty is recomputed, with a note. Each batch
        records ``policy_digest``: a batch of the same settings made by other parameters stops
        the call (`claim_batches`); one written before batches recorded a digest is adopted
        as this policy's, with a note, and rewritten with it.
      resume_key: names the controller for ``resume_dir`` (e.g. its checkpoint and step).
      policy_digest: the digest of the policy's parameters (`Policy.digest`); "" for a
        baseline.
      backend: the physics (`graspxl_jax.physics.BACKENDS`; auto: mjx on a GPU, else native);
        kept batches are reused only from the same backend.
      threads: native backend's threads (None: the usable cores).
      attempts: tries per trial (1: the controller's one episode, the paper's protocol).
        Attempt a > 0 reruns the trials that no attempt has yet won, on the same objectives,
        with ``make_retry(env, keys)``'s controller (``keys`` ``(N, 2)``: `retry_keys` of each
        world's trial and a, e.g. a policy drawing another plan); a trial keeps the record of
        its first successful attempt, else of attempt 0. ``retry_key`` names how
        ``make_retry`` draws (for ``resume_dir``; its batches are ``attempt-A-NNNN.npz``).

    Returns:
      ``overall`` and ``objects`` (`metrics.summarize`), ``objectives`` (file entries, feed
      back with ``--objectives``), ``trials`` (per-trial final metrics), ``n_batches``,
      ``resumed_batches`` (taken from ``resume_dir``), ``scene`` (the scene settings),
      ``backend``, ``seconds`` (this call's) and ``unbuildable`` (the objects left out
      because their scene fails: `refused_objects`; the rest are evaluated). With ``attempts``
      > 1, each trial's ``attempt`` (0-based: the one its record is from) and ``attempts``:
      ``max``, ``episodes`` (all attempts' rollouts) and ``succeeded_at`` (successes per
      attempt).

    Raises:
      MeshError: no objects, or none whose scene builds; ObjectiveError: see
        `build_objectives`; GraspXLError: ``resume_dir`` holds another policy's batches of
        this evaluation.
    """
    if not objects:
        raise MeshError("no usable objects to evaluate")
    if attempts < 1 or (attempts > 1 and make_retry is None):
        raise GraspXLError(f"attempts must be >= 1 and > 1 only with make_retry, got {attempts}")
    unknown = sorted(set(given) - set(COMPONENTS))
    if unknown or "heading" not in given:
        raise ObjectiveError(f"given must hold 'heading' and only {COMPONENTS}, got {given}")
    backend = resolve_backend(backend)
    objects, matched, unbuildable = _drop_unbuildable(hand, objects, matched, scene_config)
    trials = plan_trials(len(objects), per_object, specs, matched)
    if not trials:
        raise ObjectiveError("no trials: give --per-object >= 1 or objectives for the objects")
    assets = [a for _, a in objects]
    scene_config = fitted_scene_config(scene_config or SceneConfig(), assets)
    n_steps = episode_steps(cfg, with_lift=True)
    batches = [trials[i : i + max_worlds] for i in range(0, len(trials), max_worlds)]
    start = time.perf_counter()
    bar = tqdm(total=n_steps * len(batches), unit="step", desc="evaluate", disable=not progress)

    def fingerprint_of(these: Sequence[Trial], **more) -> str:
        return batch_fingerprint(
            resume_key,
            hand,
            objects,
            cfg,
            these,
            seed,
            max_worlds=max_worlds,
            given=sorted(given),
            scene=dataclasses.asdict(scene_config),
            backend=backend,
            **more,
        )

    fingerprint = fingerprint_of(trials)
    paths = [
        None if resume_dir is None else pathlib.Path(resume_dir) / f"batch-{i:04d}.npz"
        for i in range(len(batches))
    ]
    # Every kept batch is read first, so a folder of another policy is refused before any work.
    kept = [None if p is None else load_batch(p, fingerprint, _stderr) for p in paths]
    adopt = claim_batches(resume_dir, kept, policy_digest)
    if adopt:
        _stderr(
            f"note: {resume_dir}: {len(adopt)} kept batches were written before batches recorded "
            f"their policy; adopted as the results of the parameters now given "
            f"({policy_digest[:12] or 'a baseline'})"
        )
        for i in adopt:
            k = kept[i]
            save_batch(paths[i], fingerprint, k.recorded, k.entries, policy_digest)

    def run_batches(chunks, chunk_paths, chunk_kept, make_for, fp):
        """Roll out ``chunks`` (lists of trials), reusing the kept ones; return the recorded
        steps (``(T, n)`` per key), the entries of their trials, in order, and how many
        chunks were kept ones."""
        steps, entries, reused = [], [], 0
        for i, batch in enumerate(chunks):
            path = chunk_paths[i]
            if chunk_kept[i] is not None:
                recorded, batch_entries = chunk_kept[i].recorded, chunk_kept[i].entries
                chunk_kept[i] = None  # its arrays live on in `steps` only
                reused += 1
                bar.update(n_steps)
            else:
                assignment = np.array([t.object for t in batch])
                env = build_worlds(
                    hand,
                    assets,
                    len(batch),
                    cfg,
                    scene=scene_config,
                    assignment=assignment,
                    backend=backend,
                    threads=threads,
                )
                objective = build_objectives(env, batch, objects, seed, cache_dir, given)
                controller = make_for(env, batch)
                recorded = rollout(env, controller, objective, n_steps, seed, bar)
                names = [objects[t.object][0] for t in batch]
                batch_entries = to_entries(objective, names)
                for entry, t in zip(batch_entries, batch, strict=True):
                    if t.spec is not None and t.spec.graspable is not None:
                        entry["graspable"] = t.spec.graspable
                if path is not None:
                    save_batch(path, fp, recorded, batch_entries, policy_digest)
            steps.append(recorded)
            entries.extend(batch_entries)
        joined = {k: np.concatenate([s[k] for s in steps], axis=1) for k in metrics.RECORD_KEYS}
        return joined, entries, reused

    recorded, entries, resumed = run_batches(
        batches, paths, kept, lambda env, _: make_controller(env), fingerprint
    )
    hold_end = episode_steps(cfg, with_lift=False)
    lift = float(cfg.success.lift)
    used = np.zeros(len(trials), np.int64)  # the attempt each trial's record is from
    episodes = len(trials)
    for attempt in range(1, attempts):
        failed = np.flatnonzero(metrics.outcomes(recorded, hold_end, lift) != "success")
        if failed.size == 0:
            break
        retry = [trials[i] for i in failed]
        chunks = [retry[i : i + max_worlds] for i in range(0, len(retry), max_worlds)]
        bar.total += n_steps * len(chunks)
        fp = fingerprint_of(retry, attempt=attempt, retry=retry_key)
        chunk_paths = [
            None
            if resume_dir is None
            else pathlib.Path(resume_dir) / f"attempt-{attempt}-{i:04d}.npz"
            for i in range(len(chunks))
        ]
        chunk_kept = [None if q is None else load_batch(q, fp, _stderr) for q in chunk_paths]
        claim_batches(resume_dir, chunk_kept, policy_digest)  # refuses another policy's

        def make_for(env, batch, attempt=attempt):
            ids = [objects[t.object][1].id for t in batch]
            keys = retry_keys(seed, ids, [t.index for t in batch], attempt)
            return make_retry(env, keys)

        again, _, reused = run_batches(chunks, chunk_paths, chunk_kept, make_for, fp)
        resumed += reused
        episodes += len(retry)
        won = metrics.outcomes(again, hold_end, lift) == "success"
        for k in metrics.RECORD_KEYS:
            recorded[k][:, failed[won]] = again[k][:, won]
        used[failed[won]] = attempt
    bar.close()
    final = metrics.final_metrics(recorded)
    outcome = metrics.outcomes(recorded, hold_end, lift)
    trial_object = np.array([t.object for t in trials])
    summary = metrics.summarize(dict(final, outcome=outcome), trial_object, [s for s, _ in objects])
    per_trial = [
        dict(
            object=objects[t.object][0],
            trial=t.index,
            **{k: _json_number(final[k][i]) for k in final},
            outcome=str(outcome[i]),
            **({"attempt": int(used[i])} if attempts > 1 else {}),
        )
        for i, t in enumerate(trials)
    ]
    if attempts > 1:
        succeeded = np.asarray(final["success"], bool)
        summary["attempts"] = dict(
            max=attempts,
            episodes=episodes,
            succeeded_at=[int(np.sum(succeeded & (used == a))) for a in range(attempts)],
        )
    return dict(
        **summary,
        unbuildable=unbuildable,
        objectives=entries,
        trials=per_trial,
        n_batches=len(batches),
        resumed_batches=resumed,
        episode_steps=n_steps,
        scene=dataclasses.asdict(scene_config),
        backend=backend,
        seconds=round(time.perf_counter() - start, 2),
    )


def _json_number(x):
    """A NumPy scalar as JSON: bools as bools, NaN as None."""
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    x = float(x)
    return None if not np.isfinite(x) else x
