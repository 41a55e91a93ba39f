"""The curriculum: chunks of ``brax.training.agents.ppo.train``, one checkpoint each.

`train` runs (or, with ``resume=True``, continues) every chunk of `plan_chunks`: phase `fixed`
with goal-heavy weights, then phase `free` with grasp-heavy weights. Each chunk is one
``ppo.train`` call that starts from the previous chunk's params (``restore_params``: the
observation normaliser, policy and value); the optimizer state (Adam moments, the adaptive
learning rate) is not carried over, since Brax does not save it.
"""

from __future__ import annotations

import contextlib
import gc
import json
import pathlib
import sys
import time
from collections.abc import Sequence

import jax
import numpy as np
from brax.training.agents.ppo import train as ppo

from graspxl_jax.config import env_config, read_config, scene_config
from graspxl_jax.env import build_worlds
from graspxl_jax.env.plan_env import training_env
from graspxl_jax.env.worlds import fitted_scene_config, refused_objects, world_scene
from graspxl_jax.errors import CheckpointError, GraspXLError
from graspxl_jax.hands import HandSpec, hand_id, resolve_hand
from graspxl_jax.objects import ObjectAsset, ObjectConfig, expand_sources, run_prepare, source_terms
from graspxl_jax.physics import resolve_backend
from graspxl_jax.provenance import machine_record
from graspxl_jax.train import checkpoint as ckpt
from graspxl_jax.train.compat import ensure_device_put_replicated
from graspxl_jax.train.config import Chunk, chunk_assignment, evaluates, plan_chunks
from graspxl_jax.train.log import RunLogger
from graspxl_jax.train.wrappers import wrap_for_training

# One seed of each procedural family of the train split.
DEFAULT_OBJECTS = tuple(
    f"procedural:{f}-0000" for f in ("mug", "bottle", "wine_glass", "hammer", "knife", "scissors")
)


def load_objects(
    sources: Sequence[str],
    cache_dir: str | pathlib.Path | None = None,
    scales: Sequence[float] = (1.0,),
) -> list[tuple[str, ObjectAsset]]:
    """Prepare (or fetch from the cache) the objects named by ``sources``, in contained
    workers (`graspxl_jax.objects.run_prepare`), each at every size of ``scales``.

    An object that fails (a bad mesh, a coacd crash) or is filtered is left out with a line
    on stderr; the run trains on the others (its identity lists those).

    Args:
      sources: list files (e.g. under ``objects/``), procedural names or mesh paths.
      cache_dir: the objects cache (default: the objects pipeline's).
      scales: factors on each source's size (the run config's ``objects.scale_variants``); 1.0
        is the source as it is (``ObjectConfig()``), another factor ``f`` a pipeline run of
        its own (``ObjectConfig(scale="f")``: other collision pieces, checked by the size
        filter again), listed as ``<source>@f``.

    Returns:
      ``(source, asset)`` pairs, in `expand_sources` order, each source's sizes together.

    Raises:
      GraspXLError: no source gives a usable object, or a scale that is not > 0.
    """
    if not scales or any(not s > 0 for s in scales):
        raise GraspXLError(f"objects.scale_variants must be factors > 0, got {tuple(scales)}")
    expanded = expand_sources(list(sources))
    results = {
        s: dict(run_prepare(expanded, _sized(s), cache_dir=cache_dir))
        for s in dict.fromkeys(scales)
    }
    out = []
    for i, source in enumerate(expanded):
        for s, found in results.items():
            r, name = found[i], source if s == 1.0 else f"{source}@{s:g}"
            if r.asset is None:
                line = r.line
                print(f"skipped {name}: {line['status']} ({line['reason']})", file=sys.stderr)
            else:
                out.append((name, r.asset))
    if not out:
        raise GraspXLError(f"no usable objects in {list(sources)}")
    return out


def buildable_objects(
    spec: HandSpec, cfg, objects: Sequence[tuple[str, ObjectAsset]], progress: bool = False
) -> tuple[list[tuple[str, ObjectAsset]], list[dict]]:
    """``(kept, refused)``: the objects whose scene MuJoCo builds with the run config's scene
    settings (`graspxl_jax.env.worlds.refused_objects`), and a record per one it refuses
    (``source``, ``status`` "scene", ``reason``), each also said on stderr. Checked before the
    run's identity, which lists the kept ones: the same objects resume the same run.

    Raises:
      GraspXLError: no object's scene builds.
    """
    keep, refused = refused_objects(spec, scene_config(cfg), objects, progress)
    kept = [objects[i] for i in keep]
    if not kept:
        raise GraspXLError(f"no training object's scene builds: {refused[0]['reason']}")
    return kept, refused


def source_of_objects(names: Sequence[str], scales: Sequence[float]) -> list[str]:
    """The sources `load_objects` lists as ``names`` at ``scales``: each ``<source>@f`` of a
    size variant back to its ``<source>``, each source once, in order (what a resumed run
    passes to `load_objects` again)."""
    suffixes = tuple(f"@{s:g}" for s in scales if s != 1.0)
    out = []
    for name in names:
        base = next((name.removesuffix(x) for x in suffixes if name.endswith(x)), name)
        if base not in out:
            out.append(base)
    return out


def _sized(scale: float) -> ObjectConfig:
    """The pipeline settings of a training object at ``scale`` times its source size."""
    return ObjectConfig() if scale == 1.0 else ObjectConfig(scale=f"{scale:g}")


def _jsonable(x):
    return json.loads(json.dumps(x))


def _diff(a, b, prefix="") -> list[str]:
    """Dotted keys where two JSON trees differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = sorted(set(a) | set(b))
        return [d for k in keys for d in _diff(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [f"{prefix[:-1]}: {a!r} (checkpoint) vs {b!r} (now)"]


# Config keys that do not change what a run trains (a resumed run may change them).
_NOT_IDENTITY = (("curriculum", "eval_every"),)


def _identity_config(cfg) -> dict:
    config = _jsonable(cfg.to_dict())
    for section, key in _NOT_IDENTITY:
        config.get(section, {}).pop(key, None)
    return config


def run_identity(
    cfg,
    spec: HandSpec,
    objects: Sequence[tuple[str, ObjectAsset]],
    plan_policy: ckpt.Stored | None = None,
) -> dict:
    """What a checkpoint must match to be resumed: format, hand, objects and config (less
    `_NOT_IDENTITY`); a closed-loop run's also its plan policy's (`closed_loop_base`)
    parameter digest."""
    config = _identity_config(cfg)
    extra = {}
    if plan_policy is not None:
        extra["plan_policy_digest"] = ckpt.params_digest(plan_policy.params)
    return _jsonable(
        dict(
            format=ckpt.FORMAT,
            hand=cfg.hand,
            hand_id=hand_id(spec),
            objects=[dict(source=s, id=a.id, name=a.name) for s, a in objects],
            config=config,
            **extra,
        )
    )


# The env settings a closed-loop run must share with its plan policy's run.
_PLAN_SHARED = ("plan", "episode", "guidance", "action", "objective", "success")


def closed_loop_base(cfg) -> tuple[ckpt.Stored | None, object]:
    """``(plan policy, choose)`` of a closed-loop run (``cfg.closed_loop.plan_policy``; its
    checkpoint as stored and its deterministic plans, ``(N, O)`` plan observations to ``(N, P)``
    plans), or ``(None, None)``.

    Raises:
      CheckpointError: the path is not a grasp-plan policy, or its env's plan, episode,
        guidance, action, objective or success settings or its physics are not the run's.
      HandError: it is another hand's.
    """
    path = cfg.closed_loop.plan_policy
    if not path:
        return None, None
    base = ckpt.read_checkpoint(path, cfg.hand)
    plan_cfg = base.config
    if not plan_cfg.env.plan.enabled or plan_cfg.closed_loop.plan_policy:
        raise CheckpointError(f"closed_loop.plan_policy {path} is not a grasp-plan policy")
    diffs = [
        d
        for group in _PLAN_SHARED
        for d in _diff(plan_cfg.env[group].to_dict(), cfg.env[group].to_dict(), f"env.{group}.")
    ]
    diffs += _diff(plan_cfg.scene.to_dict(), cfg.scene.to_dict(), "scene.")
    if diffs:
        raise CheckpointError(
            f"closed_loop.plan_policy {path}: its run's settings differ from this run's: "
            + "; ".join(diffs[:8])
        )
    return base, ckpt.deterministic_actor(base)


def _completed(run_dir: pathlib.Path, listed: list[str], chunks: list[Chunk]) -> int:
    """Number of leading chunks with a complete checkpoint; checks none was lost."""
    done = 0
    for chunk in chunks:
        path = ckpt.chunk_dir(run_dir, chunk.end)
        if not path.exists():
            break
        m = ckpt.check_chunk(path)
        if m.get("chunk") != chunk.index or m.get("phase") != chunk.phase:
            raise CheckpointError(f"checkpoint {path} is not chunk {chunk.index} of this plan")
        done += 1
    lost = [
        name
        for name in listed
        if name not in {ckpt.chunk_dir(run_dir, c.end).name for c in chunks[:done]}
    ]
    if lost:
        raise CheckpointError(f"run {run_dir}: checkpoints {lost} are listed but missing")
    return done


def resume_diffs(stored: dict | None, identity: dict) -> list[str]:
    """Where a run's stored identity and the current one differ (empty: resumable).

    The stored config is read back through `graspxl_jax.config.read_config` first (its
    migrations), so a key this version added since the run was made counts at its default
    instead of as a difference (which is why a new key's default must keep the old behaviour,
    `graspxl_jax.config.stored`).

    Raises:
      CheckpointError: the stored config has keys this version does not know.
    """
    stored = dict(stored or {})
    if isinstance(stored.get("config"), dict) and stored["config"].get("hand"):
        stored["config"] = _identity_config(read_config(stored["config"]))
    return _diff(stored, identity)


# Seconds a chunk of a phase this process has not trained yet may spend compiling it (a new
# env program: ~4 minutes cold on an H100, the seventh session; nothing with the cache warm).
COMPILE_S = 300.0

# jax.monitoring events whose durations `CompileClock` sums: lowering to MLIR and XLA's compile
# (or its persistent-cache lookup). Not the jaxpr trace events, which nest.
COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)


class CompileClock:
    """Seconds this process spends lowering and compiling while the clock is open.

    >>> with CompileClock() as clock:   # doctest: +SKIP
    ...     train_chunk()
    >>> clock.seconds                    # doctest: +SKIP
    """

    def __init__(self):
        self.seconds = 0.0

    def _listen(self, event: str, duration_secs: float, **_) -> None:
        if event in COMPILE_EVENTS:
            self.seconds += duration_secs

    def __enter__(self) -> CompileClock:
        jax.monitoring.register_event_duration_secs_listener(self._listen)
        return self

    def __exit__(self, *exc) -> None:
        jax.monitoring.unregister_event_duration_listener(self._listen)


def out_of_time(
    elapsed: float, chunk_s: Sequence[float], max_seconds: float | None, compiles: bool = False
) -> bool:
    """Whether the next chunk could end past the budget.

    The next chunk is taken to last as long as the slowest chunk this process trained, less
    what that chunk spent compiling (`CompileClock`), plus `COMPILE_S` when it ``compiles`` (its
    phase is new to this process: the switch to phase `free` compiles another env). So a cold
    first chunk (~4 minutes of compile on an H100, then ~1.5 minutes of training) does not
    stop the next one from fitting into the minutes left.

    Args:
      elapsed: seconds since the process started training; chunk_s: the durations of the
        chunks this process trained, their compile time taken out (none before the first,
        which therefore always runs); max_seconds: the budget, or None for none.
    """
    if max_seconds is None or not chunk_s:
        return False
    return elapsed + max(chunk_s) + (COMPILE_S if compiles else 0.0) > max_seconds


def _ppo_kwargs(cfg) -> dict:
    p = cfg.ppo.to_dict()
    deterministic = p.pop("deterministic_eval")
    return dict(
        p,
        num_eval_envs=cfg.ppo.num_envs,  # the eval env is the same WorldBatch
        deterministic_eval=deterministic,
        network_factory=ckpt.network_factory(cfg.network),
        wrap_env_fn=wrap_for_training,
        num_evals=1,
        log_training_metrics=cfg.log_every_steps > 0,
        training_metrics_steps=cfg.log_every_steps or None,
    )


def train(
    cfg,
    objects: Sequence[tuple[str, ObjectAsset]],
    run_dir: str | pathlib.Path,
    *,
    resume: bool = False,
    progress: bool = True,
    max_seconds: float | None = None,
    backend: str = "auto",
    threads: int | None = None,
) -> dict:
    """Run the curriculum into ``run_dir``, or continue it there.

    Args:
      cfg: the run config (`graspxl_jax.config.train_config` with overrides).
      objects: ``(source, asset)`` pairs, e.g. from `load_objects`; those whose scene MuJoCo
        refuses are left out (`buildable_objects`; the manifest's ``refused_objects``).
      run_dir: the run directory (created).
      resume: continue from the latest complete checkpoint; the run's hand, objects and config
        must be those given.
      progress: show the progress bar.
      max_seconds: wall-time budget: no chunk is started that would, at the pace of the
        chunks before it (`out_of_time`), end past it (the run stops between chunks,
        resumable; the first chunk always runs).
      backend: the physics (`graspxl_jax.physics.BACKENDS`; auto: mjx on a GPU, else native).
        Not part of the run's identity: a run resumes on either; each chunk records its own.
      threads: native backend's threads (None: the usable cores).

    Returns:
      The run manifest (also ``run_dir/manifest.json``); ``steps_done < total_steps`` when
      the time budget stopped it.

    Raises:
      CheckpointError: resuming a missing, corrupt or mismatched run, or starting over one.
      GraspXLError: no object's scene builds.
    """
    ensure_device_put_replicated()
    backend = resolve_backend(backend)
    run_dir = pathlib.Path(run_dir).absolute()  # orbax wants absolute paths
    spec = resolve_hand(cfg.hand)
    chunks = plan_chunks(cfg)
    # An object MuJoCo refuses is left out here, not when its chunk builds its worlds.
    objects, refused = buildable_objects(spec, cfg, objects, progress and len(objects) > 200)
    plan_policy, choose = closed_loop_base(cfg)  # read once: the identity and the worlds'
    identity = run_identity(cfg, spec, objects, plan_policy)
    manifest_path = run_dir / ckpt.RUN_MANIFEST
    if resume:
        manifest = ckpt.read_json(manifest_path)
        diffs = resume_diffs(manifest.get("identity"), identity)
        if diffs:
            raise CheckpointError(f"run {run_dir} does not match: " + "; ".join(diffs[:8]))
        done = _completed(run_dir, manifest.get("checkpoints", []), chunks)
    else:
        if manifest_path.exists():
            raise CheckpointError(f"{run_dir} already holds a run; resume it with --resume")
        run_dir.mkdir(parents=True, exist_ok=True)
        done = 0
    manifest = dict(
        identity=identity,
        total_steps=chunks[-1].end,
        chunk_steps=chunks[0].steps,
        phases={ph: sum(c.steps for c in chunks if c.phase == ph) for ph in ("fixed", "free")},
        checkpoints=[ckpt.chunk_dir(run_dir, c.end).name for c in chunks[:done]],
        steps_done=chunks[done - 1].end if done else 0,
        versions=ckpt.versions(),
        terms=source_terms([s for s, _ in objects]),  # what the policy inherits beyond Apache-2.0
    )
    if refused:
        manifest["refused_objects"] = refused
    for note in manifest["terms"]:
        print(f"note: this run trains on {note}; its policy inherits those terms", file=sys.stderr)
    ckpt.write_json_atomic(manifest_path, manifest)
    if done == len(chunks):
        return manifest

    assets = [a for _, a in objects]
    env, env_phase, env_assignment, params = None, None, None, None
    logger = RunLogger(run_dir, chunks[-1].end, manifest["steps_done"], progress)
    start, chunk_s = time.monotonic(), []
    with CompileClock() as clock, contextlib.closing(logger):
        for chunk in chunks[done:]:
            elapsed = time.monotonic() - start
            # A phase other than the built env's compiles a new env (phases only go forward).
            if out_of_time(elapsed, chunk_s, max_seconds, chunk.phase != env_phase):
                logger.note(f"time budget: stop after {elapsed:.0f} s, before chunk {chunk.index}")
                break
            chunk_start, compile_start = time.monotonic(), clock.seconds
            env_cfg = env_config(cfg, chunk.phase)
            assignment = chunk_assignment(
                len(assets), cfg.ppo.num_envs, cfg.seed, chunk.index, cfg.objects.per_chunk
            )
            if env_phase != chunk.phase or not np.array_equal(assignment, env_assignment):
                # The last chunk's worlds go first (LEAP's 64 objects are ~7 GB of models):
                # jax's caches hold the compiled programs that close over them.
                env = batch = None
                jax.clear_caches()
                gc.collect()
                # Only the chunk's objects are built (each is a compiled model), in the scene
                # fitted to all of the run's, so that every chunk has one model layout.
                used, local = np.unique(assignment, return_inverse=True)
                batch = build_worlds(
                    spec,
                    [assets[i] for i in used],
                    cfg.ppo.num_envs,
                    env_cfg,
                    scene=world_scene(spec, fitted_scene_config(scene_config(cfg), assets)),
                    assignment=local,
                    backend=backend,
                    threads=threads,
                )
                # a grasp plan's: one episode per step; a closed loop's: its residual's start
                env = training_env(batch, choose, cfg.closed_loop.residual_from)
                env_phase, env_assignment = chunk.phase, assignment
            if params is None and chunk.index > 0:
                template = ckpt.params_template(cfg.network, env.observation_size, env.action_size)
                params = ckpt.load_params(ckpt.chunk_dir(run_dir, chunk.start), template)
            context = dict(
                chunk=chunk.index,
                phase=chunk.phase,
                chunk_steps=chunk.steps,
                episode_length=env.episode_length,  # env steps of an episode (the plot's axis)
            )
            tmp = ckpt.clear_tmp(run_dir)
            _, params, metrics = ppo.train(
                environment=env,
                num_timesteps=chunk.steps,
                episode_length=env.episode_length,
                seed=cfg.seed + chunk.index,
                restore_params=params,
                save_checkpoint_path=str(tmp),
                progress_fn=lambda step, m, c=chunk, x=context: logger.log(c.start + step, m, **x),
                run_evals=evaluates(chunks, chunk, cfg.curriculum.eval_every),
                **_ppo_kwargs(cfg),
            )
            chunk_manifest = dict(
                identity=identity,
                chunk=chunk.index,
                phase=chunk.phase,
                steps_done=chunk.end,
                phase_steps_done=sum(
                    c.steps for c in chunks[: chunk.index + 1] if c.phase == chunk.phase
                ),
                total_steps=chunks[-1].end,
                restored_from=ckpt.chunk_dir(run_dir, chunk.start).name if chunk.index else None,
                observation_size=int(env.observation_size),
                action_size=int(env.action_size),
                metrics={k: float(v) for k, v in metrics.items()},
                versions=manifest["versions"],
                # Wall time of this chunk (its compile included), the part of it spent
                # compiling, and where it ran: what docs/training.md's device minutes sum.
                seconds=round(time.monotonic() - chunk_start, 1),
                compile_seconds=round(clock.seconds - compile_start, 1),
                backend=backend,
                threads=getattr(env.unwrapped.physics, "threads", None),
                machine=machine_record(),
            )
            plan_dir = plan_policy.path if plan_policy is not None else None
            path = ckpt.commit_chunk(run_dir, tmp, chunk.end, chunk_manifest, plan_dir)
            manifest["checkpoints"].append(path.name)
            manifest["steps_done"] = chunk.end
            ckpt.write_json_atomic(manifest_path, manifest)
            # Compiles on other threads could sum past the wall time: keep a quarter at least.
            seconds = time.monotonic() - chunk_start
            chunk_s.append(max(seconds - (clock.seconds - compile_start), 0.25 * seconds))
    return manifest
