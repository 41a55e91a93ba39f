"""N worlds, each with its own object, in one vmapped env: `WorldBatch` and its object data.

The per-object `mjx.Model` fields come from `graspxl_jax.scene.ObjectBatch`; the per-object
`ObjectData` (points, labels, rest pose, mass) is stacked here the same way. `WorldBatch`
gathers a world's rows of both into a `World` and passes it to the env inside ``jax.vmap``, so
the env itself stays written for one world. `graspxl_jax.env.worlds.build_worlds` builds one.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import Env, State, Wrapper

from graspxl_jax.env.config import episode_steps
from graspxl_jax.env.grasp_env import World
from graspxl_jax.env.objectives import ObjectData, Objective
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.batch import ObjectBatch
from graspxl_jax.scene.build import Scene

SETTLE_SECONDS = (1.0, 8.0)  # the drop settles at least / at most this long (s)
SETTLE_SPEED = (1e-3, 1e-2)  # at rest: object speed below (m/s, rad/s)
SETTLE_TILT = 10.0  # deg: the drop starts tilted by this, so that a pose which cannot take it falls
_rest_cache: dict[tuple[str, str, float], tuple[np.ndarray, np.ndarray]] = {}


def settle_rest_pose(
    mj_model: mujoco.MjModel, scene: Scene, asset: ObjectAsset, impratio: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Drop the object onto the table (hand parked above) and return its rest pose.

    The object settles until it is at rest (`SETTLE_SPEED`, between the `SETTLE_SECONDS`
    bounds): a fixed 1.5 s left the hammers still toppling off their heads, and they then fell
    over in the episode before the hand arrived. The drop starts tilted by `SETTLE_TILT` about
    the horizontal diagonal, so that an object balanced on a small base (a hammer stood on its
    handle's end, which tips over at ~5 degrees and fell at the hand's first touch) lies down
    here; a pose that takes the tilt (a bottle or mug standing, ~25 degrees) rights itself.
    Native MuJoCo, once per asset, hand and ``impratio`` (cached in memory by asset id).
    ``impratio``: the env's (it sets how deep a pyramidal contact settles); None: the model's.

    Returns:
      ``(3,)`` position and ``(4,)`` w,x,y,z orientation of the object frame at rest.
    """
    ratio = float(mj_model.opt.impratio if impratio is None else impratio)
    key = (scene.hand.name, asset.id, ratio)
    if key in _rest_cache:
        return _rest_cache[key]
    mj_model = copy.copy(mj_model)
    mj_model.opt.impratio = ratio
    idx = scene.index
    d = mujoco.MjData(mj_model)
    wz = idx.wrist_qpos_adr[2]
    d.qpos[wz] = d.ctrl[idx.wrist_actuator_ids[2]] = 1.5  # hand far above the table
    half = np.radians(SETTLE_TILT) / 2
    quat = np.array([np.cos(half), np.sin(half) / np.sqrt(2), np.sin(half) / np.sqrt(2), 0.0])
    tilt = np.zeros(9)
    mujoco.mju_quat2Mat(tilt, quat)
    tilt = tilt.reshape(3, 3)
    lowest = min(float((p @ tilt.T)[:, 2].min()) for p in asset.pieces)
    o = idx.object_qpos_adr
    d.qpos[o : o + 3] = [0.0, 0.0, scene.config.table_top - lowest + 0.005]
    d.qpos[o + 3 : o + 7] = quat
    v = idx.object_dof_adr
    block = max(1, round(0.1 / mj_model.opt.timestep))
    while d.time < SETTLE_SECONDS[1]:
        for _ in range(block):
            mujoco.mj_step(mj_model, d)
        lin, ang = np.linalg.norm(d.qvel[v : v + 3]), np.linalg.norm(d.qvel[v + 3 : v + 6])
        if d.time >= SETTLE_SECONDS[0] and lin < SETTLE_SPEED[0] and ang < SETTLE_SPEED[1]:
            break
    pose = d.qpos[o : o + 3].copy(), d.qpos[o + 3 : o + 7].copy()
    _rest_cache[key] = pose
    return pose


def stack_object_data(
    batch: ObjectBatch, assets: Sequence[ObjectAsset], impratio: float | None = None
) -> ObjectData:
    """`ObjectData` of the K assets stacked on a leading axis (``points`` ``(K, N, 3)`` ...),
    rest poses settled at ``impratio`` (the env's; None: the models')."""
    rows = []
    for asset, mj_model in zip(assets, batch.mj_models, strict=True):
        pos, quat = settle_rest_pose(mj_model, batch.scene, asset, impratio)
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


OBJECT_INDEX = "object_index"
"""``state.info`` key: ``(N,)`` int32, the object each world holds."""


class WorldBatch(Wrapper):
    """Vmaps a `GraspEnv` (or a wrapper of one world, e.g. `PlanWrapper`) over N worlds, each
    with its own model fields and object data.

    ``reset`` takes ``(N, 2)`` keys (or one key, split N ways); ``step`` takes ``(N, U)``
    actions.

    The jitted programs hold the K objects' tables (``ObjectBatch.models`` and the stacked
    `ObjectData`, leading axis K), not N per-world copies: every world gathers its object's
    rows by ``state.info["object_index"]``, a runtime value. So the program's size does not
    grow with N (per-world copies closed over as constants made a 512-world step 67 MB of HLO
    text and GPU compiles of minutes).
    """

    def __init__(self, env: Env, batch: ObjectBatch, objects: ObjectData):
        super().__init__(env)
        self._batch = batch
        self._objects_k = objects
        self._treedef = jax.tree.structure(batch.models)
        self._model_leaves = jax.tree.leaves(batch.models)
        self._model_axes = self._treedef.flatten_up_to(batch.in_axes)
        self._objects_v = None  # set by `view`: per-world arrays given as arguments

    def view(self, model_v, objects_v: ObjectData) -> WorldBatch:
        """This batch reading the given per-world arrays instead of its object tables.

        For programs that take the worlds' data as arguments (e.g. sharded over devices, or
        reused across batches of other objects): ``model_v`` is ``ObjectBatch.model_v``-shaped
        (leading axis N where ``in_axes`` is 0; native backend: ``(N,)`` indices into the
        physics' models, see `world_handles`), ``objects_v`` per-world `ObjectData`.
        """
        out = copy.copy(self)
        out._batch = dataclasses.replace(self._batch, model_v=model_v)
        out._objects_v = objects_v
        return out

    @property
    def n_worlds(self) -> int:
        return self._batch.n_worlds

    @property
    def episode_length(self) -> int:
        """Control steps of one episode (`episode_steps` of the env config; Brax PPO's
        ``episode_length``)."""
        return episode_steps(self.env.unwrapped.config)

    def world_handles(self):
        """What `view` takes as ``model_v`` for this batch's own worlds: ``ObjectBatch.model_v``
        (MJX), or the ``(N,)`` object indices (native)."""
        if self.env.unwrapped.backend == "native":
            return jnp.asarray(self.object_index)
        return self._batch.model_v

    @property
    def object_index(self) -> np.ndarray:
        """``(N,)`` object index of each world."""
        return np.asarray(self._batch.assignment, np.int32)

    @property
    def objects(self) -> ObjectData:
        """Per-world `ObjectData`, leading axis N (for host-side use: objective sampling)."""
        if self._objects_v is not None:
            return self._objects_v
        return jax.tree.map(lambda x: x[self.object_index], self._objects_k)

    def world(self, i: jax.Array) -> World:
        """The `World` of object ``i`` (a scalar, traced or not): its physics handle (MJX: the
        ``mjx.Model``; native: ``i`` itself) and its `ObjectData`."""
        obj = jax.tree.map(lambda x: x[i], self._objects_k)
        if self.env.unwrapped.backend == "native":
            return World(jnp.asarray(i, jnp.int32), obj)
        leaves = [
            x if a is None else x[i]
            for x, a in zip(self._model_leaves, self._model_axes, strict=True)
        ]
        return World(jax.tree.unflatten(self._treedef, leaves), obj)

    def _vmapped(self, fn, index: jax.Array, *args) -> State:
        """``fn(*args, world)`` vmapped over the N worlds, each given its own `World`."""
        if self._objects_v is not None:  # a `view`: per-world arrays, no gather
            native = self.env.unwrapped.backend == "native"
            worlds = World(self._batch.model_v, self._objects_v)
            in_axes = (World(0 if native else self._batch.in_axes, 0),) + (0,) * len(args)
            state = jax.vmap(lambda w, *a: fn(*a, w), in_axes=in_axes)(worlds, *args)
        else:
            state = jax.vmap(lambda i, *a: fn(*a, self.world(i)))(index, *args)
        return state.replace(info={**state.info, OBJECT_INDEX: index})

    def _first_index(self, rng: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``(object_index, rng)`` with the index made a runtime value.

        A constant index would let XLA constant-fold every per-world gather of the reset into
        N-sized constants (on the GPU, minutes of "very slow constant folding" at N = 8192);
        tied to the (runtime) keys by an optimization barrier, it cannot be folded.
        """
        return jax.lax.optimization_barrier((jnp.asarray(self.object_index), rng))

    def reset(self, rng: jax.Array) -> State:
        if rng.ndim == 1:
            rng = jax.random.split(rng, self.n_worlds)
        index, rng = self._first_index(rng)
        return self._vmapped(self.env.reset, index, rng)

    def reset_to(self, rng: jax.Array, objective: Objective) -> State:
        """Reset every world to its own objective (leading axis N on every leaf)."""
        if rng.ndim == 1:
            rng = jax.random.split(rng, self.n_worlds)
        index, rng = self._first_index(rng)
        return self._vmapped(self.env.reset_to, index, rng, objective)

    def step(self, state: State, action: jax.Array) -> State:
        return self._vmapped(self.env.step, state.info[OBJECT_INDEX], state, action)
