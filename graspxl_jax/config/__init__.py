"""The run config: its schema, the one override syntax, and the one reader of stored configs.

`train_config(hand)` is the run config every command addresses (``--set`` through
`apply_overrides`); `env_config` and `scene_config` derive what the env and the scene take;
`read_config` and `read_env_config` read a stored config back through the versioned
migrations (`graspxl_jax.config.stored`). See docs/training.md, "The run config".
"""

from graspxl_jax.config.overrides import apply_overrides, check_overrides
from graspxl_jax.config.schema import (
    CLOSED_LOOP_OVERRIDES,
    HAND_OVERRIDES,
    PLAN_OVERRIDES,
    VERSION,
    closed_loop_config,
    env_config,
    scene_config,
    scene_settings,
    train_config,
)
from graspxl_jax.config.stored import (
    env_record,
    read_config,
    read_env_config,
    read_scene,
    scene_record,
)

__all__ = [
    "CLOSED_LOOP_OVERRIDES",
    "closed_loop_config",
    "HAND_OVERRIDES",
    "PLAN_OVERRIDES",
    "VERSION",
    "apply_overrides",
    "check_overrides",
    "env_config",
    "env_record",
    "read_config",
    "read_env_config",
    "read_scene",
    "scene_config",
    "scene_record",
    "scene_settings",
    "train_config",
]
