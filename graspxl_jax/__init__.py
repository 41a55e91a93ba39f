"""graspxl_jax: GraspXL grasp-motion generation in JAX / MuJoCo MJX.

Data flows one way: ``hands`` / ``objects`` (CPU, MjSpec, trimesh, coacd) -> ``scene``
(compiled once, per-world object fields) -> ``env`` (pure JAX) -> ``train`` (Brax PPO) ->
checkpoints -> ``rollout`` / ``evaluate`` / ``export``.
"""

import os

# Headless rendering by default; must be set before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from graspxl_jax.errors import (  # noqa: E402
    CheckpointError,
    GraspXLError,
    HandError,
    MeshError,
    ObjectiveError,
    SceneError,
)

__version__ = "0.1.0"
__all__ = [
    "CheckpointError",
    "GraspXLError",
    "HandError",
    "MeshError",
    "ObjectiveError",
    "SceneError",
]
