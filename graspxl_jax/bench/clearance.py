"""How many objectives put the open hand into the table: at the target pose and at the start.

Reads the objectives an evaluation wrote (``python -m graspxl_jax.evaluate ... --json OUT``:
its ``objectives`` list, world-frame heading, roll and midpoint per trial), places the hand in
its open pose with the wrist where the env puts it (``GraspEnv.reset_to``: the hand midpoint on
the target, or ``--start-distance`` back along the heading), and asks native MuJoCo for the
hand's contacts with the table. The object plays no part. Prints one JSON object: counts per
pose (any hand part, the palm alone), the deepest penetrations, and counts per object.

    python -m graspxl_jax.bench clearance EVAL.json [--hand mano] [--start-distance 0.3]

`table_penetration` is the check itself, an independent one of the objective sampler's
`objectives.table_clearance` (also used by `tests/test_env_clearance.py`).
"""

from __future__ import annotations

import collections
import json

import jax.numpy as jnp
import mujoco
import numpy as np

from graspxl_jax.env.config import default_config
from graspxl_jax.env.objectives import Objective
from graspxl_jax.env.poses import open_pose, wrist_pose
from graspxl_jax.env.worlds import world_scene
from graspxl_jax.hands import import_hand
from graspxl_jax.options import Options, frozen, option
from graspxl_jax.scene.build import Scene, SceneConfig


def table_penetration(scene: Scene, objective: Objective, distance: float) -> tuple[float, float]:
    """Deepest hand-table penetration (m, <= 0; 0: no contact) of the open hand, any part and
    the palm (``hand.links[0]``) alone, with its midpoint ``distance`` back from the
    objective's midpoint along the heading (only heading, roll and midpoint are read)."""
    m, ix = scene.mj_model, scene.index
    qpos, _, mid_local = open_pose(scene)
    qpos[np.asarray(ix.wrist_qpos_adr)] = np.asarray(wrist_pose(objective, mid_local, distance))
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    palm = ix.link_body_ids[0]
    any_part, palm_depth = 0.0, 0.0
    for c in d.contact[: d.ncon]:
        if ix.table_geom_id not in (c.geom1, c.geom2):
            continue
        other = c.geom1 if c.geom2 == ix.table_geom_id else c.geom2
        any_part = min(any_part, c.dist)
        if m.geom_bodyid[other] == palm:
            palm_depth = min(palm_depth, c.dist)
    return any_part, palm_depth


@frozen
class ClearanceOptions(Options):
    """``python -m graspxl_jax.bench clearance``'s options."""

    PROG = "python -m graspxl_jax.bench clearance"
    DESCRIPTION = __doc__.split("\n\n")[0]
    eval_json: str = option(positional=True, help="an evaluate --json output")
    hand: str = option("mano", help="hand name or module:ATTR")
    start_distance: float = option(
        default_factory=lambda: default_config("free").episode.start_distance,
        help="the env's episode.start_distance (m)",
    )


def main(argv: list[str] | None = None) -> int:
    args = ClearanceOptions.parse(argv)
    objectives = json.load(open(args.eval_json))["objectives"]
    hand = import_hand(args.hand)
    scene = world_scene(hand, SceneConfig(n_pieces=1))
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
