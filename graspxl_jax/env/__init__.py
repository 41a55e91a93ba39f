"""The GraspXL environment (pure JAX, one world) and its batching wrapper."""

from graspxl_jax.env.batch import WorldBatch, settle_rest_pose, stack_object_data
from graspxl_jax.env.config import (
    PHASES,
    REWARD_SCALES,
    default_config,
    episode_steps,
)
from graspxl_jax.env.features import Features, compute_features, static_maps
from graspxl_jax.env.grasp_env import GraspEnv, World
from graspxl_jax.env.objectives import ObjectData, Objective, make_objective, sample_objective
from graspxl_jax.env.worlds import build_worlds, world_scene

__all__ = [
    "PHASES",
    "REWARD_SCALES",
    "Features",
    "GraspEnv",
    "ObjectData",
    "Objective",
    "World",
    "WorldBatch",
    "build_worlds",
    "compute_features",
    "default_config",
    "episode_steps",
    "make_objective",
    "sample_objective",
    "settle_rest_pose",
    "stack_object_data",
    "static_maps",
    "world_scene",
]
