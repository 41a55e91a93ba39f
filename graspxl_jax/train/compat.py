"""Compatibility with newer JAX: brax 0.14.2's PPO calls ``jax.device_put_replicated``,
which JAX 0.12 removed. `ensure_device_put_replicated` puts a small equivalent back."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def device_put_replicated(x: Any, devices: Sequence[jax.Device]) -> Any:
    """Copy every leaf of ``x`` to each of ``devices``, stacked on a new leading axis.

    Args:
      x: a pytree of arrays or scalars; a leaf of shape ``S`` becomes ``(len(devices), *S)``.
      devices: the devices, one slice each.

    Returns:
      The pytree of global arrays sharded over ``devices`` along axis 0 (what pmap takes).
    """
    if not devices:
        raise ValueError("device_put_replicated needs a non-empty sequence of devices")
    sharding = NamedSharding(Mesh(np.asarray(devices), ("replica",)), PartitionSpec("replica"))

    def one(leaf):
        leaf = jnp.asarray(leaf)
        return jax.device_put(jnp.broadcast_to(leaf[None], (len(devices), *leaf.shape)), sharding)

    return jax.tree.map(one, x)


def ensure_device_put_replicated() -> None:
    """Define ``jax.device_put_replicated`` when this JAX lacks it (no-op otherwise)."""
    if not hasattr(jax, "device_put_replicated"):
        jax.device_put_replicated = device_put_replicated
