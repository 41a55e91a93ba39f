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


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    parser = argparse.ArgumentParser(prog="python -m graspxl_jax.objects")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("prepare", help="turn meshes / URDFs / procedural names into assets")
    p.add_argument("src", nargs="+", help="files, folders, .txt lists or procedural:<name>")
    p.add_argument("--out", required=True, type=pathlib.Path, help="output folder")
    p.add_argument("--scale", default="keep", help="keep | FACTOR | objaverse[:small|medium|large]")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    p.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL_RAY,
        default=None,
        metavar="ADDRESS",
        help="run as Ray tasks: a local Ray, or the cluster at ADDRESS",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_SECONDS,
        metavar="S",
        help=f"seconds per object before its worker is killed (0: none; {DEFAULT_SECONDS:g})",
    )
    p.add_argument(
        "--memory-limit",
        type=float,
        default=DEFAULT_MEMORY_GIB,
        metavar="GIB",
        help=f"address space per worker, GiB (0: none; {DEFAULT_MEMORY_GIB:g}; Linux only)",
    )
    p.add_argument("--graspable", default=None, help="JSON selector (text or .json file)")
    p.add_argument("--pieces", type=int, default=ObjectConfig.max_pieces, help="piece budget P")
    p.add_argument(
        "--vertices", type=int, default=ObjectConfig.max_hull_vertices, help="hull vertex cap V"
    )
    p.add_argument("--no-filter", action="store_true", help="skip the paper's size filter")
    p.add_argument(
        "--mass-rule",
        choices=MASS_RULES,
        default=ObjectConfig.mass_rule,
        help="shell (default) | paper (980 kg/m^3 x the solid, for the paper's tables)",
    )
    p.add_argument("--mass", type=float, default=None, metavar="KG", help="every object's mass")
    p.add_argument(
        "--density", type=float, default=None, metavar="KG_M3", help="the rule's density"
    )
    p.add_argument("--cache-dir", default=None, help="cache root (default $GRASPXL_CACHE)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def prepare_command(args: argparse.Namespace) -> dict:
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
    args = parser.parse_args(argv)
    try:
        summary = prepare_command(args)
    except (ValueError, ObjectError) as e:  # a bad option, not a bad input
        parser.error(str(e))
    print(json.dumps(summary), file=sys.stderr)
    return 0
