"""The open hand against the table, by native MuJoCo's contacts: an independent check of the
objective sampler's `objectives.table_clearance` (used by `bench/objective_clearance.py` and
`tests/test_env_clearance.py`)."""

from __future__ import annotations

import mujoco
import numpy as np

from graspxl_jax.env.objectives import Objective
from graspxl_jax.env.poses import open_pose, wrist_pose
from graspxl_jax.scene.build import Scene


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
