"""Physics behind one interface: MJX (jitted, any JAX device) or native MuJoCo (CPU threads).

A backend is chosen once, when the env is built (`make_physics`), and the env never knows
which: it calls ``init(world, qpos, ctrl)``, ``step(world, data, ctrl, hold)`` and
``readout(data) -> Readout`` for one world (batched by vmap), where ``world`` is the handle
`graspxl_jax.env.WorldBatch` gives each world (MJX: its ``mjx.Model``; native: its object
index). See docs/design.md, "Physics backends".
"""

from __future__ import annotations

from collections.abc import Sequence

import jax

from graspxl_jax.errors import GraspXLError
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.physics.draw import Draw
from graspxl_jax.physics.mjx_backend import MjxPhysics
from graspxl_jax.physics.native import NativeData, NativePhysics, native_models, usable_cores
from graspxl_jax.physics.readout import Readout, StaticMaps, static_maps
from graspxl_jax.scene.build import Scene

BACKENDS = ("auto", "native", "mjx")
"""Physics backend names (auto: mjx when JAX sees a GPU, native MuJoCo otherwise)."""


def resolve_backend(name: str) -> str:
    """``"mjx"`` or ``"native"`` for a `BACKENDS` name (auto: mjx when JAX sees a GPU).

    Raises:
      GraspXLError: an unknown name.
    """
    if name not in BACKENDS:
        raise GraspXLError(f"backend must be one of {', '.join(BACKENDS)}; got {name!r}")
    if name == "auto":
        return "mjx" if any(d.platform == "gpu" for d in jax.devices()) else "native"
    return name


def make_physics(
    backend: str,
    scene: Scene,
    assets: Sequence[ObjectAsset | None],
    impratio: float,
    n_substeps: int,
    threads: int | None = None,
):
    """The physics of a batch of worlds holding ``assets`` (K objects).

    Args:
      backend: a `BACKENDS` name.
      scene: the compiled scene (any object in its slot).
      assets: the K objects (native: each gets its own model; MJX reads them from the batch).
      impratio: the env's ``impratio``.
      n_substeps: physics steps per control step.
      threads: native rollout threads (None: the usable cores); ignored by MJX.
    """
    backend = resolve_backend(backend)
    if backend == "mjx":
        return MjxPhysics(scene, impratio, n_substeps)
    return NativePhysics(scene, native_models(scene, assets, impratio), n_substeps, threads)


__all__ = [
    "BACKENDS",
    "Draw",
    "MjxPhysics",
    "NativeData",
    "NativePhysics",
    "Readout",
    "StaticMaps",
    "make_physics",
    "native_models",
    "resolve_backend",
    "static_maps",
    "usable_cores",
]
