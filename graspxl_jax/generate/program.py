"""The device program of one batch: reset and chunked ``lax.scan`` steps, sharded over devices.

Unlike `graspxl_jax.evaluate.rollout`, the batch's object arrays (the per-world ``mjx.Model``
fields and `ObjectData`) are *arguments* of the jitted functions, not constants baked into
them: every batch whose model has the same structure (which leaves are per-world, their
shapes) reuses one compiled program. `Program` holds the two jitted functions of one structure;
`Programs` finds or makes the one for a batch.

Devices: the world axis of every per-world array (model leaves with ``in_axes`` 0, objects,
keys, objectives) is sharded over a 1-D `jax.sharding.Mesh` of the local devices (axis
``"world"``); shared model leaves are replicated. Worlds never interact, so XLA partitions the
program without communication. The batch is padded to a multiple of the device count.
"""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from graspxl_jax.env import WorldBatch
from graspxl_jax.env.objectives import Objective
from graspxl_jax.errors import GraspXLError
from graspxl_jax.evaluate.metrics import STEP_KEYS
from graspxl_jax.generate.canonical import leaf_axes
from graspxl_jax.generate.shards import FRAME_FIELDS
from graspxl_jax.rollout.simulate import chunk_length, frame_of

AXIS = "world"
"""Name of the mesh axis the worlds are sharded over."""


def world_mesh(devices=None) -> Mesh:
    """A 1-D mesh (axis `AXIS`) of ``devices`` (default: every local device)."""
    devices = jax.local_devices() if devices is None else list(devices)
    return Mesh(np.array(devices), (AXIS,))


def padded_worlds(n: int, n_devices: int) -> int:
    """``n`` rounded up to a multiple of ``n_devices``."""
    return -(-n // n_devices) * n_devices


def structure_key(env: WorldBatch) -> tuple:
    """What a compiled program depends on: the model's pytree, which leaves are per world, and
    the number of worlds (leaf shapes are checked by ``jax.jit`` itself)."""
    if env.unwrapped.backend == "native":  # the handles are object indices: one structure
        return "native", env.n_worlds
    batch = env._batch
    flags = tuple(a is not None for a in leaf_axes(batch.model_v, batch.in_axes))
    return jax.tree.structure(batch.model_v), flags, env.n_worlds


def _view(template: WorldBatch, model_v, objects_v) -> WorldBatch:
    """``template`` reading the given (traced) per-world model fields and objects.

    Relies on `WorldBatch` reading ``_batch.model_v`` and ``_objects_v`` on every call; a
    `WorldBatch` laid out otherwise is refused rather than silently run with the first batch's
    objects baked in.
    """
    if hasattr(template, "view"):  # WorldBatch's own (arrays as arguments), where it has one
        return template.view(model_v, objects_v)
    if not hasattr(template, "_objects_v") or not hasattr(template._batch, "model_v"):
        raise GraspXLError(
            "graspxl_jax.env.WorldBatch no longer keeps per-world model_v/_objects_v; "
            "graspxl_jax.generate.program must be updated to its new layout"
        )
    view = copy.copy(template)
    view._batch = dataclasses.replace(template._batch, model_v=model_v)
    view._objects_v = objects_v
    return view


def _kept(frame: dict) -> dict:
    """The frame fields a shard stores, and the step metrics."""
    return {k: frame[k] for k in (*FRAME_FIELDS, *STEP_KEYS)}


class Program:
    """The jitted ``start`` and ``advance`` of one batch structure.

    Args:
      template: a batch of the structure (its arrays are never used, only its layout).
      make: ``make(env, explore) -> controller`` (`graspxl_jax.control.ControllerChoice.make`),
        called while tracing: batched state -> ``(N, U)`` actions, with ``explore`` None (the
        mode) or ``(N, 2)`` traced keys (a later attempt's drawn plans). Its constants must not
        depend on the batch's objects: true of the baselines and of policies.
      n_steps: T control steps per sequence.
      mesh: the devices (`world_mesh`).
    """

    def __init__(self, template: WorldBatch, make, n_steps: int, mesh: Mesh):
        self.n_steps, self.chunk, self.mesh = n_steps, chunk_length(n_steps), mesh
        # Native: the compiled callback steps the template's physics, which takes each
        # batch's models before the batch runs (`run`); the handles are object indices.
        self._native = (
            template.unwrapped.physics if template.unwrapped.backend == "native" else None
        )
        self._in_axes = 0 if self._native else template._batch.in_axes
        zeros = jnp.zeros((template.n_worlds, template.action_size))

        def start(model_v, objects_v, keys, objective):
            env = _view(template, model_v, objects_v)
            state = env.reset_to(keys, objective)
            return state, _kept(frame_of(env, state, zeros))

        def advance(model_v, objects_v, state, explore):
            env = _view(template, model_v, objects_v)
            controller = make(env, explore)  # None: one compile; keys: a second one

            def body(s, _):
                a = controller(s)
                s = env.step(s, a)
                return s, _kept(frame_of(env, s, a))

            return jax.lax.scan(body, state, None, length=self.chunk)

        self._start, self._advance = jax.jit(start), jax.jit(advance)

    def _place(self, env: WorldBatch, keys, objective):
        """The batch's arrays on the devices: world axis sharded, shared leaves replicated."""
        world = NamedSharding(self.mesh, PartitionSpec(AXIS))
        shared = NamedSharding(self.mesh, PartitionSpec())
        model_v = jax.tree.map(
            lambda x, a: jax.device_put(x, shared if a is None else world),
            env.world_handles(),
            self._in_axes,
        )
        per_world = jax.device_put((env.objects, keys, objective), world)
        return model_v, *per_world

    def run(
        self, env: WorldBatch, keys: jax.Array, objective: Objective, explore=None
    ) -> dict[str, np.ndarray]:
        """Roll out every world of ``env`` for T steps.

        Args:
          env: a batch of this program's structure (N worlds).
          keys: ``(N, 2)`` reset keys (kept in ``state.info``).
          objective: leaves ``(N, ...)``.
          explore: None (the controller's mode), or ``(N, 2)`` keys of a later attempt's
            drawn plans (`graspxl_jax.evaluate.objectives.retry_keys`).

        Returns:
          Every key of `FRAME_FIELDS` and `STEP_KEYS`, time-major NumPy ``(T + 1, N, ...)``.
        """
        if self._native is not None:
            self._native.use_models(env.unwrapped.physics.models)
        model_v, objects_v, keys, objective = self._place(env, keys, objective)
        if explore is not None:
            explore = jax.device_put(explore, NamedSharding(self.mesh, PartitionSpec(AXIS)))
        state, first = self._start(model_v, objects_v, keys, objective)
        parts = [first]
        for _ in range(self.n_steps // self.chunk):
            state, frames = self._advance(model_v, objects_v, state, explore)
            parts.append(frames)
        host = [jax.tree.map(np.asarray, p) for p in parts]  # one sync at the end
        out = {k: np.concatenate([host[0][k][None]] + [h[k] for h in host[1:]]) for k in host[0]}
        return out


class Programs:
    """One `Program` per batch structure, made on first use."""

    def __init__(self, make, n_steps: int, mesh: Mesh):
        """``make(env, explore) -> controller``: as `Program`'s."""
        self._make, self.n_steps, self.mesh = make, n_steps, mesh
        self._programs: dict[tuple, Program] = {}

    def __len__(self) -> int:
        return len(self._programs)

    def get(self, env: WorldBatch) -> Program:
        """The program of ``env``'s structure."""
        key = structure_key(env)
        if key not in self._programs:
            self._programs[key] = Program(env, self._make, self.n_steps, self.mesh)
        return self._programs[key]
