"""N worlds, each with its own object, in one vmapped env: `WorldBatch` and its object data.

The per-world `mjx.Model` fields come from `graspxl_jax.scene.ObjectBatch`; the per-world
`ObjectData` (points, labels, rest pose, mass) is stacked here the same way. `WorldBatch`
swaps both into the env inside ``jax.vmap``, so the env itself stays written for one world.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import State, Wrapper

from graspxl_jax.env.config import default_config
from graspxl_jax.env.grasp_env import GraspEnv
from graspxl_jax.env.objectives import ObjectData, Objective
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.batch import ObjectBatch, build_object_batch
from graspxl_jax.scene.build import Scene

SETTLE_SECONDS = 1.5
_rest_cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}


def settle_rest_pose(
    mj_model: mujoco.MjModel, scene: Scene, asset: ObjectAsset
) -> tuple[np.ndarray, np.ndarray]:
    """Drop the object onto the table (hand parked above) and return its rest pose.

    Native MuJoCo, once per asset and hand (cached in memory by asset id).

    Returns:
      ``(3,)`` position and ``(4,)`` w,x,y,z orientation of the object frame at rest.
    """
    key = (scene.hand.name, asset.id)
    if key in _rest_cache:
        return _rest_cache[key]
    idx = scene.index
    d = mujoco.MjData(mj_model)
    wz = idx.wrist_qpos_adr[2]
    d.qpos[wz] = d.ctrl[idx.wrist_actuator_ids[2]] = 1.5  # hand far above the table
    lowest = min(float(p[:, 2].min()) for p in asset.pieces)
    o = idx.object_qpos_adr
    d.qpos[o : o + 3] = [0.0, 0.0, scene.config.table_top - lowest + 0.005]
    d.qpos[o + 3 : o + 7] = [1.0, 0.0, 0.0, 0.0]
    for _ in range(int(SETTLE_SECONDS / mj_model.opt.timestep)):
        mujoco.mj_step(mj_model, d)
    pose = d.qpos[o : o + 3].copy(), d.qpos[o + 3 : o + 7].copy()
    _rest_cache[key] = pose
    return pose


def stack_object_data(batch: ObjectBatch, assets: Sequence[ObjectAsset]) -> ObjectData:
    """`ObjectData` of the K assets stacked on a leading axis (``points`` ``(K, N, 3)`` ...)."""
    rows = []
    for asset, mj_model in zip(assets, batch.mj_models, strict=True):
        pos, quat = settle_rest_pose(mj_model, batch.scene, asset)
        rows.append(
            ObjectData(
                points=np.asarray(asset.points, np.float32),
                normals=np.asarray(asset.normals, np.float32),
                graspable=np.asarray(asset.point_graspable, np.float32),
                rest_pos=pos.astype(np.float32),
                rest_quat=quat.astype(np.float32),
                mass=np.float32(asset.mass),
            )
        )
    return jax.tree.map(lambda *x: jnp.asarray(np.stack(x)), *rows)


class WorldBatch(Wrapper):
    """Vmaps a `GraspEnv` over N worlds, each with its own model fields and object data.

    ``reset`` takes ``(N, 2)`` keys (or one key, split N ways); ``step`` takes ``(N, U)``
    actions.
    """

    def __init__(self, env: GraspEnv, batch: ObjectBatch, objects: ObjectData):
        super().__init__(env)
        self._batch = batch
        self._objects_v = jax.tree.map(lambda x: x[jnp.asarray(batch.assignment)], objects)

    @property
    def n_worlds(self) -> int:
        return self._batch.n_worlds

    @property
    def objects(self) -> ObjectData:
        """Per-world `ObjectData`, leading axis N."""
        return self._objects_v

    def _vmapped(self, fn, *args):
        env = self.env.unwrapped

        def one(model, obj, *a):
            env._mjx_model, env._object = model, obj
            return fn(*a)

        in_axes = (self._batch.in_axes, 0) + (0,) * len(args)
        return jax.vmap(one, in_axes=in_axes)(self._batch.model_v, self._objects_v, *args)

    def reset(self, rng: jax.Array) -> State:
        if rng.ndim == 1:
            rng = jax.random.split(rng, self.n_worlds)
        return self._vmapped(self.env.reset, rng)

    def reset_to(self, rng: jax.Array, objective: Objective) -> State:
        """Reset every world to its own objective (leading axis N on every leaf)."""
        if rng.ndim == 1:
            rng = jax.random.split(rng, self.n_worlds)
        return self._vmapped(self.env.reset_to, rng, objective)

    def step(self, state: State, action: jax.Array) -> State:
        return self._vmapped(self.env.step, state, action)


def make_batched_env(
    scene: Scene,
    assets: Sequence[ObjectAsset],
    n_worlds: int,
    config=None,
    assignment: np.ndarray | None = None,
) -> WorldBatch:
    """A `WorldBatch` of ``n_worlds`` worlds cycling through ``assets`` (or ``assignment``)."""
    if assignment is None:
        assignment = np.arange(n_worlds) % len(assets)
    batch = build_object_batch(scene, assets, assignment)
    objects = stack_object_data(batch, assets)
    obj0 = jax.tree.map(lambda x: x[0], objects)
    env = GraspEnv(batch.scene, obj0, config if config is not None else default_config())
    return WorldBatch(env, batch, objects)
