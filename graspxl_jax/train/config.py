"""The curriculum's chunks: how a run config's ``total_steps`` split into ``ppo.train`` calls.

The run config itself (its schema, overrides and stored form) is `graspxl_jax.config`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from ml_collections import config_dict

from graspxl_jax.errors import GraspXLError


@dataclasses.dataclass(frozen=True)
class Chunk:
    """One ``ppo.train`` call of the curriculum.

    Attributes:
      index: position in the run (0-based).
      phase: env phase (``fixed`` or ``free``).
      start: control steps done before it.
      steps: control steps it trains.
      first_of_phase: the first chunk of its phase (restores from the previous phase).
    """

    index: int
    phase: str
    start: int
    steps: int
    first_of_phase: bool

    @property
    def end(self) -> int:
        return self.start + self.steps


def steps_per_update(cfg: config_dict.ConfigDict) -> int:
    """Control steps per PPO training step (Brax rounds ``num_timesteps`` up to a multiple)."""
    p = cfg.ppo
    return p.batch_size * p.unroll_length * p.num_minibatches * p.action_repeat


def plan_chunks(cfg: config_dict.ConfigDict) -> list[Chunk]:
    """Split ``cfg.total_steps`` into chunks: phase `fixed` first, then phase `free`.

    ``chunk_steps`` is rounded up to a multiple of `steps_per_update` and the total up to a
    whole number of chunks (both recorded in the manifest); ``fixed_fraction`` of the chunks
    (rounded, at least one of each phase when there are two or more) go to phase `fixed`.

    Raises:
      GraspXLError: inconsistent PPO sizes or a non-positive step count.
    """
    p = cfg.ppo
    if (p.batch_size * p.num_minibatches) % p.num_envs:
        raise GraspXLError(
            f"ppo.batch_size * ppo.num_minibatches ({p.batch_size * p.num_minibatches}) must be "
            f"a multiple of ppo.num_envs ({p.num_envs})"
        )
    if cfg.total_steps <= 0 or cfg.curriculum.chunk_steps <= 0:
        raise GraspXLError("total_steps and curriculum.chunk_steps must be positive")
    if cfg.env.plan.enabled and cfg.curriculum.fixed_fraction > 0:
        raise GraspXLError(
            "a grasp-plan run (env.plan.enabled) trains phase free only: "
            "set curriculum.fixed_fraction=0.0"
        )
    if cfg.curriculum.eval_every < 1:
        raise GraspXLError(f"curriculum.eval_every must be >= 1, got {cfg.curriculum.eval_every}")
    unit = steps_per_update(cfg)
    chunk = unit * math.ceil(cfg.curriculum.chunk_steps / unit)
    n = math.ceil(cfg.total_steps / chunk)
    n_fixed = round(n * cfg.curriculum.fixed_fraction)
    if n >= 2:
        n_fixed = min(max(n_fixed, 1), n - 1) if 0 < cfg.curriculum.fixed_fraction < 1 else n_fixed
    phases = ["fixed"] * n_fixed + ["free"] * (n - n_fixed)
    return [
        Chunk(i, ph, i * chunk, chunk, i == 0 or phases[i - 1] != ph) for i, ph in enumerate(phases)
    ]


def evaluates(chunks: list[Chunk], chunk: Chunk, every: int) -> bool:
    """Whether ``chunk`` ends with Brax's eval: every ``every``-th chunk and each phase's last."""
    last_of_phase = chunk.index + 1 == len(chunks) or chunks[chunk.index + 1].phase != chunk.phase
    return last_of_phase or (chunk.index + 1) % every == 0


def chunk_assignment(
    n_objects: int, n_worlds: int, seed: int, chunk: int, per_chunk: int = 0
) -> np.ndarray:
    """``(N,)`` object index of each world in ``chunk``.

    The chunk's objects: all K where K <= ``per_chunk`` (0: no limit), every chunk the same;
    else a window of ``per_chunk`` of a per-run shuffle of the K, the next window in each
    chunk, so that a run sees all of them within ``ceil(K / per_chunk)`` chunks. The worlds
    cycle through the chunk's objects (world *i* gets the *i mod M*-th).
    """
    if per_chunk < 0:
        raise GraspXLError(f"objects.per_chunk must be >= 0, got {per_chunk}")
    if per_chunk == 0 or n_objects <= per_chunk:
        return np.arange(n_worlds) % n_objects
    order = np.random.default_rng(seed).permutation(n_objects)
    start = chunk * per_chunk
    window = order[(start + np.arange(per_chunk)) % n_objects]
    return window[np.arange(n_worlds) % per_chunk]
