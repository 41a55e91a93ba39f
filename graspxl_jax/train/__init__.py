"""Training: Brax PPO over the GraspXL curriculum, in resumable chunks. See docs/training.md.

``python -m graspxl_jax.train --hand mano`` runs it; `train` is the same from Python.
"""

from graspxl_jax.train.config import (
    Chunk,
    apply_overrides,
    config_from_dict,
    env_config,
    plan_chunks,
    train_config,
)
from graspxl_jax.train.run import DEFAULT_OBJECTS, load_objects, train
from graspxl_jax.train.wrappers import AutoResetInfo, wrap_for_training

__all__ = [
    "DEFAULT_OBJECTS",
    "AutoResetInfo",
    "Chunk",
    "apply_overrides",
    "config_from_dict",
    "env_config",
    "load_objects",
    "plan_chunks",
    "train",
    "train_config",
    "wrap_for_training",
]
