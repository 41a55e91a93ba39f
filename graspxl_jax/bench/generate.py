"""Generation benchmark: full sequences per second on the local devices, objects per minute of
preprocessing with Ray; JSON on stdout.

``python -m graspxl_jax.bench generate --hand mano --batch 4096 8192 [--repeats 2]
[--objects 16] [--pieces 4] [--prepare N [--jobs J]]``

Rollout: the generator's own device program (`graspxl_jax.generate.program`, world axis
sharded over every local device) with the PD baseline, ``grasp + hold + lift`` control steps
(100 + 30 + 50 by default, success computed), every frame field a shard stores copied to the
host. Objects are `graspxl_jax.objects.synthetic.synthetic_assets` (no coacd, no files, no
network).
The first run of a batch size includes the compile (``first_s``); sequences/s is the batch
over the median of ``--repeats`` further runs. Preprocessing (``--prepare N``): N procedural
objects through `run_prepare` on a private local Ray without cache.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time

from graspxl_jax.bench.options import SyntheticBatchOptions, TimingLockOption, refuse_scene
from graspxl_jax.cli import BackendOptions, enable_compile_cache, fail, set_option
from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import frozen, option


def rollout_bench(
    hand_name: str,
    batch: int,
    n_objects: int,
    pieces: int,
    repeats: int,
    steps: tuple[int, int, int],
    seed: int = 0,
    timing_lock: str | None = None,
    overrides: tuple[str, ...] = (),
    backend: str = "auto",  # graspxl_jax.env.worlds.DEFAULT_BACKEND
    threads: int | None = None,
) -> dict:
    """Time the generator's program on ``batch`` worlds; see the module docstring.

    ``overrides``: the ``--set`` items (`graspxl_jax.bench.env.bench_config`, phase ``free``:
    ``scene.iterations=2``, ...), applied after ``steps``.

    ``timing_lock``: a file path; the timed runs (not the first, which compiles) hold an
    exclusive lock on it, as `graspxl_jax.bench.env.run` does, so several benchmarks can
    compile side by side and still time alone.
    """
    import numpy as np

    from graspxl_jax.bench.env import bench_config, exclusive
    from graspxl_jax.config import apply_overrides, env_config, scene_config
    from graspxl_jax.control import pd_controller, pd_env_config
    from graspxl_jax.env import build_worlds, episode_steps, world_scene
    from graspxl_jax.evaluate.metrics import STEP_KEYS, final_metrics
    from graspxl_jax.generate.batch import make_sampler, sequence_keys
    from graspxl_jax.generate.program import Program, padded_worlds, world_mesh
    from graspxl_jax.hands import import_hand
    from graspxl_jax.objects.synthetic import synthetic_assets

    hand = import_hand(hand_name)
    run = bench_config(hand_name, phase="free")
    pd_env_config(run.env)
    e = run.env.episode
    e.grasp_steps, e.hold_steps, e.lift_steps = steps
    run = apply_overrides(run, overrides, phase="free")
    cfg = env_config(run, "free")
    n_steps = episode_steps(cfg, with_lift=True)
    scene = world_scene(hand, scene_config(run, pieces))
    mesh = world_mesh()
    n = padded_worlds(batch, mesh.size)
    assets = synthetic_assets(n_objects, pieces)
    t0 = time.perf_counter()
    env = build_worlds(hand, assets, n, cfg, scene=scene, backend=backend, threads=threads)
    build_s = time.perf_counter() - t0
    ids = [assets[i % n_objects].id for i in range(n)]
    keys = sequence_keys(seed, ids, [i // n_objects for i in range(n)])
    objective = make_sampler(cfg, env.unwrapped.hand_extent)(keys, env.objects)
    pd = pd_controller(scene, cfg)
    program = Program(env, lambda env, explore: pd, n_steps, mesh)
    times, success = [], None
    for i in range(repeats + 1):
        with exclusive(timing_lock if i else None):
            t0 = time.perf_counter()
            frames = program.run(env, keys, objective)
            times.append(time.perf_counter() - t0)
        success = final_metrics({k: frames[k][1:] for k in STEP_KEYS})["success"]
    median = statistics.median(times[1:])
    return dict(
        hand=hand.name,
        backend=env.unwrapped.backend,
        threads=getattr(env.unwrapped.physics, "threads", None),
        batch=n,
        objects=n_objects,
        pieces=pieces,
        set=list(overrides),
        steps=n_steps,
        build_s=round(build_s, 2),
        first_s=round(times[0], 2),
        seconds=[round(t, 3) for t in times[1:]],
        median_s=round(median, 3),
        sequences_per_s=round(n / median, 2),
        control_steps_per_s=round(n * n_steps / median, 1),
        success_rate=float(np.mean(success)),
    )


def prepare_bench(n: int, jobs: int) -> dict:
    """Objects/min of `run_prepare` on a private local Ray (no cache) over ``n`` procedural
    objects (the paper's six families in turn)."""
    import tempfile

    from graspxl_jax.objects import ObjectConfig, run_prepare
    from graspxl_jax.objects.procedural import PAPER_FAMILIES

    families = list(PAPER_FAMILIES)  # the benchmark's objects since its first figures
    sources = [
        f"procedural:{families[i % len(families)]}-{i // len(families):04d}" for i in range(n)
    ]
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        ok = sum(
            r.asset is not None
            for _, r in run_prepare(
                sources,
                ObjectConfig(),
                cache_dir=cache,
                use_cache=False,
                jobs=jobs,
                ray_address="local",
            )
        )
        seconds = time.perf_counter() - t0
    return dict(
        objects=n,
        ok=ok,
        jobs=jobs,
        seconds=round(seconds, 2),
        objects_per_min=round(60 * n / seconds, 2),
        ray="local",
    )


@frozen
class BenchGenerateOptions(SyntheticBatchOptions, BackendOptions, TimingLockOption):
    """``python -m graspxl_jax.bench generate``'s options."""

    PROG = "python -m graspxl_jax.bench generate"
    RAW_DESCRIPTION = True
    batch: tuple[int, ...] = option((1024,), help="worlds per batch")
    pieces: int = option(4, help="piece slots (objects 1..P pieces)")
    repeats: int = option(2, help="timed runs after the first")
    steps: str = option("100,30,50", help="grasp,hold,lift control steps")
    set: tuple[str, ...] = set_option(
        "run config overrides, e.g. scene.max_contact_points=48 scene.iterations=2"
    )
    no_rollout: bool = option(False, help="only the preprocessing part")
    prepare: int = option(
        0, metavar="N", help="also time N procedural objects through Ray (0: skip)"
    )
    jobs: int = option(default_factory=os.cpu_count, help="Ray CPUs for --prepare")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print one JSON object; exit status 2 on bad arguments."""
    args = BenchGenerateOptions.parse(argv)
    try:
        steps = tuple(int(x) for x in args.steps.split(","))
        if len(steps) != 3 or min(steps) < 0 or sum(steps) < 1:
            raise ValueError
    except ValueError:
        return fail(f"--steps must be grasp,hold,lift counts, got {args.steps!r}")
    if min(args.batch) < 1 or args.objects < 1 or args.pieces < 1 or args.repeats < 1:
        return fail("--batch, --objects, --pieces and --repeats must be >= 1")
    import jax  # (mujoco-mjx's import notes are kept off stdout by ``import graspxl_jax``)

    from graspxl_jax.bench.env import check_bench_overrides

    try:
        refuse_scene(args)
        check_bench_overrides(args.hand, args.set, args.pieces, "free")
    except GraspXLError as e:
        return fail(e)
    enable_compile_cache()
    dev = jax.local_devices()
    report = dict(
        benchmark="graspxl_jax.generate",
        jax=jax.__version__,
        host=platform.node(),
        cpus=os.cpu_count(),
        platform=dev[0].platform,
        device_kind=dev[0].device_kind,
        n_devices=len(dev),
        matmul_precision=str(jax.config.jax_default_matmul_precision),
        rollout=[],
        prepare=None,
    )
    try:
        if not args.no_rollout:
            for b in args.batch:
                r = rollout_bench(
                    args.hand,
                    b,
                    args.objects,
                    args.pieces,
                    args.repeats,
                    steps,
                    timing_lock=args.timing_lock,
                    overrides=tuple(args.set),
                    backend=args.backend,
                    threads=args.threads,
                )
                report["rollout"].append(r)
                print(json.dumps(r), file=sys.stderr, flush=True)
        if args.prepare:
            report["prepare"] = prepare_bench(args.prepare, args.jobs)
    except GraspXLError as e:
        return fail(e)
    print(json.dumps(report, indent=1))
    return 0
