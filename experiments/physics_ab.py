"""A/B of the physics on the validation split (issue 46, item 2): each change alone, then the
best combination, for the PD baseline, guidance alone and the shipped policies (unchanged), on
MANO and Shadow; and each variant's cost in native steps per second.

    python experiments/physics_ab.py run experiments/physics_ab [--variants base condim4 ...]
    python experiments/physics_ab.py bench experiments/physics_ab [--variants ...]
    python experiments/physics_ab.py table experiments/physics_ab

``run`` writes one ``python -m graspxl_jax.evaluate --json`` file per variant, hand and
controller (``<variant>/<hand>-<controller>.json``): ``objects/validation.txt``, `PER_OBJECT`
objectives per object, seed 0 (the same objectives for every variant: a paired comparison), the
native backend on one thread, the variant's ``--set`` overrides. A shipped policy is evaluated
with its stored run config (its physics) and the variant's overrides on top. Finished files are
kept (an interrupted run goes on where it stopped). ``bench`` times the variant's env (phase
``free``, native, one thread, a small batch) into ``<variant>/bench-mano.json``. ``table`` prints
docs/physics_ab.md's table: success with its object-bootstrap 95 % interval
(`split_baselines.object_bootstrap`), its change from ``base``, dropped and not held.

The ``mass_paper`` variant approximates the objects pipeline's ``mass_rule="paper"`` without
decomposing the 108 objects again (coacd, hours on one core): an object whose mass came from
the rule (``meta.mass_from == "rule"``) gets 980 kg/m^3 x its solid's volume
(``meta.volume_m3``), its inertia scaled by the same factor (the shell's distribution kept);
an object whose mass its source states keeps it (the paper rule keeps it too).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import subprocess
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from split_baselines import CONTROLLERS, object_bootstrap  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
HANDS = ("mano", "shadow")
TABLE_HANDS = ("mano", "shadow", "faive")  # faive: its base from experiments/split_baselines.py
BASE_PER_OBJECT, PER_OBJECT, SEED = 4, 2, 0
MASS_PAPER = "mass_paper"
SHADOW_SOLREF = [
    "scene.hand_solref=(0.005, 1.0)",
    "scene.hand_solimp=(0.5, 0.99, 0.0001, 0.5, 2.0)",
]
VARIANTS = {
    "base": [],
    "condim4": ["scene.object_condim=4", "scene.object_torsional=0.02"],
    "elliptic": ["scene.cone=elliptic"],
    "elliptic_it16": ["scene.cone=elliptic", "scene.iterations=16"],
    "squeeze": ["env.guidance.closure=1.0"],
    "solref": SHADOW_SOLREF,
    "gain2": ["scene.finger_gain=2.0"],
    MASS_PAPER: [],
    "friction1": ["scene.object_friction=1.0"],
    "gain3": ["scene.finger_gain=3.0"],
    "gain1.5": ["scene.finger_gain=1.5"],
    "winner": [],
}
"""Variant name -> its ``--set`` overrides (`MASS_PAPER`: the approximate paper masses).
``winner``: none, run after the winner became the default (Shadow's ``finger_gain`` 2 in its
run config; a shipped policy keeps its stored physics): its rows must equal ``gain2``'s for
the baselines and ``base``'s for the shipped policies."""


def _combined(names: list[str]) -> list[str]:
    return [item for n in names for item in VARIANTS[n]]


SKIP = {("squeeze", "pd"), ("solref", "shadow")}
"""(variant, controller or hand) pairs that equal ``base`` by construction: the PD baseline
closes to its own `PDBaseline.closure`, not ``env.guidance.closure``; Shadow's geoms already
have Menagerie's solref / solimp."""


UNPAIRED = ("friction1",)
"""Variants that sample their own `PER_OBJECT` objectives (seed 0): at friction 1 the objects
settle elsewhere, and some of ``base``'s objectives lie too far from them to be accepted."""


def objectives_file(out: pathlib.Path, hand: str) -> pathlib.Path:
    """``out/objectives-<hand>.json``: the first `PER_OBJECT` of ``base``'s objectives of each
    object (its PD file's; every controller of a hand has the same), for the variants."""
    target = out / f"objectives-{hand}.json"
    if not target.exists():
        base = json.loads((out / "base" / f"{hand}-pd.json").read_text())
        seen: dict[str, int] = {}
        keep = []
        for o in base["objectives"]:
            seen[o["object"]] = seen.get(o["object"], 0) + 1
            if seen[o["object"]] <= PER_OBJECT:  # a path as the evaluating checkout names it
                name = o["object"]
                keep.append({**o, "object": name if ":" in name else os.path.normpath(name)})
        target.write_text(json.dumps({"objectives": keep}, indent=1) + "\n")
    return target


def evaluate_cmd(variant: str, hand: str, controller: str, out: pathlib.Path) -> list[str]:
    sets = VARIANTS[variant] if variant in VARIANTS else _combined(variant.split("+"))
    per_object = BASE_PER_OBJECT if variant == "base" else PER_OBJECT
    paired = variant not in ("base", *UNPAIRED)
    chosen = ["--objectives", str(objectives_file(out, hand))] if paired else []
    mass = variant == MASS_PAPER or MASS_PAPER in variant.split("+")
    head = [__file__, "_paper_mass"] if mass else ["-m", "graspxl_jax.evaluate"]
    target = out / variant / f"{hand}-{controller}.json"
    return [
        sys.executable, *head, *CONTROLLERS[controller],
        "--hand", hand, "--objects", str(ROOT / "objects" / "validation.txt"),
        "--per-object", str(per_object), *chosen, "--seed", str(SEED),
        "--backend", "native", "--threads", "1", "--no-progress",
        "--resume-dir", str(out / "batches" / variant / target.stem),
        "--json", str(target),
        *(["--set", *sets] if sets else []),
    ]  # fmt: skip


def run(out: pathlib.Path, variants, hands=HANDS, controllers=tuple(CONTROLLERS)) -> None:
    """Evaluate every (variant, hand, controller) not finished in ``out``."""
    for variant in variants:
        (out / variant).mkdir(parents=True, exist_ok=True)
        for hand in hands:
            for name in controllers:
                target = out / variant / f"{hand}-{name}.json"
                if target.exists() or {(variant, name), (variant, hand)} & SKIP:
                    continue
                cmd = evaluate_cmd(variant, hand, name, out)
                print(f"{variant}/{target.name}: {' '.join(cmd[1:])}", flush=True)
                with open(target.with_suffix(".log"), "w") as log:
                    subprocess.run(cmd, check=True, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)


def bench(out: pathlib.Path, variants, hand: str = "mano") -> None:
    """Native steps per second of each variant's env (phase free, one thread, batch 16)."""
    for variant in variants:
        sets = VARIANTS[variant] if variant in VARIANTS else _combined(variant.split("+"))
        target = out / variant / f"bench-{hand}.json"
        if target.exists():
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        cmd = [
            sys.executable, "-m", "graspxl_jax.bench", "env", "--backend", "native",
            "--threads", "1", "--hand", hand, "--phase", "free", "--objects", "8",
            "--batch", "16", "--steps", "200", "--repeats", "5", "--json",
            *(["--set", *sets] if sets else []),
        ]  # fmt: skip
        print(f"{variant}: bench", flush=True)
        done = subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True, text=True)
        lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
        target.write_text(lines[-1] + "\n")


def _paper_mass(argv: list[str]) -> int:
    """``python -m graspxl_jax.evaluate`` with the approximate paper masses (module doc)."""
    from graspxl_jax.evaluate import __main__ as cli
    from graspxl_jax.evaluate import data
    from graspxl_jax.objects.config import PAPER_DENSITY

    prepare = data.prepare_objects

    def heavier(*args, **kwargs):
        ok, dropped = prepare(*args, **kwargs)
        out = []
        for source, asset in ok:
            meta = asset.meta
            if meta.get("mass_from") == "rule" and meta.get("volume_m3"):
                mass = PAPER_DENSITY * float(meta["volume_m3"])
                k = mass / asset.mass
                asset = dataclasses.replace(asset, mass=mass, inertia=k * np.asarray(asset.inertia))
            out.append((source, asset))
        return out, dropped

    data.prepare_objects = heavier
    return cli.main(argv)


def row(path: pathlib.Path, first: int | None = None) -> dict:
    """One cell's numbers; ``first``: only each object's first trials (``base`` against the
    variants' `PER_OBJECT`)."""
    d = json.loads(path.read_text())
    trials = [t for t in d["trials"] if first is None or t["trial"] < first]
    success = np.array([t["success"] for t in trials])
    objects = np.array([t["object"] for t in trials])
    low, high = object_bootstrap(success, objects)
    outcomes: dict[str, int] = {}
    for t in trials:
        outcomes[t["outcome"]] = outcomes.get(t["outcome"], 0) + 1
    n = len(trials)
    return dict(
        trials=n,
        success=float(success.mean()),
        low=low,
        high=high,
        dropped=outcomes.get("dropped", 0) / n,
        not_held=outcomes.get("not held", outcomes.get("not_held", 0)) / n,
        outcomes=outcomes,
    )


def _sort_key(name: str):
    return (
        name != "base",
        name not in VARIANTS,
        list(VARIANTS).index(name) if name in VARIANTS else 0,
    )


def table(folder: pathlib.Path) -> str:
    """The markdown table of every variant folder in ``folder`` (``base`` first): per hand and
    controller the success rate (its change from ``base`` in points: the same trials', or all
    of base's for an `UNPAIRED` variant) [95 % interval], dropped and not held; and the
    variant's native physics steps per second."""
    names = sorted(
        (p.name for p in folder.iterdir() if p.name in VARIANTS or "+" in p.name),
        key=_sort_key,
    )
    hands = [h for h in TABLE_HANDS if (folder / "base" / f"{h}-pd.json").exists()]
    cols = [(h, c) for h in hands for c in ("pd", "guidance", "shipped")]
    lines = [
        "| variant | " + " | ".join(f"{h} {c}" for h, c in cols) + " | steps/s |",
        "|---|" + "---|" * (len(cols) + 1),
    ]
    base = {}
    for name in ["base (4 per object)", *names]:
        folder_name = "base" if name.startswith("base") else name
        cells = []
        for h, c in cols:
            path = folder / folder_name / f"{h}-{c}.json"
            ran = any((folder / folder_name).glob(f"{h}-*.json"))
            if {(name, c), (name, h)} & SKIP and (ran or (name, h) in SKIP):
                cells.append("= base")
                continue
            if not path.exists():
                cells.append("")
                continue
            r = row(path, None if name != "base" else PER_OBJECT)
            if name.startswith("base"):
                base[name, h, c] = r["success"]
            # A paired variant against base's same trials; an unpaired one against all 432.
            against = ("base (4 per object)" if name in UNPAIRED else "base", h, c)
            delta = None if name.startswith("base") else r["success"] - base[against]
            cells.append(
                f"{100 * r['success']:.1f}"
                + (f" ({100 * delta:+.1f})" if delta is not None else "")
                + f" [{100 * r['low']:.0f}-{100 * r['high']:.0f}]"
                + f" {100 * r['dropped']:.0f} / {100 * r['not_held']:.0f}"
            )
        bench_file = folder / folder_name / "bench-mano.json"
        sps = json.loads(bench_file.read_text()) if bench_file.exists() else {}
        rate = sps.get("physics_steps_per_s")
        cells.append(f"{rate:.0f}" if rate and name != "base (4 per object)" else "")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary(folder: pathlib.Path) -> dict:
    """Every cell's numbers (`row`; ``base`` whole and on the variants' trials), for a tracked
    record of the untracked evaluate files."""
    out: dict = {}
    for path in sorted(folder.glob("*/*-*.json")):
        if path.parent.name not in VARIANTS or path.stem.startswith("bench"):
            continue
        out.setdefault(path.parent.name, {})[path.stem] = row(path)
        if path.parent.name == "base":
            out.setdefault("base (first 2)", {})[path.stem] = row(path, PER_OBJECT)
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "_paper_mass":
        return _paper_mass(argv[1:])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("run", "bench"):
        r = sub.add_parser(name)
        r.add_argument("out", type=pathlib.Path)
        r.add_argument("--variants", nargs="+", default=list(VARIANTS))
        r.add_argument("--hands", nargs="+", default=HANDS, choices=TABLE_HANDS)
    t = sub.add_parser("table")
    t.add_argument("folder", type=pathlib.Path)
    t.add_argument("--json", type=pathlib.Path, help="also write every cell's numbers here")
    args = p.parse_args(argv)
    if args.command == "run":
        run(args.out, args.variants, args.hands)
    elif args.command == "bench":
        for hand in args.hands:
            bench(args.out, args.variants, hand)
    else:
        print(table(args.folder))
        if args.json:
            args.json.write_text(json.dumps(summary(args.folder), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
