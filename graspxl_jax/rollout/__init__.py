"""Rollouts: grasp one object with K objectives; motion, metrics, video and exports.

``python -m graspxl_jax.rollout`` runs it (see docs/rollout.md); from Python::

    from graspxl_jax.rollout import check_inputs, generate
    result = generate(check_inputs(object_name="mug-0000", num=2), "rollout_out")
"""

from graspxl_jax.rollout.export import export_graspxl, export_meshes, graspxl_sequence, mano_pose
from graspxl_jax.rollout.motion import (
    build_motion,
    held_frames,
    load_motion,
    metrics_summary,
    save_motion,
)
from graspxl_jax.rollout.objectives import UserObjective, parse_vector, rollout_objectives
from graspxl_jax.rollout.run import (
    Inputs,
    RolloutResult,
    build,
    check_inputs,
    generate,
    replay,
    resolve_source,
    simulator_for,
)
from graspxl_jax.rollout.simulate import Simulator, frame_of, make_simulator
from graspxl_jax.rollout.video import render_motion, write_gif, write_mp4

__all__ = [
    "Inputs",
    "RolloutResult",
    "Simulator",
    "UserObjective",
    "build",
    "build_motion",
    "check_inputs",
    "export_graspxl",
    "export_meshes",
    "frame_of",
    "generate",
    "graspxl_sequence",
    "held_frames",
    "load_motion",
    "make_simulator",
    "mano_pose",
    "metrics_summary",
    "parse_vector",
    "render_motion",
    "replay",
    "resolve_source",
    "rollout_objectives",
    "save_motion",
    "simulator_for",
    "write_gif",
    "write_mp4",
]
