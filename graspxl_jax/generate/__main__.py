"""``python -m graspxl_jax.generate [--policy DIR|shipped|pd] --objects SRC... --per-object K
--out DIR [--shard-size S] [--batch B] [--ray [ADDRESS]] [--seed S] [--hand H]
[--attempts A] [--set key=value ...]``.

Generates a grasp-motion dataset: prepares the objects (local pool or Ray), samples K
objectives per object, rolls out grasp + hold + lift sequences in device batches sharded over
every local device, and writes npz shards plus an index (docs/generate.md). A rerun of the same
command resumes. Several hosts: the same command on each with ``--coordinator HOST:PORT
--num-processes P --process-id I`` (``jax.distributed``).

Also ``python -m graspxl_jax.generate merge OUT`` (rebuild index.jsonl and failures.json from
the shards). Its benchmark: ``python -m graspxl_jax.bench generate`` (`graspxl_jax.bench.generate`).
"""

from __future__ import annotations

import os
import pathlib
import sys

from graspxl_jax.cli import (
    BackendOptions,
    PrepareOptions,
    ProgressOption,
    SetOption,
    enable_compile_cache,
    exit_status,
    fail,
    import_command_line_hand,
)
from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import Options, frozen, option


@frozen
class GenerateOptions(SetOption, PrepareOptions, BackendOptions, ProgressOption):
    """The generator's options."""

    PROG = "python -m graspxl_jax.generate"
    RAW_DESCRIPTION = True

    policy: str = option(
        "shipped",
        metavar="DIR|shipped|pd",
        help="run or checkpoint directory, 'shipped' (the hand's shipped policy; the "
        "default), or 'pd' for the PD baseline",
    )
    hand: str | None = option(None, help="hand (needed with pd; a policy's must match)")
    objects: tuple[str, ...] = option(help="list files, folders, names")
    per_object: int = option(metavar="K", help="objectives (sequences) per object")
    out: str = option(metavar="DIR", help="dataset folder")
    shard_size: int = option(256, metavar="S", help="sequences per shard")
    batch: int | None = option(
        None, metavar="B", help="sequences per device batch, a multiple of S (default S)"
    )
    seed: int = option(0, help="objective seed")
    attempts: int = option(
        1,
        metavar="A",
        help="episodes a sequence may take (1-8): a grasp-plan policy reruns each failed "
        "sequence with a plan drawn from its distribution and keeps its first success",
    )
    pieces: int = option(
        8, metavar="P", help="object piece slots of the scene (objects with more fail)"
    )
    ray: str | None = option(
        None,
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help="prepare with Ray: a private local one, or a cluster's",
    )
    jobs: int = option(1, help="local processes (or local Ray CPUs) preparing objects")
    coordinator: str | None = option(None, metavar="HOST:PORT", help="jax.distributed coordinator")
    num_processes: int | None = option(None, help="processes (hosts) in all")
    process_id: int | None = option(None, help="this process's number")


@frozen
class MergeOptions(Options):
    """``merge OUT``'s options."""

    PROG = "python -m graspxl_jax.generate merge"
    DESCRIPTION = "Rebuild a dataset's index.jsonl and failures.json from its shards."

    out: str = option(positional=True, help="dataset folder")


def _check(args) -> None:
    """Argument errors that need no JAX (exit status 2)."""
    if args.per_object < 1 or args.shard_size < 1 or args.pieces < 1 or args.jobs < 1:
        raise GraspXLError("--per-object, --shard-size, --pieces and --jobs must be >= 1")
    batch = args.batch or args.shard_size
    if batch < args.shard_size or batch % args.shard_size:
        raise GraspXLError(f"--batch {batch} must be a multiple of --shard-size {args.shard_size}")
    dist = (args.coordinator, args.num_processes, args.process_id)
    if any(x is not None for x in dist) and any(x is None for x in dist):
        raise GraspXLError("--coordinator, --num-processes and --process-id go together")
    if args.num_processes is not None and not 0 <= args.process_id < args.num_processes:
        raise GraspXLError("need --num-processes >= 1 and 0 <= --process-id < --num-processes")
    if args.policy == "pd" and not args.hand:
        raise GraspXLError("--policy pd needs --hand")


BARRIER_HOURS = 48
"""How long processes that are done wait for the others before process 0 merges."""


def _distributed(args):
    """``(process, n_processes, barrier)``; starts ``jax.distributed`` when asked.

    The barrier waits at the coordination service's barrier (no collective: processes may
    finish hours apart, longer than a collective's rendezvous timeout; on CPU, Gloo's is 30 s).
    """
    if args.coordinator is None:
        return 0, 1, None
    import jax
    from jax._src import distributed  # the coordination client (no public barrier without one)

    jax.distributed.initialize(args.coordinator, args.num_processes, args.process_id)
    client = distributed.global_state.client

    def barrier():
        client.wait_at_barrier("graspxl_jax.generate: all shards written", BARRIER_HOURS * 3600_000)

    return jax.process_index(), jax.process_count(), barrier


def unique_sources(sources: list[str]) -> list[str]:
    """Sources without repeats (first kept): a repeat would duplicate sequences."""
    seen, out = set(), []
    for s in sources:
        key = os.path.normpath(os.path.abspath(s)) if os.path.exists(s) else s
        if key not in seen:
            seen.add(key)
            out.append(s)
    return out


def run(args) -> dict:
    """Generate as the CLI's arguments say; returns the summary."""
    import_command_line_hand(args.hand)
    from graspxl_jax import control
    from graspxl_jax.evaluate.data import resolve_sources
    from graspxl_jax.generate.layout import ShardLayout
    from graspxl_jax.generate.run import Job, generate, print_summary
    from graspxl_jax.physics import resolve_backend
    from graspxl_jax.rollout.run import MAX_ATTEMPTS

    _check(args)
    if not 1 <= args.attempts <= MAX_ATTEMPTS:
        raise GraspXLError(f"--attempts must be in [1, {MAX_ATTEMPTS}], got {args.attempts}")
    process, n_processes, barrier = _distributed(args)
    enable_compile_cache()  # reruns and other hosts reuse compiles
    if args.policy == control.SHIPPED:
        choice = control.shipped(args.hand)  # never the PD fallback
    else:
        choice = control.build("policy", args.hand, args.policy)  # "pd": the PD baseline
    choice.check_attempts(args.attempts)
    hand = choice.spec
    cfg, scene = choice.configs(args.set)
    resolved = resolve_sources(args.objects, args.data_root)
    sources = unique_sources(resolved)
    if len(sources) < len(resolved):
        print(f"note: {len(resolved) - len(sources)} repeated sources dropped", file=sys.stderr)
    if not sources:
        raise GraspXLError(f"no object sources in {list(args.objects)}")
    batch = args.batch or args.shard_size
    layout = ShardLayout(tuple(sources), args.per_object, args.shard_size, batch // args.shard_size)
    backend = resolve_backend(args.backend)
    job = Job(
        layout,
        hand,
        args.pieces,
        cfg,
        choice,
        args.seed,
        pathlib.Path(args.out),
        backend,
        args.threads,
        scene,
        args.attempts,
    )
    summary = generate(
        job,
        cache_dir=args.object_cache,
        jobs=args.jobs,
        ray_address=args.ray,
        process=process,
        n_processes=n_processes,
        barrier=barrier,
        progress=not args.no_progress,
    )
    print_summary(summary)
    return summary


def merge_main(argv: list[str]) -> int:
    """``merge OUT``: rebuild index.jsonl and failures.json from the shards."""
    import json

    from graspxl_jax.generate import shards

    args = MergeOptions.parse(argv)
    path = pathlib.Path(args.out) / shards.DATASET
    if not path.is_file():
        return fail(f"{path} does not exist (not a dataset folder)")
    ident = json.loads(path.read_text())
    shards.remove_stale_tmp(args.out)
    print(json.dumps(shards.merge(args.out, ident["n_shards"], ident["sources"])))
    return 0


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status (2 on bad arguments or a GraspXLError)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["merge"]:
        return merge_main(argv[1:])
    args = GenerateOptions.parse(argv)
    return exit_status(lambda: run(args))


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    raise SystemExit(main())
