"""Training: Brax PPO over the GraspXL curriculum, in resumable chunks. See docs/training.md.

``python -m graspxl_jax.train --hand mano`` runs it; `train` is the same from Python.
"""

from graspxl_jax.train.config import Chunk, apply_overrides, env_config, plan_chunks, train_config
from graspxl_jax.train.run import DEFAULT_OBJECTS, load_objects, resolve_hand, train
from graspxl_jax.train.wrappers import AutoResetInfo, wrap_for_training

__all__ = [
    "DEFAULT_OBJECTS",
    "AutoResetInfo",
    "Chunk",
    "apply_overrides",
    "env_config",
    "load_objects",
    "plan_chunks",
    "resolve_hand",
    "train",
    "train_config",
    "wrap_for_training",
]
