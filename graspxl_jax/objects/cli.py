"""``python -m graspxl_jax.objects prepare SRC... --out DIR``: assets and a manifest."""

from __future__ import annotations

import argparse
import collections
import json
import os
import pathlib
import sys
import time

from tqdm import tqdm

from graspxl_jax import atomic
from graspxl_jax.objects.areas import parse_selector
from graspxl_jax.objects.cache import save_atomic
from graspxl_jax.objects.config import MASS_RULES, ObjectConfig
from graspxl_jax.objects.errors import ObjectError
from graspxl_jax.objects.parallel import LOCAL_RAY, run_prepare
from graspxl_jax.objects.sources import expand_sources
from graspxl_jax.objects.worker import DEFAULT_MEMORY_GIB, DEFAULT_SECONDS, WorkerLimits
from graspxl_jax.options import Options, frozen, option


@frozen
class ObjectsPrepareOptions(Options):
    """``prepare``'s options."""

    src: tuple[str, ...] = option(
        positional=True, help="files, folders, .txt lists or procedural:<name>"
    )
    out: pathlib.Path = option(type=pathlib.Path, help="output folder")
    scale: str = option("keep", help="keep | FACTOR | objaverse[:small|medium|large]")
    jobs: int = option(os.cpu_count() or 1, help="worker processes")
    ray: str | None = option(
        None,
        nargs="?",
        const=LOCAL_RAY,
        metavar="ADDRESS",
        help="run as Ray tasks: a local Ray, or the cluster at ADDRESS",
    )
    time_limit: float = option(
        DEFAULT_SECONDS,
        metavar="S",
        help=f"seconds per object before its worker is killed (0: none; {DEFAULT_SECONDS:g})",
    )
    memory_limit: float = option(
        DEFAULT_MEMORY_GIB,
        metavar="GIB",
        help=f"address space per worker, GiB (0: none; {DEFAULT_MEMORY_GIB:g}; Linux only)",
    )
    graspable: str | None = option(None, help="JSON selector (text or .json file)")
    pieces: int = option(ObjectConfig.max_pieces, help="piece budget P")
    vertices: int = option(ObjectConfig.max_hull_vertices, help="hull vertex cap V")
    no_filter: bool = option(False, help="skip the paper's size filter")
    mass_rule: str = option(
        ObjectConfig.mass_rule,
        choices=MASS_RULES,
        help="shell (default) | paper (980 kg/m^3 x the solid, for the paper's tables) | urdf "
        "(a URDF's own <inertial> per link, the paper's protocol on its own objects)",
    )
    mass: float | None = option(None, metavar="KG", help="every object's mass")
    density: float | None = option(None, metavar="KG_M3", help="the rule's density")
    cache_dir: str | None = option(None, help="cache root (default $GRASPXL_CACHE)")
    no_cache: bool = option(False, help="neither read nor write the cache")
    quiet: bool = option(False, help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser: its subcommand ``prepare`` (`ObjectsPrepareOptions`)."""
    parser = argparse.ArgumentParser(prog="python -m graspxl_jax.objects")
    sub = parser.add_subparsers(dest="command", required=True)
    prepare = "turn meshes / URDFs / procedural names into assets"
    ObjectsPrepareOptions.add_arguments(sub.add_parser("prepare", help=prepare))
    return parser


def prepare_command(args: ObjectsPrepareOptions) -> dict:
    """Run ``prepare``; write ``manifest.jsonl``, ``summary.json`` and ``assets/``.

    Returns:
      The summary: counts per status, seconds, cache hits.
    """
    config = ObjectConfig(
        scale=args.scale,
        max_pieces=args.pieces,
        max_hull_vertices=args.vertices,
        apply_filter=not args.no_filter,
        mass_rule=args.mass_rule,
        mass=args.mass,
        density=args.density,
    )
    selector = parse_selector(args.graspable)
    limits = WorkerLimits(args.time_limit or None, args.memory_limit or None)
    sources = expand_sources(args.src)
    out: pathlib.Path = args.out
    (out / "assets").mkdir(parents=True, exist_ok=True)
    lines: list[dict | None] = [None] * len(sources)
    counts, cached, start = collections.Counter(), 0, time.perf_counter()
    bar = tqdm(total=len(sources), unit="obj", desc="prepare", disable=args.quiet)
    with open(out / "manifest.partial.jsonl", "w") as partial:
        for i, result in run_prepare(
            sources,
            config,
            graspable=selector,
            cache_dir=args.cache_dir,
            use_cache=not args.no_cache,
            jobs=args.jobs,
            ray_address=args.ray,
            limits=limits,
        ):
            if result.asset is not None:
                save_atomic(result.asset, out / result.line["asset"])
            lines[i] = result.line
            partial.write(json.dumps(result.line) + "\n")
            partial.flush()
            counts[result.line["status"]] += 1
            cached += result.cached
            bar.update()
            bar.set_postfix(counts, refresh=False)
    bar.close()
    atomic.write_text(out / "manifest.jsonl", "".join(json.dumps(x) + "\n" for x in lines))
    (out / "manifest.partial.jsonl").unlink()
    summary = dict(
        inputs=len(sources),
        **{k: counts[k] for k in ("ok", "filtered", "failed")},
        cache_hits=cached,
        seconds=round(time.perf_counter() - start, 2),
        backend="ray" if args.ray is not None else f"workers x{args.jobs}",
    )
    atomic.write_json(out / "summary.json", summary)
    return summary


def main(argv: list[str] | None = None) -> int:
    """Entry point; exit status 0 when every input got a manifest line."""
    parser = build_parser()
    args = ObjectsPrepareOptions.from_args(parser.parse_args(argv))
    try:
        summary = prepare_command(args)
    except (ValueError, ObjectError) as e:  # a bad option, not a bad input
        parser.error(str(e))
    print(json.dumps(summary), file=sys.stderr)
    return 0
