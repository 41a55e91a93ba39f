"""graspxl_jax: GraspXL grasp-motion generation in JAX / MuJoCo MJX.

Data flows one way: ``hands`` / ``objects`` (CPU, MjSpec, trimesh, coacd) -> ``scene``
(compiled once, per-world object fields) -> ``env`` (pure JAX) -> ``train`` (Brax PPO) ->
checkpoints -> ``rollout`` / ``evaluate`` / ``export``.
"""

from graspxl_jax.errors import (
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
