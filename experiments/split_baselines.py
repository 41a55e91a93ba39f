"""The baseline the generalization work must beat: each shipped hand's policy, its PD baseline
and its guidance alone on the validation and the test split, with 95 % confidence intervals.

    python experiments/split_baselines.py run experiments/baselines/<commit>
    python experiments/split_baselines.py table experiments/baselines/<commit>
    python experiments/split_baselines.py mix experiments/baselines/<commit>

``run`` writes one ``python -m graspxl_jax.evaluate --json`` file per split, hand and controller
(``<split>-<hand>-<controller>.json``): the split's list (``objects/validation.txt``,
``objects/test.txt``), 4 objectives per object, seed 0, the native backend on one thread.
Finished files are kept, and each evaluation keeps its finished batches (``--resume-dir``), so
an interrupted run goes on where it stopped. ``table`` prints the markdown table of
docs/evaluation.md: success rate with its 95 % interval, the objective errors over all trials
(as issue 47's bar counts them), the share of "dropped" trials. The evaluations' batch folders
(``batches/``, for resuming) are not committed. ``mix`` prints each shipped policy's success by
source (procedural families, pybullet blobs, YCB and GSO scans) on both splits, and validation's
success re-weighted to test's share of trials from each source: how much of the gap between the
splits is their different mix of sources.

The interval is a cluster bootstrap over objects (2000 resamples of the split's objects with
replacement, each taking all its trials; the 2.5th and 97.5th percentiles of the success rate):
the 4 trials of one object are not independent (an object that slips, slips from most
headings), so a binomial interval over trials would be too narrow.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
SPLITS = ("validation", "test")
HANDS = ("mano", "shadow", "faive", "allegro", "leap")
CONTROLLERS = {
    "shipped": ["--policy", "shipped"],
    "pd": ["--baseline", "pd"],
    "guidance": ["--baseline", "guidance"],
}
ATTEMPTS = {"shipped-attempts4": ["--policy", "shipped", "--attempts", "4"]}
"""Controllers run only when named (``--controllers shipped-attempts4``): the shipped policy
with up to 4 attempts per trial (docs/evaluation.md, "Attempts"), tabled after `CONTROLLERS`."""
PER_OBJECT, SEED, RESAMPLES = 4, 0, 2000


def run(
    out: pathlib.Path,
    splits=SPLITS,
    hands=HANDS,
    controllers: dict[str, list[str]] = CONTROLLERS,
    backend: str = "native",
) -> None:
    """Evaluate every (split, hand, controller) not finished in ``out``: files
    ``<split>-<hand>-<controller>.json``, ``...-<controller>-mjx.json`` on MJX. A controller's
    arguments may hold ``{hand}`` (e.g. a policy per hand: ``experiments/runs/{hand}-corpus``)."""
    out.mkdir(parents=True, exist_ok=True)
    suffix = "" if backend == "native" else f"-{backend}"
    for split in splits:
        for hand in hands:
            for name, args in controllers.items():
                target = out / f"{split}-{hand}-{name}{suffix}.json"
                if target.exists():
                    continue
                args = [a.format(hand=hand) for a in args]
                cmd = [
                    sys.executable, "-m", "graspxl_jax.evaluate", *args,
                    "--hand", hand, "--objects", str(ROOT / "objects" / f"{split}.txt"),
                    "--per-object", str(PER_OBJECT), "--seed", str(SEED),
                    "--backend", backend, "--threads", "1", "--no-progress",
                    "--resume-dir", str(out / "batches" / target.stem),
                    "--json", str(target),
                ]  # fmt: skip
                print(f"{target.name}: {' '.join(cmd[1:])}", flush=True)
                subprocess.run(cmd, check=True, cwd=ROOT)


def object_bootstrap(success: np.ndarray, objects: np.ndarray, resamples: int = RESAMPLES):
    """``(low, high)``: the 95 % cluster-bootstrap interval of the success rate, resampling
    objects (``objects`` ``(T,)`` names of the ``(T,)`` boolean ``success``)."""
    names, index = np.unique(objects, return_inverse=True)
    wins = np.bincount(index, weights=success.astype(float), minlength=len(names))
    trials = np.bincount(index, minlength=len(names)).astype(float)
    rng = np.random.default_rng(0)
    pick = rng.integers(0, len(names), size=(resamples, len(names)))
    rates = wins[pick].sum(1) / trials[pick].sum(1)
    low, high = np.percentile(rates, [2.5, 97.5])
    return float(low), float(high)


def row(path: pathlib.Path) -> dict:
    """One table row of an evaluate ``--json`` file."""
    d = json.loads(path.read_text())
    trials = d["trials"]
    success = np.array([t["success"] for t in trials])
    objects = np.array([t["object"] for t in trials])
    low, high = object_bootstrap(success, objects)
    overall = d["overall"]
    outcomes = overall["outcomes"]
    return dict(
        trials=len(trials),
        objects=len(set(objects)),
        success=float(success.mean()),
        low=low,
        high=high,
        midpoint_cm=overall["all"]["midpoint_error_cm"],
        heading_rad=overall["all"]["heading_error_rad"],
        dropped=outcomes.get("dropped", 0) / len(trials),
        seconds=d.get("seconds"),
    )


def _controller_order(name: str) -> tuple:
    """Candidates (policies named on the command line) first, then `CONTROLLERS`' order."""
    known = [*CONTROLLERS, *ATTEMPTS]
    base = name.split("-mjx")[0]  # "-mjx", "-mjx-h200": the same controller on MJX
    return (base in known, known.index(base) if base in known else 0, name)


def table(folder: pathlib.Path) -> str:
    """The markdown table of every file in ``folder``."""
    lines = [
        "| split | hand | controller | objects | trials | success (95 % CI) | midpoint err. (cm) "
        "| heading err. (rad) | dropped |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    files = {p.stem: p for p in folder.glob("*.json")}
    for split in SPLITS:
        for hand in HANDS:
            prefix = f"{split}-{hand}-"
            names = sorted(
                (stem.removeprefix(prefix) for stem in files if stem.startswith(prefix)),
                key=_controller_order,
            )
            for name in names:
                r = row(files[f"{split}-{hand}-{name}"])
                lines.append(
                    f"| {split} | {hand} | {name} | {r['objects']} | {r['trials']} | "
                    f"{100 * r['success']:.1f} % ({100 * r['low']:.1f}-{100 * r['high']:.1f}) | "
                    f"{r['midpoint_cm']:.2f} | {r['heading_rad']:.3f} | "
                    f"{100 * r['dropped']:.0f} % |"
                )
    return "\n".join(lines)


def source(name: str) -> str:
    """The source an object (an evaluation's object key) comes from: ``procedural``,
    ``pybullet``, ``ycb``, ``gso`` or ``other``."""
    if name.startswith("procedural:"):
        return "procedural"
    return next((s for s in ("pybullet", "ycb", "gso") if s in name), "other")


def mix(folder: pathlib.Path, controller: str = "shipped") -> str:
    """The markdown table of `mix` (module docstring) for ``controller``'s files in ``folder``."""
    names = ("procedural", "pybullet", "ycb", "gso")
    lines = [
        "| hand | split | " + " | ".join(f"{n} (trials)" for n in names)
        + " | all | validation at test's mix |",
        "|---|---|" + "---|" * (len(names) + 2),
    ]  # fmt: skip
    for hand in HANDS:
        rates = {}
        for split in SPLITS:
            path = folder / f"{split}-{hand}-{controller}.json"
            if not path.exists():
                continue
            trials = json.loads(path.read_text())["trials"]
            by = {n: [t["success"] for t in trials if source(t["object"]) == n] for n in names}
            rates[split] = {n: (float(np.mean(v)), len(v)) for n, v in by.items() if v}
            cells = [
                f"{100 * rates[split][n][0]:.1f} % ({rates[split][n][1]})"
                if n in rates[split] else "-"
                for n in names
            ]  # fmt: skip
            mixed = ""
            if split == "test" and "validation" in rates:
                val, test = rates["validation"], rates[split]
                shared = [n for n in test if n in val]
                total = sum(test[n][1] for n in shared)
                mixed = f"{100 * sum(val[n][0] * test[n][1] for n in shared) / total:.1f} %"
            overall = 100 * float(np.mean([t["success"] for t in trials]))
            lines.append(
                f"| {hand} | {split} | " + " | ".join(cells) + f" | {overall:.1f} % | {mixed} |"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="evaluate into a folder")
    r.add_argument("out", type=pathlib.Path)
    r.add_argument("--splits", nargs="+", default=SPLITS, choices=SPLITS)
    r.add_argument("--hands", nargs="+", default=HANDS, choices=HANDS)
    r.add_argument(
        "--controllers",
        nargs="*",
        default=list(CONTROLLERS),
        choices=[*CONTROLLERS, *ATTEMPTS],
    )
    r.add_argument(
        "--policy",
        nargs="+",
        default=[],
        metavar="NAME=PATH",
        help="more controllers: a policy each ({hand} in PATH is the hand)",
    )
    r.add_argument("--backend", default="native", choices=("native", "mjx"))
    t = sub.add_parser("table", help="print the table of a folder")
    t.add_argument("folder", type=pathlib.Path)
    m = sub.add_parser("mix", help="success by source on both splits (module docstring)")
    m.add_argument("folder", type=pathlib.Path)
    m.add_argument("--controller", default="shipped")
    args = p.parse_args(argv)
    if args.command == "run":
        controllers = {c: {**CONTROLLERS, **ATTEMPTS}[c] for c in args.controllers}
        for item in args.policy:
            name, _, path = item.partition("=")
            controllers[name] = ["--policy", path]
        run(args.out, args.splits, args.hands, controllers, args.backend)
    elif args.command == "mix":
        print(mix(args.folder, args.controller))
    else:
        print(table(args.folder))
    return 0


if __name__ == "__main__":
    sys.exit(main())
