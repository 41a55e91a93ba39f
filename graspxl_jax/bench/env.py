"""Env throughput: control and physics steps per second for a batch of mixed objects.

``python -m graspxl_jax.bench env --hand mano --objects 16 --batch 1024 --json``
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp

from graspxl_jax.bench.options import SyntheticBatchOptions, TimingLockOption, refuse_scene
from graspxl_jax.cli import BackendOptions, fail, set_option
from graspxl_jax.config import apply_overrides, env_config, scene_config, train_config
from graspxl_jax.env import build_worlds, default_config, world_scene
from graspxl_jax.env.worlds import DEFAULT_BACKEND
from graspxl_jax.errors import GraspXLError
from graspxl_jax.hands import hand_spec
from graspxl_jax.objects.synthetic import synthetic_assets
from graspxl_jax.options import frozen, option
from graspxl_jax.provenance import machine_record


def bench_config(hand: str, overrides: Sequence[str] = (), phase: str = "fixed"):
    """The benchmarks' run config: ``hand``'s (`graspxl_jax.config.train_config`) with the
    env's own defaults (`graspxl_jax.env.default_config`: no lift) and the ``--set``
    ``overrides`` a command that does not train takes (``env.*``, ``scene.*``,
    ``reward.<phase>.*``; e.g. ``scene.max_contact_points=32 scene.cone=elliptic``).

    Raises:
      GraspXLError: a bad override.
    """
    cfg = train_config(hand)
    cfg.env.episode.lift_steps = default_config().episode.lift_steps
    return apply_overrides(cfg, overrides, phase=phase)


def check_bench_overrides(
    hand: str, overrides: Sequence[str], n_pieces: int, phase: str = "fixed"
) -> None:
    """Check the benchmarks' ``--set`` before any work: the keys, their types, and the scene
    settings `SceneConfig` takes.

    Raises:
      GraspXLError: a bad override (SceneError: a scene value `SceneConfig` rejects).
    """
    scene_config(bench_config(hand, overrides, phase), n_pieces)


def bench_env(
    hand: str,
    n_objects: int,
    batch: int,
    n_pieces: int,
    overrides: Sequence[str] = (),
    backend: str = DEFAULT_BACKEND,
    threads: int | None = None,
    phase: str = "fixed",
):
    """The benchmarks' `WorldBatch`: ``batch`` worlds of ``hand`` over K = ``n_objects``
    `synthetic_assets` of up to P = ``n_pieces`` pieces, ``phase`` defaults with the ``--set``
    ``overrides`` (`bench_config`), on ``backend`` (``threads``: the native backend's)."""
    info = hand_spec(hand)
    cfg = bench_config(hand, overrides, phase)
    scene = world_scene(info, scene_config(cfg, n_pieces))  # P slots, whatever the assets
    assets = synthetic_assets(n_objects, n_pieces)
    return build_worlds(
        info, assets, batch, env_config(cfg, phase), scene=scene, backend=backend, threads=threads
    )


def random_rollout(env, steps: int):
    """``rollout(state, key) -> (state, (steps,) mean rewards)``: ``steps`` env steps with
    uniform random actions in [-1, 1], one ``lax.scan`` (jit it)."""

    def rollout(state, key):
        def body(s, k):
            a = jax.random.uniform(k, (env.n_worlds, env.action_size), minval=-1.0, maxval=1.0)
            s = env.step(s, a)
            return s, s.reward.mean()

        return jax.lax.scan(body, state, jax.random.split(key, steps))

    return rollout


def run(
    hand: str,
    n_objects: int,
    batch: int,
    steps: int,
    n_pieces: int,
    repeats: int,
    profile: bool = False,
    timing_lock: str | None = None,
    overrides: Sequence[str] = (),
    backend: str = DEFAULT_BACKEND,
    threads: int | None = None,
    phase: str = "fixed",
) -> dict:
    """Build, compile and time ``steps`` control steps of a ``batch``-world env.

    ``timing_lock``: a file path; the timed part holds an exclusive lock on it, so several
    benchmark processes can compile side by side on one machine and still time one at a time.
    ``overrides``: the ``--set`` items (`bench_config`: ``scene.iterations=8``, ...).
    ``backend``, ``threads``: the physics (`graspxl_jax.physics.BACKENDS`); ``phase``: the
    env's (`fixed` holds the object: the native backend then calls rollout once per substep).
    """
    t0 = time.perf_counter()
    env = bench_env(hand, n_objects, batch, n_pieces, overrides, backend, threads, phase)
    physics = env.unwrapped.physics
    build_s = time.perf_counter() - t0
    reset = jax.jit(env.reset)
    roll = jax.jit(random_rollout(env, steps))
    t0 = time.perf_counter()
    state = reset(jax.random.PRNGKey(0))
    state, _ = roll(state, jax.random.PRNGKey(1))
    jax.block_until_ready(state.obs)
    compile_s = time.perf_counter() - t0
    with exclusive(timing_lock):
        times, inside = [], []
        for r in range(repeats):
            before = getattr(physics, "rollout_seconds", 0.0)
            t0 = time.perf_counter()
            state, rew = roll(state, jax.random.PRNGKey(2 + r))
            jax.block_until_ready(rew)
            times.append(time.perf_counter() - t0)
            inside.append(getattr(physics, "rollout_seconds", 0.0) - before)
    best = min(times)
    breakdown = {}
    if profile and physics.name == "native":
        # The same rollout calls the timed run made (its worlds, states, PD targets, threads).
        breakdown = dict(physics_only_s=round(inside[times.index(best)], 4))
        # MuJoCo's stage timers over one control step of every world from the final states.
        stages = physics.stage_seconds(env.world_handles(), state.pipeline_state)
        breakdown["stage_share"] = {
            k: round(v / stages["step"], 3) for k, v in stages.items() if k != "step"
        }
        breakdown["one_thread_physics_control_steps_per_s"] = round(batch / stages["step"], 1)
    elif profile:
        breakdown = _breakdown(env, state, steps, repeats, timing_lock)
    dev = jax.devices()[0]
    stats = dev.memory_stats() or {}
    substeps = env.unwrapped.n_substeps
    return dict(
        hand=hand,
        phase=phase,
        backend=physics.name,
        threads=getattr(physics, "threads", None),
        device=str(dev.device_kind),
        platform=dev.platform,
        batch=batch,
        objects=n_objects,
        pieces=n_pieces,
        steps=steps,
        build_s=round(build_s, 2),
        compile_s=round(compile_s, 2),
        seconds=round(best, 4),
        control_steps_per_s=round(batch * steps / best, 1),
        physics_steps_per_s=round(batch * steps * substeps / best, 1),
        peak_memory_gb=round(stats.get("peak_bytes_in_use", 0) / 2**30, 3),
        finite=bool(jnp.isfinite(state.obs).all()),
        unstable_frac=float(state.metrics["unstable"].mean()),
        xla_flags=os.environ.get("XLA_FLAGS", ""),
        matmul_precision=str(jax.config.jax_default_matmul_precision),
        set=list(overrides),
        nefc=int(state.pipeline_state._impl.efc_J.shape[-2]) if physics.name == "mjx" else None,
        machine=machine_record(),
        **breakdown,
    )


@contextlib.contextmanager
def exclusive(path: str | None):
    """Hold an exclusive ``flock`` on ``path`` (no-op for None)."""
    if path is None:
        yield
        return
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _timed(fn, *args, repeats: int, lock: str | None = None) -> float:
    out = fn(*args)
    jax.block_until_ready(out)
    best = float("inf")
    with exclusive(lock):
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(*args))
            best = min(best, time.perf_counter() - t0)
    return best


def _breakdown(env, state, steps: int, repeats: int, lock: str | None = None) -> dict:
    """Share of a control step spent in MJX physics and in collision detection alone.

    Times, on the same batch and states, ``steps`` x (substeps x ``mjx.step``) and ``steps`` x
    (kinematics + collision); the rest of the env step is features, reward and control.
    """
    from mujoco import mjx

    substeps = env.unwrapped.n_substeps
    index = jnp.asarray(env.object_index)

    def physics(d, index):
        def body(d, _):
            return jax.vmap(lambda i, d: mjx.step(env.world(i)[0], d))(index, d), None

        return jax.lax.scan(body, d, None, length=steps * substeps)[0].qpos

    def collision(d, index):
        def one(i, d):
            m = env.world(i)[0]
            return mjx.collision(m, mjx.kinematics(m, d))

        def body(d, _):
            c = jax.vmap(one)(index, d)
            return d.replace(qpos=d.qpos + 0.0 * c._impl.contact.dist.sum()), None

        return jax.lax.scan(body, d, None, length=steps * substeps)[0].qpos

    d = state.pipeline_state
    return dict(
        physics_only_s=round(_timed(jax.jit(physics), d, index, repeats=repeats, lock=lock), 4),
        collision_only_s=round(_timed(jax.jit(collision), d, index, repeats=repeats, lock=lock), 4),
    )


@frozen
class BenchEnvOptions(SyntheticBatchOptions, BackendOptions, TimingLockOption):
    """``python -m graspxl_jax.bench env``'s options."""

    PROG = "python -m graspxl_jax.bench env"
    batch: tuple[int, ...] = option((16,), help="worlds per batch (one timing each)")
    steps: int = option(20, help="control steps per timed rollout")
    repeats: int = option(3, help="timed runs")
    profile: bool = option(False, help="also time physics and collision alone")
    json: bool = option(False, help="one JSON object per batch")
    phase: str = option("fixed", choices=("fixed", "free"), help="env phase")
    set: tuple[str, ...] = set_option(
        "run config overrides, e.g. scene.max_contact_points=32 scene.cone=elliptic"
    )


def main(argv=None) -> int:
    args = BenchEnvOptions.parse(argv)
    try:
        refuse_scene(args)
        check_bench_overrides(args.hand, args.set, args.pieces, args.phase)
    except GraspXLError as e:
        return fail(e)
    for b in args.batch:
        row = run(
            hand=args.hand,
            n_objects=args.objects,
            batch=b,
            steps=args.steps,
            n_pieces=args.pieces,
            repeats=args.repeats,
            profile=args.profile,
            timing_lock=args.timing_lock,
            overrides=args.set,
            backend=args.backend,
            threads=args.threads,
            phase=args.phase,
        )
        print(json.dumps(row) if args.json else row, flush=True)
    return 0
