"""Grasp objectives: sampled with the paper's heuristics (in JAX) or given by a user (checked).

An objective is a heading (mandatory), a wrist roll about it, a target hand midpoint and a
graspable mask over the object's sampled surface points. All in world coordinates at the
object's rest pose.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax import rotations as rot
from graspxl_jax.errors import ObjectiveError


class ObjectData(NamedTuple):
    """One world's object, as the env sees it (arrays, object frame unless noted).

    Attributes:
      points: ``(N, 3)`` surface samples.
      normals: ``(N, 3)`` outward normals.
      graspable: ``(N,)`` float 1/0 default graspable labels.
      rest_pos: ``(3,)`` world position of the object frame when resting on the table.
      rest_quat: ``(4,)`` w,x,y,z world orientation at rest.
      mass: ``()`` kg.
    """

    points: jax.Array
    normals: jax.Array
    graspable: jax.Array
    rest_pos: jax.Array
    rest_quat: jax.Array
    mass: jax.Array


class Objective(NamedTuple):
    """One grasp objective (world frame).

    Attributes:
      heading: ``(3,)`` unit approach direction: the hand's palm normal (+x of its frame).
      roll: ``()`` wrist rotation about the heading (rad), see `rotations.heading_roll_frame`.
      midpoint: ``(3,)`` target hand midpoint.
      graspable: ``(N,)`` float 1/0 mask over the object points.
    """

    heading: jax.Array
    roll: jax.Array
    midpoint: jax.Array
    graspable: jax.Array


def world_points(obj: ObjectData) -> tuple[jax.Array, jax.Array]:
    """Object points and normals at the rest pose, in world: ``(N, 3)``, ``(N, 3)``."""
    r = rot.quat_to_mat(obj.rest_quat)
    return obj.points @ r.T + obj.rest_pos, obj.normals @ r.T


def grasp_width(points: jax.Array, mask: jax.Array, frame: jax.Array) -> jax.Array:
    """Extent of the masked points along the hand's y axis (thumb to fingers): ``()`` m."""
    proj = points @ frame[:, 1]
    big = 1e3
    return jnp.max(jnp.where(mask > 0, proj, -big)) - jnp.min(jnp.where(mask > 0, proj, big))


class HandExtent(NamedTuple):
    """The open hand's collision geometry as spheres, for the table check of objectives.

    Attributes:
      points: ``(K, 3)`` sphere centres in the hand frame (`rotations.heading_roll_frame`),
        relative to the open pose's midpoint (capsule ends, sphere centres, box corners).
      radii: ``(K,)`` sphere radii (0 for box and mesh corners).
      rigid: ``(K,)`` 1 for the palm and the bodies that carry it (forearm), 0 for fingers.
      table_top: ``()`` table height (m).
    """

    points: jax.Array
    radii: jax.Array
    rigid: jax.Array
    table_top: jax.Array


def table_clearance(
    extent: HandExtent, midpoint: jax.Array, frame: jax.Array, distance, rigid_only=False
) -> jax.Array:
    """Height of the open hand's lowest point above the table: ``()`` m (< 0: in the table).

    The hand's midpoint sits ``distance`` back from ``midpoint`` along the heading
    (``frame[:, 0]``). Heights are linear in ``distance``, so along the straight approach the
    lowest clearance is at one of its two ends. ``rigid_only``: the palm and forearm alone.
    """
    centre = midpoint - distance * frame[:, 0]
    z = centre[2] + extent.points @ frame[2] - extent.radii
    if rigid_only:
        z = jnp.where(extent.rigid > 0, z, jnp.inf)
    return jnp.min(z) - extent.table_top


def sample_objective(rng: jax.Array, obj: ObjectData, cfg, extent: HandExtent) -> Objective:
    """The paper's objective heuristics, vectorised over ``cfg.objective.candidates`` tries.

    Heading uniform on the sphere, roll uniform in [0, 2 pi), target midpoint at a graspable
    point facing the hand (moved ``toward_centroid`` toward the graspable centroid). A try is
    valid when the graspable width across the hand is below ``max_width`` and the open hand
    stays ``min_clearance`` above the table at the start pose, its palm (and forearm) also at
    the target pose, so along the straight approach between them. Open fingers may reach into
    the table at the target: they close or bend away on contact, a palm cannot (flat objects,
    a knife on the table, have no try whose open fingers clear it). The first valid try is
    kept; with none, the width-valid try that keeps the hand highest; with no width-valid
    try, the narrowest.

    Args:
      rng: PRNG key.
      obj: the world's object.
      cfg: env config (`default_config`).
      extent: the hand's open-pose geometry and the table height (`GraspEnv.hand_extent`).
    """
    oc = cfg.objective
    m = oc.candidates
    k_head, k_roll, k_point = jax.random.split(rng, 3)
    headings = rot.normalize(jax.random.normal(k_head, (m, 3)))
    rolls = jax.random.uniform(k_roll, (m,), maxval=2 * jnp.pi)
    pts, nrm = world_points(obj)
    mask = obj.graspable
    centroid = (pts * mask[:, None]).sum(0) / jnp.maximum(mask.sum(), 1.0)

    def one(heading, roll, key):
        frame = rot.heading_roll_frame(heading, roll)
        facing = mask * (nrm @ -heading > 0.2)
        logits = jnp.where(facing > 0, 0.0, -jnp.inf)
        logits = jnp.where(facing.sum() > 0, logits, jnp.where(mask > 0, 0.0, -jnp.inf))
        p = pts[jax.random.categorical(key, logits)]
        target = p + oc.toward_centroid * rot.normalize(centroid - p)
        width = grasp_width(pts, mask, frame)
        clear = jnp.minimum(
            table_clearance(extent, target, frame, cfg.episode.start_distance),
            table_clearance(extent, target, frame, 0.0, rigid_only=True),
        )
        return target, width, clear

    targets, widths, clear = jax.vmap(one)(headings, rolls, jax.random.split(k_point, m))
    narrow = widths < oc.max_width
    valid = narrow & (clear > oc.min_clearance)
    highest = jnp.argmax(jnp.where(narrow, clear, -jnp.inf))
    fallback = jnp.where(narrow.any(), highest, jnp.argmin(widths))
    best = jnp.where(valid.any(), jnp.argmax(valid), fallback)
    return Objective(headings[best], rolls[best], targets[best], mask)


def make_objective(
    points_world: np.ndarray,
    graspable: np.ndarray,
    heading,
    roll=None,
    midpoint=None,
    max_midpoint_offset: float = 0.05,
) -> Objective:
    """A user objective, checked on the host with the paper's defaults for what is not given.

    Args:
      points_world: ``(N, 3)`` object surface points at rest, world frame.
      graspable: ``(N,)`` bool/0-1 graspable mask (the user's area, or the asset default).
      heading: ``(3,)`` approach direction (normalised here); mandatory.
      roll: wrist roll (rad); default: the roll whose hand y axis lies along the narrowest
        extent of the graspable points seen along the heading.
      midpoint: ``(3,)`` target midpoint; default: the graspable centroid.
      max_midpoint_offset: a midpoint further than this from every object point is an error.

    Raises:
      ObjectiveError: zero/NaN heading, NaN roll or midpoint, midpoint far off the object, or an
        empty graspable area.
    """
    pts = np.asarray(points_world, np.float32)
    mask = np.asarray(graspable, np.float32).reshape(-1)
    if mask.shape[0] != pts.shape[0]:
        raise ObjectiveError(f"graspable mask has {mask.shape[0]} entries for {len(pts)} points")
    if mask.sum() == 0:
        raise ObjectiveError("the graspable area is empty: select at least one object point")
    h = np.asarray(heading, np.float64).reshape(-1)
    if h.shape != (3,) or not np.isfinite(h).all() or np.linalg.norm(h) < 1e-6:
        raise ObjectiveError(f"heading must be a finite non-zero 3-vector, got {heading!r}")
    h = h / np.linalg.norm(h)
    g = pts[mask > 0]
    if midpoint is None:
        mid = g.mean(axis=0)
    else:
        mid = np.asarray(midpoint, np.float64).reshape(-1)
        if mid.shape != (3,) or not np.isfinite(mid).all():
            raise ObjectiveError(f"midpoint must be a finite 3-vector, got {midpoint!r}")
        gap = np.linalg.norm(pts - mid, axis=1).min()
        if gap > max_midpoint_offset:
            raise ObjectiveError(
                f"midpoint {mid.round(3).tolist()} is {gap * 100:.1f} cm from the object "
                f"(limit {max_midpoint_offset * 100:.0f} cm); give a point on or near its surface"
            )
    if roll is None:
        rolls = np.linspace(0, np.pi, 64, endpoint=False)
        widths = [
            float(grasp_width(g, np.ones(len(g)), rot.heading_roll_frame(jnp.asarray(h), r)))
            for r in rolls
        ]
        roll = float(rolls[int(np.argmin(widths))])
    elif not np.isfinite(roll):
        raise ObjectiveError(f"rotation must be finite, got {roll!r}")
    return Objective(
        jnp.asarray(h, jnp.float32),
        jnp.asarray(roll, jnp.float32),
        jnp.asarray(mid, jnp.float32),
        jnp.asarray(mask),
    )
