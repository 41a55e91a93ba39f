"""Scenes: hand + table + one object slot, and N worlds drawn from K objects (CPU side)."""

from graspxl_jax.scene.batch import ObjectBatch, build_object_batch, object_model
from graspxl_jax.scene.build import Scene, SceneConfig, build_scene
from graspxl_jax.scene.index import SceneIndex

__all__ = [
    "ObjectBatch",
    "Scene",
    "SceneConfig",
    "SceneIndex",
    "build_object_batch",
    "build_scene",
    "object_model",
]
