"""How many objectives put the open hand into the table: at the target pose and at the start.

Reads the objectives an evaluation wrote (``python -m graspxl_jax.evaluate ... --json OUT``:
its ``objectives`` list, world-frame heading, roll and midpoint per trial), places the hand in
its open pose with the wrist where the env puts it (``GraspEnv.reset_to``: the hand midpoint on
the target, or ``--start-distance`` back along the heading), and asks native MuJoCo for the
hand's contacts with the table. The object plays no part. Prints one JSON object: counts per
pose (any hand part, the palm alone), the deepest penetrations, and counts per object.

    python bench/objective_clearance.py EVAL.json [--hand mano] [--start-distance 0.3]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import sys

import jax.numpy as jnp
import numpy as np

with contextlib.redirect_stdout(sys.stderr):  # MJX prints import notes: keep stdout JSON
    from graspxl_jax.bench.clearance import table_penetration
    from graspxl_jax.env.objectives import Objective
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.scene.build import SceneConfig, build_scene


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("eval_json", help="an evaluate --json output")
    p.add_argument("--hand", default="mano")
    p.add_argument("--start-distance", type=float, default=0.3, help="the env's start_distance")
    args = p.parse_args(argv)
    objectives = json.load(open(args.eval_json))["objectives"]
    hand = resolve_hand(args.hand)
    scene = build_scene(hand, hand.build(), SceneConfig(n_pieces=1))
    goals = [
        Objective(*(jnp.asarray(o[k]) for k in ("heading", "roll", "midpoint")), None)
        for o in objectives
    ]
    report: dict = {"objectives": len(objectives), "hand": args.hand}
    for pose, distance in (("target", 0.0), ("start", args.start_distance)):
        depth = np.array([table_penetration(scene, g, distance) for g in goals])
        per_object = collections.Counter(
            o["object"] for o, d in zip(objectives, depth[:, 0], strict=True) if d < 0
        )
        report[pose] = dict(
            any_part=int((depth[:, 0] < 0).sum()),
            palm=int((depth[:, 1] < 0).sum()),
            deepest_cm=[round(100 * float(d), 1) for d in np.sort(depth[:, 0])[:5]],
            per_object=dict(per_object),
        )
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
