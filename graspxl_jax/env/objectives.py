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


def start_clearance(midpoint: jax.Array, frame: jax.Array, start_distance: float) -> jax.Array:
    """Lowest height of the start pose's wrist and rough fingertip reach: ``()`` m.

    The wrist starts at ``midpoint - start_distance * heading``; fingers reach about 0.2 m along
    the hand's +z, the forearm side about 0.1 m along -z.
    """
    wrist = midpoint - start_distance * frame[:, 0]
    z_axis_up = frame[2, 2]
    return jnp.minimum(wrist[2], wrist[2] + jnp.minimum(0.2 * z_axis_up, -0.1 * z_axis_up))


def sample_objective(rng: jax.Array, obj: ObjectData, cfg, table_top: float) -> Objective:
    """The paper's objective heuristics, vectorised over ``cfg.objective.candidates`` tries.

    Heading uniform on the sphere, roll uniform in [0, 2 pi), target midpoint at a graspable
    point facing the hand (moved ``toward_centroid`` toward the graspable centroid). A try is
    valid when the graspable width across the hand is below ``max_width`` and the start pose
    clears the table; the first valid try is kept, else the narrowest one.

    Args:
      rng: PRNG key.
      obj: the world's object.
      cfg: env config (`default_config`).
      table_top: table height (m).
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
        clear = start_clearance(target, frame, cfg.start_distance) - table_top
        valid = (width < oc.max_width) & (clear > oc.min_clearance)
        return target, width, valid

    targets, widths, valid = jax.vmap(one)(headings, rolls, jax.random.split(k_point, m))
    best = jnp.where(valid.any(), jnp.argmax(valid), jnp.argmin(widths))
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
