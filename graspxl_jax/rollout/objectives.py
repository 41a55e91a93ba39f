"""The objectives of a rollout: K sampled ones, or the user's, checked before any compile.

A user gives any of heading, rotation (wrist roll) and midpoint; what is not given is sampled
with the paper's heuristics (the same seeded keys as `graspxl_jax.evaluate`: world k of an
object uses trial k's key). A given heading makes every world's objective the user's, with
`graspxl_jax.env.make_objective`'s defaults for roll and midpoint. A given roll or midpoint
without a heading replaces that part of each sampled objective. The graspable area is the
asset's labels (prepare the object with a selector to change them).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from graspxl_jax.env import WorldBatch, make_objective
from graspxl_jax.env.objectives import Objective, world_points
from graspxl_jax.errors import ObjectiveError
from graspxl_jax.evaluate.objectives import sample_objectives, trial_keys


def parse_vector(text: str | None, name: str) -> tuple[float, float, float] | None:
    """``"x,y,z"`` to three finite floats (None passes through).

    Raises:
      ObjectiveError: not three comma-separated finite numbers.
    """
    if text is None:
        return None
    if not isinstance(text, str):
        values = np.asarray(text, np.float64).reshape(-1)
    else:
        try:
            values = np.array([float(x) for x in text.split(",")])
        except ValueError:
            values = np.zeros(0)
    if values.shape != (3,) or not np.isfinite(values).all():
        raise ObjectiveError(f"{name} must be three finite numbers x,y,z, got {text!r}")
    return tuple(float(x) for x in values)


@dataclasses.dataclass(frozen=True)
class UserObjective:
    """What the user fixed of the objectives (None: sampled).

    Attributes:
      heading: ``(3,)`` approach direction (non-zero, not normalised).
      roll: wrist roll about the heading (rad).
      midpoint: ``(3,)`` target hand midpoint, world frame.
    """

    heading: tuple[float, float, float] | None = None
    roll: float | None = None
    midpoint: tuple[float, float, float] | None = None

    def __post_init__(self):
        if self.heading is not None:
            h = np.asarray(self.heading, np.float64)
            if h.shape != (3,) or not np.isfinite(h).all() or np.linalg.norm(h) < 1e-6:
                raise ObjectiveError(
                    f"heading must be a finite non-zero 3-vector, got {self.heading!r}"
                )
        if self.roll is not None and not np.isfinite(self.roll):
            raise ObjectiveError(f"rotation must be a finite number (rad), got {self.roll!r}")
        if self.midpoint is not None:
            m = np.asarray(self.midpoint, np.float64)
            if m.shape != (3,) or not np.isfinite(m).all():
                raise ObjectiveError(f"midpoint must be a finite 3-vector, got {self.midpoint!r}")

    @classmethod
    def from_strings(cls, heading=None, rotation=None, midpoint=None) -> UserObjective:
        """From the CLI's ``--heading x,y,z``, ``--rotation RAD`` and ``--midpoint x,y,z``."""
        roll = None
        if rotation is not None:
            try:
                roll = float(rotation)
            except (TypeError, ValueError):
                raise ObjectiveError(f"rotation must be a number (rad), got {rotation!r}") from None
        return cls(parse_vector(heading, "heading"), roll, parse_vector(midpoint, "midpoint"))


def rollout_objectives(
    env: WorldBatch, asset_id: str, user: UserObjective = UserObjective(), seed: int = 0
) -> Objective:
    """Every world's objective: sampled (``trial_keys(seed, asset_id, k)``) with the user's
    parts in place, or the user's heading in every world.

    Args:
      env: the batch (N worlds, one object).
      asset_id: the object's content id (keys the sampling, as in evaluation).
      user: what the user fixed.
      seed: sampling seed.

    Returns:
      `Objective` with leaves ``(N, ...)``.

    Raises:
      ObjectiveError: a midpoint far from the object, an empty graspable area, ...
    """
    cfg, extent = env.unwrapped.config, env.unwrapped.hand_extent
    n = env.n_worlds
    keys = trial_keys(seed, [asset_id] * n, list(range(n)))
    out = jax.tree.map(np.array, sample_objectives(keys, env.objects, cfg, extent))
    if user.heading is None and user.roll is None and user.midpoint is None:
        return jax.tree.map(jnp.asarray, out)
    for w in range(n):
        obj = jax.tree.map(lambda x, w=w: x[w], env.objects)
        points = np.asarray(world_points(obj)[0])
        mask = np.asarray(obj.graspable)
        if user.heading is not None:
            o = make_objective(points, mask, user.heading, user.roll, user.midpoint)
        else:
            roll = out.roll[w] if user.roll is None else user.roll
            midpoint = out.midpoint[w] if user.midpoint is None else user.midpoint
            o = make_objective(points, mask, out.heading[w], roll, midpoint)
        for name, value in o._asdict().items():
            getattr(out, name)[w] = np.asarray(value)
    return jax.tree.map(jnp.asarray, out)
