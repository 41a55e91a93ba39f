"""Generate a dataset: lay out its shards, skip finished shards, prepare, roll out, write, merge.

`generate` is the CLI's engine. A dataset's content is a pure function of its identity
(`identity`: sources, K, seed, shard size, shards per batch, piece slots, hand, controller
and its parameters' digest, env config): every batch is rolled out whole with fixed N worlds,
its objectives are seeded by object content and trial number, and a shard is written only
complete (`graspxl_jax.atomic`: unique temporary file, fsync, rename).
A rerun of the same command therefore skips the finished shards, re-runs any batch with a
missing shard, writes only the missing ones, and ends with the same dataset as an
uninterrupted run. A different identity in an existing folder is refused; so is another
policy's, told by its parameters' digest (a dataset begun before the digest was recorded is
adopted as the given policy's: `check_identity`).

Several processes (hosts): each makes the batches ``b % P == p`` into the same folder (shared
storage); after a barrier process 0 merges the index. Without ``jax.distributed`` the merge can
be repeated by anyone with ``python -m graspxl_jax.generate merge OUT``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import pathlib
import sys
import time
from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from graspxl_jax.config import env_record, read_env_config, scene_record
from graspxl_jax.env.config import episode_steps
from graspxl_jax.env.plan import plan_size
from graspxl_jax.env.poses import hand_extent
from graspxl_jax.env.worlds import DEFAULT_BACKEND, world_scene
from graspxl_jax.errors import GraspXLError
from graspxl_jax.evaluate import metrics
from graspxl_jax.evaluate.attempts import keep_first_successes
from graspxl_jax.evaluate.objectives import retry_keys
from graspxl_jax.generate import shards
from graspxl_jax.generate.batch import BatchInputs, build_batch, make_sampler
from graspxl_jax.generate.canonical import Layout
from graspxl_jax.generate.layout import ShardLayout
from graspxl_jax.generate.producer import Producer
from graspxl_jax.generate.program import Programs, padded_worlds, world_mesh
from graspxl_jax.hands import HandSpec
from graspxl_jax.objects import ObjectConfig, run_prepare
from graspxl_jax.scene.build import SceneConfig

PAUSE_ENV = "GRASPXL_GENERATE_PAUSE_AFTER_SHARD"
"""Seconds to sleep after each shard write (tests use it to SIGKILL between shards)."""


@dataclasses.dataclass(frozen=True)
class Job:
    """Everything `generate` needs besides the objects' preparation settings.

    Attributes:
      layout: the layout (sources, K, shard size, shards per batch).
      hand: the hand; pieces: P object piece slots of the scene.
      cfg: the env config (grasp/hold/lift steps, ...).
      controller: a `graspxl_jax.control.ControllerChoice` (policy or PD baseline).
      seed: objective seed.
      out: the dataset folder.
      backend: the physics, ``"mjx"`` or ``"native"`` (resolved; part of the dataset's
        identity: the two backends' trajectories differ); threads: native threads.
      scene: the scene settings (``n_pieces`` is ``pieces``); None: the controller's (a
        policy's run's physics). Part of the identity where it differs from the controller's.
      attempts: episodes a sequence may take (1 to `graspxl_jax.rollout.run.MAX_ATTEMPTS`;
        above 1 only for a controller that draws plans): a failed sequence is rerun with a
        plan drawn from the policy, as ``evaluate --attempts`` does, and keeps its first
        successful attempt (`retry_batch`). Part of the identity where above 1.
    """

    layout: ShardLayout
    hand: HandSpec
    pieces: int
    cfg: object
    controller: object
    seed: int
    out: pathlib.Path
    backend: str = DEFAULT_BACKEND
    threads: int | None = None
    scene: SceneConfig | None = None
    attempts: int = 1

    @property
    def n_steps(self) -> int:
        return episode_steps(self.cfg, with_lift=True)


def policy_digest(controller) -> str | None:
    """The parameter digest of a controller's policy (`Policy.digest`), None for a baseline."""
    policy = getattr(controller, "policy", None)
    return None if policy is None else policy.digest


def identity(job: Job) -> dict:
    """The settings that determine a dataset's content (``dataset.json``); ``policy_digest``
    only for a policy."""
    digest = policy_digest(job.controller)
    return dict(
        format=shards.FORMAT,
        sources=list(job.layout.sources),
        per_object=job.layout.per_object,
        seed=job.seed,
        shard_size=job.layout.shard_size,
        shards_per_batch=job.layout.shards_per_batch,
        pieces=job.pieces,
        hand=job.hand.name,
        controller=job.controller.describe(),
        **({"policy_digest": digest} if digest else {}),
        env_config=env_record(job.cfg),
        **_scene_identity(job),
        **({"backend": job.backend} if job.backend != "mjx" else {}),  # datasets made before
        n_steps=job.n_steps,
        n_sequences=job.layout.n_sequences,
        n_shards=job.layout.n_shards,
        fields=dict(
            index=list(shards.index_fields(job.attempts)), frames=list(shards.FRAME_FIELDS)
        ),
        # only above 1: the datasets made before attempts keep their identity
        **({"attempts": job.attempts} if job.attempts > 1 else {}),
    )


def scene_config(job: Job) -> SceneConfig:
    """The scene settings of ``job``'s worlds (``n_pieces``: its piece slots)."""
    return dataclasses.replace(job.scene or job.controller.scene_config(), n_pieces=job.pieces)


def _scene_identity(job: Job) -> dict:
    """``{"scene": ...}`` where ``job`` overrides its controller's scene settings, else empty
    (so the datasets made before scene overrides keep their identity)."""
    if job.scene is None or scene_record(job.scene) == scene_record(job.controller.scene_config()):
        return {}
    return {"scene": scene_record(job.scene)}


def check_identity(out: pathlib.Path, ident: dict) -> None:
    """Write ``dataset.json``, or check that the existing one has the same identity.

    A dataset's ``policy_digest`` names the parameters that made its shards. The migration
    rule for one begun before the digest was recorded (same settings, no digest): it is
    adopted as the given policy's, with a note, and ``dataset.json`` is rewritten with the
    digest, so later reruns check it. A digest other than the given policy's is refused: the
    policy changed under the same path and step (retrained or replaced in place), and mixing
    its sequences with the old ones would make one dataset of two policies.

    Raises:
      GraspXLError: the folder holds a dataset made with other settings or parameters.
    """
    path = out / shards.DATASET
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise GraspXLError(f"{path} is not valid JSON ({e}); remove it or pick --out") from None
        if isinstance(old.get("env_config"), dict):  # through the reader: older layouts
            with contextlib.suppress(GraspXLError):  # one it cannot read differs
                old["env_config"] = env_record(read_env_config(old["env_config"]))
        keys = (set(old) | set(ident)) - {"policy_digest"}
        differ = sorted(k for k in keys if old.get(k) != ident.get(k))
        if differ:
            raise GraspXLError(
                f"{out} holds a dataset made with other settings ({', '.join(differ)} differ); "
                "rerun the same command to resume it, or pick another --out"
            )
        was, now = old.get("policy_digest"), ident.get("policy_digest")
        if was == now:
            return
        if was is None:
            print(
                f"note: {out} was begun before datasets recorded their policy's digest; "
                f"adopted as the results of the policy now given ({now[:12]})",
                file=sys.stderr,
            )
            shards.write_json(path, ident)
            return
        raise GraspXLError(
            f"{out} holds a dataset made by other parameters (digest {was[:12]}; the policy now "
            f"given has {str(now)[:12]}): the policy changed since. Give the policy that made "
            "it, or pick another --out"
        )
    if shards.finished_shards(out):
        raise GraspXLError(f"{out} has shards but no {shards.DATASET}; pick another --out")
    shards.write_json(path, ident)


def _shard_arrays(
    inputs: BatchInputs, rows: np.ndarray, frames: dict, final: dict, objective, used=None
) -> dict[str, np.ndarray]:
    """One shard's arrays from the batch's results; ``rows`` index the batch's real worlds;
    ``used``: each real world's kept attempt (`retry_batch`), None without attempts."""
    out = dict(
        sequence=inputs.sequence[rows],
        source_index=inputs.source_index[rows],
        trial=inputs.trial[rows],
        object_id=inputs.object_id[rows],
        heading=objective.heading[rows].astype(np.float32),
        roll=objective.roll[rows].astype(np.float32),
        midpoint=objective.midpoint[rows].astype(np.float32),
    )
    for k in shards.INDEX_FIELDS[7:]:
        v = final[k][rows]
        out[k] = v if v.dtype == bool else v.astype(np.float32)
    for k in shards.FRAME_FIELDS:
        v = np.swapaxes(frames[k][:, rows], 0, 1)  # (n, F, ...)
        out[k] = v.astype(np.uint8) if k.startswith("contact") else v.astype(np.float32)
    if used is not None:
        out[shards.ATTEMPT_FIELD] = used[rows].astype(np.int32)
    return out


def _action_size(scene, cfg) -> int:
    """The env's action size: the actuators, then a grasp plan's values where it has one."""
    fingers = len(scene.index.fingertip_site_ids)
    return int(scene.mj_model.nu) + (plan_size(fingers) if cfg.plan.enabled else 0)


def _empty_arrays(scene, n_frames: int, action_size: int) -> dict[str, np.ndarray]:
    """Zero-length shard arrays of the right trailing shapes (a shard without sequences);
    ``action_size``: the env's (the actuators, and a grasp plan's values after them)."""
    m, n_links = scene.mj_model, len(scene.index.link_body_ids)
    tail = dict(
        qpos=(m.nq,),
        ctrl=(m.nu,),
        action=(action_size,),
        wrist_pos=(3,),
        wrist_quat=(4,),
        object_pos=(3,),
        object_quat=(4,),
        contact_graspable=(n_links,),
        contact_non_graspable=(n_links,),
    )
    out = {k: np.zeros((0, n_frames, *tail[k]), np.float32) for k in shards.FRAME_FIELDS}
    for k in ("contact_graspable", "contact_non_graspable"):
        out[k] = out[k].astype(np.uint8)
    out.update(
        sequence=np.zeros(0, np.int64),
        source_index=np.zeros(0, np.int32),
        trial=np.zeros(0, np.int32),
        object_id=np.zeros(0, "<U1"),
        heading=np.zeros((0, 3), np.float32),
        roll=np.zeros(0, np.float32),
        midpoint=np.zeros((0, 3), np.float32),
        success=np.zeros(0, bool),
        unstable=np.zeros(0, bool),
    )
    for k in shards.INDEX_FIELDS[10:]:
        out[k] = np.zeros(0, np.float32)
    return out


def _shard_failures(layout: ShardLayout, shard: int, failures: Sequence[dict]) -> list[dict]:
    """The failed objects whose sequences shard ``shard`` would hold."""
    seq = layout.shard_sequences(shard)
    k = layout.per_object
    return [
        f
        for f in failures
        if f["source_index"] * k < seq.stop and (f["source_index"] + 1) * k > seq.start
    ]


def generate(
    job: Job,
    *,
    object_config: ObjectConfig | None = None,
    cache_dir=None,
    jobs: int = 1,
    ray_address: str | None = None,
    process: int = 0,
    n_processes: int = 1,
    barrier=None,
    progress: bool = True,
) -> dict:
    """Make (or finish) the dataset of ``job`` in ``job.out``.

    Args:
      job: what to generate.
      object_config: the objects pipeline's settings (default: the pipeline's defaults).
      cache_dir: the objects cache; jobs: local worker processes (or local Ray CPUs).
      ray_address: None (no Ray), ``"local"`` or a cluster address.
      process, n_processes: this process's part (batches ``b % n_processes == process``).
      barrier: ``() -> None`` that returns when every process is done (None: one process).
      progress: show a progress bar.

    Returns:
      The summary (also ``summary.json`` when this process merges).

    Raises:
      GraspXLError: a folder with another dataset; errors of the hand or the policy.
    """
    out, layout = job.out, job.layout
    out.mkdir(parents=True, exist_ok=True)
    check_identity(out, identity(job))
    done = shards.finished_shards(out)
    mine = [
        b
        for b in layout.process_batches(process, n_processes)
        if any(j not in done for j in layout.batch_shards(b))
    ]
    todo = sum(
        len(layout.shard_sequences(j))
        for b in mine
        for j in layout.batch_shards(b)
        if j not in done
    )
    start = time.perf_counter()
    stats = dict(shards_written=0, sequences_written=0, batches=0, device_seconds=0.0)
    mesh = world_mesh()
    if mine:
        scene = world_scene(job.hand, scene_config(job))  # a policy's physics
        n_worlds = padded_worlds(layout.batch_size, mesh.size)
        sampler = make_sampler(job.cfg, hand_extent(scene))
        programs = Programs(job.controller.make, job.n_steps, mesh)
        object_config = object_config or ObjectConfig()

        def prepare(sources):
            return run_prepare(
                sources, object_config, cache_dir=cache_dir, jobs=jobs, ray_address=ray_address
            )

        models = Layout.of_scene(scene)  # the batches' one model layout

        def build(b, results):
            inputs = build_batch(
                layout,
                b,
                results,
                scene,
                job.cfg,
                sampler,
                job.seed,
                n_worlds,
                backend=job.backend,
                threads=job.threads,
            )
            if inputs.env is None:
                return inputs
            return dataclasses.replace(inputs, env=models.apply(inputs.env))

        producer = Producer(layout, mine, prepare, build)
        bar = tqdm(total=todo, unit="seq", desc="generate", disable=not progress, smoothing=0.1)
        pause = float(os.environ.get(PAUSE_ENV, "0") or 0)
        for inputs in producer:
            stats["batches"] += 1
            _write_batch(job, inputs, done, programs, scene, stats, bar, pause)
            elapsed = max(time.perf_counter() - start, 1e-9)
            bar.set_postfix(
                objects_s=f"{producer.objects_done / elapsed:.2f}",
                failed=stats.get("failed_objects", 0),
            )
        bar.close()
        stats["objects_prepared"] = producer.objects_done
    stats["seconds"] = round(time.perf_counter() - start, 3)
    if barrier is not None:
        barrier()
    summary = dict(
        process=process,
        n_processes=n_processes,
        devices=mesh.size,
        programs_compiled=len(programs) if mine else 0,
        **stats,
        sequences_per_s=stats["sequences_written"] / max(stats["seconds"], 1e-9),
    )
    if process == 0:
        shards.remove_stale_tmp(out)
        summary["dataset"] = shards.merge(out, layout.n_shards, layout.sources)
        shards.write_json(out / shards.SUMMARY, summary)
    return summary


def _succeeded(frames: dict, n: int) -> np.ndarray:
    """``(n,)`` bool: the first ``n`` worlds' success as the dataset records it
    (`metrics.final_metrics`: at the last step, and never unstable)."""
    return metrics.final_metrics({k: frames[k][1:, :n] for k in metrics.STEP_KEYS})["success"]


def retry_batch(job: Job, inputs: BatchInputs, program, frames: dict, stats: dict) -> np.ndarray:
    """Rerun the batch's failed sequences up to ``job.attempts`` episodes each and put each
    one's first successful attempt into ``frames`` (`Program.run`'s, ``(T + 1, N, ...)``) in
    place; returns ``(n,)`` int, each real world's kept attempt (0: the first).

    Attempt a >= 1 draws every world's plan with `retry_keys` (the sequence's object id and
    trial, and a), as ``evaluate --attempts`` does, so a sequence's attempts never depend on
    which others failed beside it or on the batch it is in; the whole batch is rerun (its
    shape is fixed) and only the failed sequences that now succeed take its frames. Counts
    the episodes and the successes per attempt in ``stats["attempts"]``."""
    n = len(inputs.sequence)
    n_worlds = int(np.asarray(inputs.keys).shape[0])
    tally = stats.setdefault(
        "attempts", dict(max=job.attempts, episodes=0, succeeded_at=[0] * job.attempts)
    )
    tally["episodes"] += n
    won = _succeeded(frames, n)
    pad = np.where(np.arange(n_worlds) < n, np.arange(n_worlds), 0)  # padding: world 0's
    ids, trials = [str(i) for i in inputs.object_id[pad]], [int(t) for t in inputs.trial[pad]]

    def rerun(attempt):
        explore = retry_keys(job.seed, ids, trials, attempt)
        return program.run(inputs.env, inputs.keys, inputs.objective, explore)

    def count(attempt, lost):
        tally["episodes"] += int(lost.sum())

    used = keep_first_successes(
        frames, won, job.attempts, rerun, lambda f: _succeeded(f, n), before=count
    )
    tally["succeeded_at"][0] += int(won.sum())
    for attempt in range(1, job.attempts):
        tally["succeeded_at"][attempt] += int((used == attempt).sum())
    return used


def _write_batch(job, inputs: BatchInputs, done, programs, scene, stats, bar, pause):
    """Roll out one batch (unless it has no usable object) and write its missing shards."""
    layout = job.layout
    stats["failed_objects"] = stats.get("failed_objects", 0) + len(inputs.failures)
    n = len(inputs.sequence)
    used = None
    if n:
        t0 = time.perf_counter()
        program = programs.get(inputs.env)
        frames = program.run(inputs.env, inputs.keys, inputs.objective)
        if job.attempts > 1:
            used = retry_batch(job, inputs, program, frames, stats)
        stats["device_seconds"] += time.perf_counter() - t0
        steps = {k: frames[k][1:, :n] for k in metrics.STEP_KEYS}
        final = metrics.final_metrics(steps)
        objective = type(inputs.objective)(*(np.asarray(x)[:n] for x in inputs.objective))
    for j in layout.batch_shards(inputs.batch):
        seq = layout.shard_sequences(j)
        if j in done:
            continue
        rows = np.flatnonzero((inputs.sequence >= seq.start) & (inputs.sequence < seq.stop))
        if n:
            arrays = _shard_arrays(inputs, rows, frames, final, objective, used)
        else:
            arrays = _empty_arrays(scene, job.n_steps + 1, _action_size(scene, job.cfg))
            if job.attempts > 1:
                arrays[shards.ATTEMPT_FIELD] = np.zeros(0, np.int32)
        meta = dict(
            sequences=[seq.start, seq.stop],
            n=len(rows),
            failures=_shard_failures(layout, j, inputs.failures),
        )
        shards.write_shard(job.out, j, arrays, meta)
        stats["shards_written"] += 1
        stats["sequences_written"] += len(rows)
        bar.update(len(seq))
        if pause:
            time.sleep(pause)


def print_summary(summary: dict, file=None) -> None:
    """The end-of-run lines (to stdout by default)."""
    file = sys.stdout if file is None else file
    s = summary
    print(
        f"process {s['process']}/{s['n_processes']}: {s['sequences_written']} sequences in "
        f"{s['shards_written']} shards, {s['batches']} batches, {s['seconds']:.1f} s "
        f"({s['sequences_per_s']:.1f} seq/s, device {s['device_seconds']:.1f} s, "
        f"{s['devices']} devices, {s['programs_compiled']} programs)",
        file=file,
    )
    d = s.get("dataset")
    if d:
        rate = "n/a" if d["success_rate"] is None else f"{100 * d['success_rate']:.1f} %"
        print(
            f"dataset: {d['n_sequences']} sequences, {d['shards_done']}/{d['n_shards']} shards, "
            f"success {rate}, {d['n_failed_objects']} failed objects"
            + (f", MISSING shards {d['missing_shards'][:10]}" if d["missing_shards"] else ""),
            file=file,
        )
