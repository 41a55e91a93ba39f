"""Per-world objects: K object assets in one scene structure, N worlds in one jitted MJX step.

Route (see `docs/design.md`): compile the scene once per object (same P slots, same hand), pad
each slot's MJX convex-mesh arrays (``model._impl.mesh_convex[i]``) to the same shapes across
the K objects, check that the static (non-array) part of the K ``mjx.Model`` pytrees is
identical, then stack the K models' leaves. A leaf that differs between any two objects is
batched (``in_axes`` 0) and gathered per world; every other leaf is shared (``in_axes`` None).
The mesh arrays are ordinary leaves of the model pytree, so they batch like ``geom_size``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import mujoco
import numpy as np
from mujoco import mjx

from graspxl_jax.errors import SceneError
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.build import Scene


def unread_static_fields(m: mjx.Model) -> dict[str, object]:
    """Object-dependent model fields that MJX's jax step never reads, keyed for `tree_replace`.

    They are the raw mesh data (``mesh_*``, ``nmesh*``: put_model turns it into
    ``_impl.mesh_convex``, which is batched; only ``mjx.ray`` reads the raw data), the MjModel
    size list ``_sizes``, and ``_impl.geom_rbound_hfield`` (height fields only; none here).
    Every world gets object 0's values of these, so they cannot split the static structure.
    """
    names = [f.name for f in dataclasses.fields(m) if f.name.startswith(("mesh_", "nmesh"))]
    out = {n: getattr(m, n) for n in [*names, "_sizes"] if n != "nmesh"}
    out["_impl.geom_rbound_hfield"] = m._impl.geom_rbound_hfield
    return out


@dataclasses.dataclass(frozen=True)
class ObjectBatch:
    """N worlds drawn from K objects, ready for ``jax.vmap(step, in_axes=(in_axes, 0))``.

    Attributes:
      scene: the scene of object 0 (hand, config, index and native model of that object).
      names: ``(K,)`` asset names.
      mj_models: ``(K,)`` native models, one per object (for native oracles and rendering).
      models: an ``mjx.Model`` whose batched leaves have a leading K axis (one row per object);
        shared leaves have no extra axis.
      in_axes: an ``mjx.Model``-shaped pytree of 0 (batched leaf) or None (shared leaf).
      assignment: ``(N,)`` object index of each world.
      model_v: ``models`` with every batched leaf gathered to a leading N axis (world w holds
        object ``assignment[w]``); pass it with ``in_axes`` to ``jax.vmap``.
    """

    scene: Scene
    names: tuple[str, ...]
    mj_models: tuple[mujoco.MjModel, ...] = dataclasses.field(repr=False)
    models: mjx.Model = dataclasses.field(repr=False)
    in_axes: mjx.Model = dataclasses.field(repr=False)
    assignment: np.ndarray
    model_v: mjx.Model = dataclasses.field(repr=False)

    @property
    def n_objects(self) -> int:
        return len(self.names)

    @property
    def n_worlds(self) -> int:
        return len(self.assignment)

    def world_model(self, w: int) -> mjx.Model:
        """The unbatched ``mjx.Model`` of world ``w`` (for single-world runs and checks)."""
        return object_model(self.models, self.in_axes, int(self.assignment[w]))


def object_model(models: mjx.Model, in_axes: mjx.Model, k: int) -> mjx.Model:
    """Select object ``k`` from K-stacked ``models``: an unbatched ``mjx.Model``."""
    return jax.tree.map(lambda x, a: x if a is None else x[k], models, in_axes)


def _pad_rows(x: np.ndarray, n: int, axis: int) -> np.ndarray:
    """Repeat the last entry along ``axis`` up to length ``n`` (harmless for hull data)."""
    width = [(0, 0)] * x.ndim
    width[axis] = (0, n - x.shape[axis])
    return np.pad(x, width, mode="edge")


def _pad_convex(meshes: list[list[mjx.ConvexMesh]]) -> list[list[mjx.ConvexMesh]]:
    """Pad each slot's convex arrays to the largest shapes among the K objects.

    Args:
      meshes: ``meshes[k][i]``: object k's convex data of mesh slot i.

    Returns:
      The same structure, every ``[:][i]`` entry with identical array shapes. Rows are repeated,
      never invented: a repeated vertex, face (padded with its own last vertex, as MJX pads
      faces itself), face normal or edge leaves every support, separating-axis and clipping
      result unchanged.
    """
    out = [list(row) for row in meshes]
    for i in range(len(meshes[0])):
        if meshes[0][i] is None:  # a mesh no collision uses (e.g. a visual hand mesh)
            continue
        col = [jax.tree.map(np.asarray, row[i]) for row in meshes]
        n_vert = max(c.vert.shape[0] for c in col)
        n_face = max(c.face.shape[0] for c in col)
        n_fvert = max(c.face.shape[1] for c in col)
        n_edge = max(c.edge.shape[0] for c in col)
        for k, c in enumerate(col):
            # Back to jax arrays, as put_model makes them: MJX indexes them with tracers.
            out[k][i] = jax.tree.map(
                jax.numpy.asarray,
                mjx.ConvexMesh(
                    vert=_pad_rows(c.vert, n_vert, 0),
                    face=_pad_rows(_pad_rows(c.face, n_fvert, 1), n_face, 0),
                    face_normal=_pad_rows(c.face_normal, n_face, 0),
                    edge=_pad_rows(c.edge, n_edge, 0),
                    edge_face_normal=_pad_rows(c.edge_face_normal, n_edge, 0),
                ),
            )
    return out


def _static_diff(a: mjx.Model, b: mjx.Model) -> list[str]:
    """Names of the static (non-leaf) model fields that differ between ``a`` and ``b``."""
    names = []
    for parent in ("", "opt.", "_impl."):
        obj_a, obj_b = a, b
        for part in filter(None, parent.rstrip(".").split(".")):
            obj_a, obj_b = getattr(obj_a, part), getattr(obj_b, part)
        for f in dataclasses.fields(obj_a):
            va, vb = getattr(obj_a, f.name), getattr(obj_b, f.name)
            if isinstance(va, jax.Array) or dataclasses.is_dataclass(va):
                continue
            if isinstance(va, tuple) and any(isinstance(x, mjx.ConvexMesh) for x in va):
                continue
            if isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
                same = np.shape(va) == np.shape(vb) and np.array_equal(va, vb)
            else:
                same = va == vb
            if not same:
                names.append(parent + f.name)
    return names


def static_structure(model: mjx.Model) -> jax.tree_util.PyTreeDef:
    """The part of ``model`` the compiler specialises on: its pytree structure (static fields,
    leaf shapes aside)."""
    return jax.tree_util.tree_structure(model)


def build_object_batch(
    scene: Scene, assets: Sequence[ObjectAsset], assignment: Sequence[int] | np.ndarray
) -> ObjectBatch:
    """Build the per-world object fields of N worlds drawn from K assets.

    Args:
      scene: any scene of the hand and config to use (its object is ignored).
      assets: the K objects; each must fit the scene's slot (P pieces, V hull vertices).
      assignment: ``(N,)`` object index in ``[0, K)`` of each world.

    Returns:
      The `ObjectBatch`.

    Raises:
      SceneError: no assets, an assignment out of range, an asset that does not fit the slot, or
        objects whose compiled models differ in a static field (the message names the fields).
    """
    if not assets:
        raise SceneError("build_object_batch needs at least one asset")
    assignment = np.asarray(assignment, dtype=np.int32)
    if assignment.ndim != 1 or assignment.size == 0:
        raise SceneError(f"assignment must be a non-empty (N,) array, got {assignment.shape}")
    if assignment.min() < 0 or assignment.max() >= len(assets):
        raise SceneError(
            f"assignment values must lie in [0, {len(assets)}), got "
            f"[{assignment.min()}, {assignment.max()}]"
        )
    scenes = [scene.with_object(a) for a in assets]
    padded = _pad_convex([list(s.mjx_model._impl.mesh_convex) for s in scenes])
    unread = unread_static_fields(scenes[0].mjx_model)
    models = [
        s.mjx_model.tree_replace({**unread, "_impl.mesh_convex": tuple(p)})
        for s, p in zip(scenes, padded, strict=True)
    ]
    for k, m in enumerate(models[1:], start=1):
        diff = _static_diff(models[0], m)
        if diff or static_structure(m) != static_structure(models[0]):
            raise SceneError(
                f"objects {assets[0].name!r} and {assets[k].name!r} compile to different static "
                f"model fields {diff or '(pytree structure)'}; they cannot share one jitted step"
            )
    leaves = [jax.tree.leaves(m) for m in models]
    treedef = jax.tree.structure(models[0])
    stacked, axes = [], []
    for column in zip(*leaves, strict=True):
        first = np.asarray(column[0])
        if all(np.array_equal(first, np.asarray(x)) for x in column[1:]):
            stacked.append(column[0])
            axes.append(None)
        else:
            stacked.append(jax.numpy.stack(column))
            axes.append(0)
    stacked_model = jax.tree.unflatten(treedef, stacked)
    in_axes = jax.tree.unflatten(treedef, axes)
    idx = jax.numpy.asarray(assignment)
    model_v = jax.tree.map(lambda x, a: x if a is None else x[idx], stacked_model, in_axes)
    return ObjectBatch(
        scene=scenes[0],
        names=tuple(a.name for a in assets),
        mj_models=tuple(s.mj_model for s in scenes),
        models=stacked_model,
        in_axes=in_axes,
        assignment=assignment,
        model_v=model_v,
    )
