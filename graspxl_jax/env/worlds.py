"""The one world builder: a hand, objects, N worlds, an env config and a physics choice in,
a `WorldBatch` out. Every command, test and notebook builds its worlds here.

>>> batch = build_worlds(resolve_hand("mano"), assets, 64, default_config("free"))  # doctest: +SKIP

The scene (hand on its wrist, table, object slots) comes from `world_scene`, which builds each
(hand, `SceneConfig`) once per process: batches of the same hand and settings (an evaluation's
batches, a training run's phases, a dataset's batches) share one scene, so their programs share
one model layout.
"""

from __future__ import annotations

import dataclasses
import sys
from collections import OrderedDict
from collections.abc import Sequence

import jax
import numpy as np
from tqdm import tqdm

from graspxl_jax.env.batch import WorldBatch, stack_object_data
from graspxl_jax.env.config import default_config
from graspxl_jax.env.grasp_env import GraspEnv
from graspxl_jax.env.plan_env import PlanWrapper
from graspxl_jax.hands.spec import HandSpec
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.physics import make_physics
from graspxl_jax.scene.batch import build_object_batch
from graspxl_jax.scene.build import Scene, SceneConfig, build_scene, scene_errors

DEFAULT_BACKEND = "auto"
"""The physics every builder call uses unless told: mjx where JAX sees a GPU, else native."""

_SCENES: OrderedDict[tuple, Scene] = OrderedDict()
_KEEP_SCENES = 8  # scenes kept per process (a few hands x settings; each is a compiled model)
_DEFAULT_SCENE = SceneConfig()


def world_scene(hand: HandSpec, config: SceneConfig = _DEFAULT_SCENE) -> Scene:
    """The scene of ``hand`` with ``config``, built once per process (the last few kept).

    Keyed by the hand's fields and its ``build`` function, so two specs of one name that differ
    (a stiffer variant in a test) get their own scenes.

    Raises:
      SceneError: see `graspxl_jax.scene.build_scene`.
    """
    key = (hand, hand.build, config)
    if key in _SCENES:
        _SCENES.move_to_end(key)
        return _SCENES[key]
    scene = build_scene(hand, hand.build(), config)
    _SCENES[key] = scene
    if len(_SCENES) > _KEEP_SCENES:
        _SCENES.popitem(last=False)
    return scene


def fitted_scene_config(config: SceneConfig, assets: Sequence[ObjectAsset]) -> SceneConfig:
    """``config`` with as many piece slots as the largest of ``assets`` needs (the smallest
    scene that holds them all)."""
    return dataclasses.replace(config, n_pieces=max(a.n_pieces for a in assets))


def refused_objects(
    hand: HandSpec,
    config: SceneConfig,
    objects: Sequence[tuple[str, ObjectAsset]],
    progress: bool = False,
) -> tuple[list[int], list[dict]]:
    """Which ``(source, asset)`` pairs MuJoCo (or the slot check) refuses: each asset compiled
    alone in the slot of the hand's scene fitted to all of them (5-60 ms an object: MANO's the
    least, LEAP's meshes the most), so that a caller can leave them out instead of failing a
    whole batch or run on one (``progress``: a bar).

    Returns:
      ``(kept, refused)``: the indices of the pairs that build, and a record per refused one
      (``source``, ``status`` "scene", ``reason``), each also said on stderr.
    """
    assets = [a for _, a in objects]
    scene = world_scene(hand, fitted_scene_config(config, assets))
    errors = scene_errors(scene, assets, progress)
    refused = [dict(source=objects[i][0], status="scene", reason=r) for i, r in errors.items()]
    for d in refused:
        tqdm.write(f"skipped {d['source']}: its scene fails ({d['reason']})", file=sys.stderr)
    return [i for i in range(len(objects)) if i not in errors], refused


def build_worlds(
    hand: HandSpec,
    assets: Sequence[ObjectAsset],
    n_worlds: int,
    config=None,
    *,
    scene: SceneConfig | Scene | None = None,
    assignment: np.ndarray | None = None,
    backend: str = DEFAULT_BACKEND,
    threads: int | None = None,
) -> WorldBatch:
    """N worlds of ``hand`` holding ``assets``: a `WorldBatch` of `GraspEnv` worlds, each in a
    `PlanWrapper` where ``config.plan.enabled``.

    Args:
      hand: the hand.
      assets: the K objects.
      n_worlds: N.
      config: the env config (`graspxl_jax.env.default_config`; None: its defaults).
      scene: a `SceneConfig`, fitted to the assets' piece counts (`fitted_scene_config`; None:
        the defaults), or a `Scene` (`world_scene`) used as it is, for batches that must share
        one program (a dataset's: a fixed number of piece slots).
      assignment: ``(N,)`` object index of each world (None: the worlds cycle through the K).
      backend: a `graspxl_jax.physics.BACKENDS` name.
      threads: the native backend's threads (None: the usable cores).

    Raises:
      SceneError: an asset does not fit the scene; ValueError: ``scene`` is another hand's.
    """
    if isinstance(scene, Scene):
        if scene.hand != hand:
            raise ValueError(f"the scene is {scene.hand.name}'s, the worlds {hand.name}'s")
    else:
        scene = world_scene(hand, fitted_scene_config(scene or SceneConfig(), assets))
    if assignment is None:
        assignment = np.arange(n_worlds) % len(assets)
    batch = build_object_batch(scene, assets, assignment)
    config = config if config is not None else default_config()
    objects = stack_object_data(batch, assets, config.physics.impratio)
    n_substeps = max(1, round(config.episode.ctrl_dt / batch.scene.mj_model.opt.timestep))
    physics = make_physics(
        backend, batch.scene, assets, config.physics.impratio, n_substeps, threads
    )
    env = GraspEnv(batch.scene, jax.tree.map(lambda x: x[0], objects), config, physics)
    if config.plan.enabled:  # the grasp plan: a layer over the per-step env
        env = PlanWrapper(env)
    return WorldBatch(env, batch, objects)
