"""Objects preprocessing benchmark: objects/min/core and median fidelity; the docs figure.

Runs `run_prepare` (the CLI's engine, no cache, one worker per core) on the pybullet random
URDFs and the Google Scanned Objects under ``../shared/objects``, writes the
"## Objects preprocessing" section of ``docs/benchmarks.md`` and ``docs/img/objects.png``.

    python -m graspxl_jax.bench objects [--limit N] [--jobs N]
"""

from __future__ import annotations

import datetime
import os
import pathlib
import platform
import statistics
import tempfile
import time

from graspxl_jax.objects import ObjectConfig, expand_sources, prepare, run_prepare
from graspxl_jax.objects.decompose import coacd_params
from graspxl_jax.objects.plot import plot_assets
from graspxl_jax.options import Options, frozen, option

ROOT = pathlib.Path(__file__).resolve().parents[2]  # the checkout
SHARED = ROOT.parent / "shared" / "objects"
DATASETS = {"pybullet random_urdfs": SHARED / "pybullet_random_urdfs", "gso": SHARED / "gso"}
HEADING = "## Objects preprocessing"
FIGURE = [  # (source, graspable selector)
    ("procedural:mug-0001", {"part": "handle"}),
    ("procedural:knife-0002", {"part": "handle"}),
    ("procedural:wine_glass-0003", {"part": "stem"}),
    ("procedural:hammer-0004", {"part": "handle"}),
    ("procedural:bottle-0005", {"not": {"part": "cap"}}),
    ("procedural:scissors-0006", {"part": "rings"}),
]


def bench_dataset(folder: pathlib.Path, jobs: int, limit: int | None) -> dict:
    """Prepare every object of ``folder`` without cache; time it."""
    sources = expand_sources([str(folder)])[:limit]
    with tempfile.TemporaryDirectory() as cache:
        start = time.perf_counter()
        results = [r for _, r in run_prepare(sources, ObjectConfig(), cache_dir=cache, jobs=jobs)]
        wall = time.perf_counter() - start
    lines = [r.line for r in results]
    fidelities = [x["fidelity"] for x in lines if x["fidelity"] is not None]
    return dict(
        n=len(lines),
        status={s: sum(x["status"] == s for x in lines) for s in ("ok", "filtered", "failed")},
        wall=wall,
        per_min_core=len(lines) / (wall / 60) / jobs,
        median_s=statistics.median(r.seconds for r in results),
        max_s=max(r.seconds for r in results),
        fidelity=statistics.median(fidelities) if fidelities else float("nan"),
        pieces=statistics.mean(x["n_pieces"] for x in lines if x["n_pieces"]),
    )


def section(rows: dict, jobs: int, load: tuple[float, float]) -> str:
    """Markdown of the benchmark section."""
    config = ObjectConfig()
    params = ", ".join(f"{k}={v}" for k, v in coacd_params(config).items())
    out = [
        HEADING,
        "",
        f"{datetime.date.today()}, a {os.cpu_count()}-core machine "
        f"({platform.processor() or platform.machine()}; load average "
        f"{load[0]:.1f} at start, {load[1]:.1f} at end), `python -m graspxl_jax.bench objects` "
        f"(`make bench-objects`), {jobs} worker processes, no cache, the default budget "
        f"(P = {config.max_pieces} pieces, V = {config.max_hull_vertices} hull vertices).",
        "",
        f"coacd: {params}.",
        "",
        "| dataset | objects | ok / filtered / failed | wall (s) | objects/min/core "
        "| median s/object | max s/object | mean pieces | median fidelity (IoU) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        s = r["status"]
        out.append(
            f"| {name} | {r['n']} | {s['ok']} / {s['filtered']} / {s['failed']} "
            f"| {r['wall']:.0f} | {r['per_min_core']:.1f} | {r['median_s']:.2f} "
            f"| {r['max_s']:.1f} | {r['pieces']:.1f} | {r['fidelity']:.3f} |"
        )
    out += [
        "",
        "objects/min/core = objects / wall minutes / workers; s/object is one worker's wall time "
        "per object (load, coacd, physics, labels). Fidelity is the intersection over union of "
        "the union of the convex pieces with the object's solid (the mesh when it is closed or "
        "can be closed, else its convex hull). Target: >= 10 objects/min/core.",
        "",
    ]
    return "\n".join(out)


def write_section(text: str, path: pathlib.Path) -> None:
    """Replace (or append) the objects section of ``path``, leaving other sections alone."""
    old = path.read_text() if path.exists() else "# Benchmarks\n"
    if HEADING in old:
        start = old.index(HEADING)
        nxt = old.find("\n## ", start + len(HEADING))
        old = old[:start] + (old[nxt + 1 :] if nxt >= 0 else "")
    path.write_text(old.rstrip("\n") + "\n\n" + text)


@frozen
class BenchObjectsOptions(Options):
    """``python -m graspxl_jax.bench objects``'s options."""

    PROG = "python -m graspxl_jax.bench objects"
    DESCRIPTION = __doc__.splitlines()[0]
    limit: int | None = option(None, help="objects per dataset")
    jobs: int = option(default_factory=lambda: os.cpu_count() or 1, help="processes")
    no_figure: bool = option(False, help="no figure of the decompositions")


def main(argv: list[str] | None = None) -> int:
    args = BenchObjectsOptions.parse(argv)
    load_start = os.getloadavg()[0]
    rows = {}
    for name, folder in DATASETS.items():
        if folder.is_dir():
            rows[name] = bench_dataset(folder, args.jobs, args.limit)
            print(name, rows[name], flush=True)
    text = section(rows, args.jobs, (load_start, os.getloadavg()[0]))
    write_section(text, ROOT / "docs" / "benchmarks.md")
    print(text)
    if not args.no_figure:
        (ROOT / "docs" / "img").mkdir(parents=True, exist_ok=True)
        assets = [prepare(src, graspable=sel) for src, sel in FIGURE]
        plot_assets(assets, ROOT / "docs" / "img" / "objects.png")
    return 0
