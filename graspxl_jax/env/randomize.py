"""Per-episode randomisation of the object's physics: the env's ``randomize`` group.

An episode whose config asks for it (any range other than 1..1) draws one
`graspxl_jax.physics.Draw` at its reset and keeps it in ``state.info["draw"]``: a factor on the
object's mass and inertia, log-uniform in ``[mass_low, mass_high]`` (as likely halved as
doubled), and one on its pieces' sliding friction, uniform in ``[friction_low,
friction_high]``. Both backends step the world with it (`graspxl_jax.physics.draw`), and the
env's features, rewards and observation read the drawn mass. With every range 1..1 nothing is
drawn and the episode's random stream is the one it was before randomisation existed.

Where a trainer restarts a world's episode from its cached first state (Brax's auto-reset,
`graspxl_jax.train.AutoResetInfo`), the draw restarts with it: a per-step run draws once per
world and reset, a plan run (`graspxl_jax.env.plan_env.PlanEnv`, one episode a step) once per
episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from graspxl_jax.env.objectives import ObjectData
from graspxl_jax.physics import Draw

DRAW = "draw"
"""``state.info`` key of the episode's `Draw` (absent where nothing is drawn)."""


def enabled(cfg) -> bool:
    """Whether the env config ``cfg`` draws anything (a Python bool: decided at trace time;
    the ranges are checked by `graspxl_jax.env.config.check_config`)."""
    r = cfg.randomize
    return (r.mass_low, r.mass_high, r.friction_low, r.friction_high) != (1.0, 1.0, 1.0, 1.0)


def draw(rng: jax.Array, cfg) -> tuple[jax.Array, Draw | None]:
    """``(rng, draw)``: the episode's `Draw` and the key left for the rest of the reset, or
    ``(rng, None)`` (the key untouched) where ``cfg`` draws nothing."""
    if not enabled(cfg):
        return rng, None
    r = cfg.randomize
    rng, k_mass, k_friction = jax.random.split(rng, 3)
    log_mass = jax.random.uniform(
        k_mass, (), minval=jnp.log(r.mass_low), maxval=jnp.log(r.mass_high)
    )
    friction = jax.random.uniform(k_friction, (), minval=r.friction_low, maxval=r.friction_high)
    return rng, Draw(jnp.exp(log_mass), friction)


def drawn_object(obj: ObjectData, draw: Draw | None) -> ObjectData:
    """``obj`` as the episode has it: its mass times the draw's (None: ``obj``)."""
    return obj if draw is None else obj._replace(mass=obj.mass * draw.mass_scale)


def info(draw: Draw | None) -> dict:
    """The ``state.info`` entries of ``draw`` (none where nothing is drawn)."""
    return {} if draw is None else {DRAW: draw}
