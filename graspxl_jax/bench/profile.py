"""Where the env step's GPU time goes: a JAX profiler trace of one timed rollout, summarised.

Builds `graspxl_jax.bench.env.bench_env` (synthetic K-object assets), compiles its
`random_rollout` of ``--steps`` control steps, traces one more with ``jax.profiler`` (Perfetto
JSON) and prints the device kernels grouped by name, largest total first, with their share of
the summed kernel time and their call counts (GPU traces; a CPU trace has no device kernels).

    python -m graspxl_jax.bench profile --hand mano --objects 16 --batch 8192 [--top 40] [--out DIR]
        [--set scene.KEY=VALUE ...] [--hlo N] [--timing-lock FILE]

``--hlo N`` also prints, for the N largest fusion kernels, the fusion's line of the optimized HLO
(operand and result shapes) and the first lines of the computation it calls, to tell which part
of the step a kernel belongs to.
"""

from __future__ import annotations

import collections
import gzip
import json
import pathlib
import re
import tempfile
import time

import jax

from graspxl_jax.bench.env import bench_env, check_bench_overrides, exclusive, random_rollout
from graspxl_jax.bench.options import SyntheticBatchOptions, TimingLockOption, refuse_scene
from graspxl_jax.cli import fail, set_option
from graspxl_jax.errors import GraspXLError
from graspxl_jax.options import frozen, option


def kernel_table(trace_dir: pathlib.Path) -> tuple[list[tuple[str, float, int]], float]:
    """``[(name, total_ms, count)]`` of the device events in the trace, and the trace's span.

    Device events are those on a process whose name mentions the GPU (``/device:GPU``); the
    span is the wall time between the first event's start and the last one's end (ms).
    """
    path = next(trace_dir.rglob("*.trace.json.gz"), None) or next(trace_dir.rglob("*.json.gz"))
    with gzip.open(path) as f:
        trace = json.load(f)
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    device_pids = {
        e["pid"]
        for e in events
        if e.get("ph") == "M"
        and e.get("name") == "process_name"
        and "GPU" in str(e.get("args", {}).get("name", ""))
    }
    total, count = collections.Counter(), collections.Counter()
    t_min, t_max = float("inf"), 0.0
    for e in events:
        if e.get("ph") != "X" or e.get("pid") not in device_pids:
            continue
        dur = float(e.get("dur", 0.0)) / 1e3
        total[e["name"]] += dur
        count[e["name"]] += 1
        t_min = min(t_min, float(e["ts"]) / 1e3)
        t_max = max(t_max, float(e["ts"]) / 1e3 + dur)
    rows = [(name, ms, count[name]) for name, ms in total.most_common()]
    return rows, max(t_max - t_min, 0.0)


def fusion_hlo(hlo: str, kernel: str, lines: int = 12) -> str:
    """The optimized-HLO line defining fusion ``kernel`` and the head of the computation it calls.

    Kernel names in traces write the instruction's ``.N`` suffix as ``_N``
    (``gemm_fusion_dot_319`` is ``%gemm_fusion_dot.319``); returns ``""`` when not found.
    """
    name = re.sub(r"_(\d+)$", r".\1", kernel)
    m = re.search(rf"^\s*(?:ROOT )?%{re.escape(name)} = .*$", hlo, re.M)
    if m is None:
        return ""
    out = [m.group(0).strip()[:400]]
    called = re.search(r"calls=%([\w.\-]+)", m.group(0))
    if called:
        body = re.search(rf"^%{re.escape(called.group(1))} .*?^}}", hlo, re.M | re.S)
        if body:
            out += [ln.strip()[:200] for ln in body.group(0).splitlines()[1 : lines + 1]]
    return "\n".join(out)


@frozen
class BenchProfileOptions(SyntheticBatchOptions, TimingLockOption):
    """``python -m graspxl_jax.bench profile``'s options."""

    PROG = "python -m graspxl_jax.bench profile"
    DESCRIPTION = __doc__.splitlines()[0]
    batch: int = option(8192, help="worlds")
    steps: int = option(5, help="control steps traced")
    top: int = option(40, help="kernels listed")
    out: str | None = option(
        None, help="keep the trace in this directory (default: a temporary one)"
    )
    set: tuple[str, ...] = set_option("run config overrides, e.g. scene.iterations=2")
    hlo: int = option(0, metavar="N", help="print N kernels' fused HLO")


def main(argv=None) -> int:
    args = BenchProfileOptions.parse(argv)
    try:
        refuse_scene(args)
        check_bench_overrides(args.hand, args.set, args.pieces)
    except GraspXLError as e:
        return fail(e)

    env = bench_env(args.hand, args.objects, args.batch, args.pieces, args.set)
    rollout = jax.jit(random_rollout(env, args.steps))
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    t0 = time.perf_counter()
    compiled = rollout.lower(state, jax.random.PRNGKey(1)).compile()
    state, _ = jax.block_until_ready(compiled(state, jax.random.PRNGKey(1)))
    print(f"compile + first run: {time.perf_counter() - t0:.1f} s", flush=True)
    out = pathlib.Path(args.out or tempfile.mkdtemp(prefix="profile_env-"))
    with exclusive(args.timing_lock):
        t0 = time.perf_counter()
        with jax.profiler.trace(str(out), create_perfetto_trace=True):
            state, _ = jax.block_until_ready(compiled(state, jax.random.PRNGKey(2)))
        wall = time.perf_counter() - t0
    rows, span = kernel_table(out)
    summed = sum(ms for _, ms, _ in rows) or 1.0
    print(
        f"{args.hand}, batch {args.batch}, K={args.objects}, {args.steps} control steps: "
        f"wall {wall * 1e3:.0f} ms (traced), device span {span:.0f} ms, "
        f"kernels {summed:.0f} ms in {sum(c for *_, c in rows)} launches"
    )
    for name, ms, n in rows[: args.top]:
        print(f"{ms:9.1f} ms {100 * ms / summed:5.1f} % {n:7d}x  {name[:110]}")
    if args.hlo:
        hlo = compiled.as_text()
        fusions = [name for name, *_ in rows if "fusion" in name][: args.hlo]
        for name in fusions:
            print(f"\n== {name}\n{fusion_hlo(hlo, name) or '(not found in the optimized HLO)'}")
    return 0
