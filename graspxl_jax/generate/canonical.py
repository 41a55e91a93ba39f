"""One model layout for every batch of a run, so that one compiled program serves them all.

`graspxl_jax.scene.build_object_batch` makes a leaf per-world (``in_axes`` 0) only when the
batch's objects differ in it, and pads each convex-mesh slot to the batch's largest hull: two
batches with other objects get other layouts and, in `graspxl_jax.generate.program`, other
compiles. `Layout` fixes the first from probe objects built once per run (random hulls
of the full vertex budget, and one of them five times larger and rotated): every leaf that
differs between the probes is per-world in every batch (a shared leaf is broadcast), and the
static fields MJX's step never reads (raw mesh data) are the probes' in every batch, so the
batch's first object does not enter the program's key. Mesh shapes are left alone: MJX
concatenates the convex data of the geoms of one collision group and needs their padded
shapes to agree, so only the scene (at ``put_model``) could pad a slot further. Batches whose
objects' hulls pad to other shapes, or that need a leaf the probes share, get one more
compile; still correct.
"""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax.env import WorldBatch
from graspxl_jax.objects.synthetic import synthetic_assets
from graspxl_jax.scene.batch import build_object_batch, unread_static_fields
from graspxl_jax.scene.build import Scene


def leaf_axes(model_v, in_axes) -> list[int | None]:
    """``in_axes`` flattened to one entry per leaf of ``model_v`` (0 or None)."""
    return jax.tree.structure(model_v).flatten_up_to(in_axes)


def probe_assets(n_pieces: int, n_vertices: int):
    """Three unlike objects of the scene's budget (P, P - 1 pieces, and a large one)."""
    a, b = synthetic_assets(2, n_pieces, n_vertices)
    big = dataclasses.replace(
        a,
        id="probe-large",
        pieces=tuple(5.0 * p for p in a.pieces),
        points=5.0 * a.points,
        mass=125.0 * a.mass,
        inertia=3125.0 * np.asarray(a.inertia),
        extents=5.0 * np.asarray(a.extents),
        inertia_quat=np.array([0.9, 0.3, 0.2, 0.1]) / np.linalg.norm([0.9, 0.3, 0.2, 0.1]),
    )
    return [a, b, big]


@dataclasses.dataclass(frozen=True)
class Layout:
    """Which model leaves are per-world in every batch, and the static fields they all share.

    Attributes:
      batched: per-world flag of each leaf of the model (``jax.tree.leaves`` order).
      unread: the model's static fields MJX's step never reads (raw mesh data, sizes), which
        would otherwise carry the batch's first object into the compiled program's key.
    """

    batched: tuple[bool, ...]
    unread: dict = dataclasses.field(repr=False)

    @classmethod
    def of_scene(cls, scene: Scene) -> Layout:
        """The layout of a batch of the probe objects."""
        cfg = scene.config
        probes = probe_assets(cfg.n_pieces, cfg.max_hull_vertices)
        b = build_object_batch(scene, probes, np.arange(len(probes)))
        batched = tuple(a is not None for a in leaf_axes(b.model_v, b.in_axes))
        return cls(batched, unread_static_fields(b.model_v))

    def apply(self, env: WorldBatch) -> WorldBatch:
        """``env`` with this layout where it fits (else unchanged leaves), as a new batch."""
        batch = env._batch
        axes = leaf_axes(batch.model_v, batch.in_axes)
        model_v = batch.model_v.tree_replace(self.unread)
        treedef = jax.tree.structure(model_v)
        leaves = jax.tree.leaves(model_v)
        if len(leaves) != len(self.batched):
            return env
        n = env.n_worlds
        new_leaves, new_axes = [], []
        for x, a, flag in zip(leaves, axes, self.batched, strict=True):
            if flag and a is None:
                x, a = jnp.broadcast_to(x, (n, *x.shape)), 0
            new_leaves.append(x)
            new_axes.append(a)
        model_v = jax.tree.unflatten(treedef, new_leaves)
        in_axes = jax.tree.unflatten(treedef, new_axes)
        out = copy.copy(env)
        out._batch = dataclasses.replace(batch, model_v=model_v, in_axes=in_axes)
        return out
