"""Record a batch of episodes on device, and replay saved actions through the same program.

`Simulator` holds two jitted functions of one `WorldBatch` and one controller: ``start``
(reset every world to its objective, first frame) and ``advance`` (a ``lax.scan`` of ``chunk``
control steps). ``advance`` takes given actions and a flag: with the flag off, the controller
acts and its actions are recorded; with it on, the given actions are applied instead. Recording
and replay therefore run one compiled program, so a replay on the same device reproduces the
recorded trajectory bit for bit (CPU; see `docs/rollout.md`).

A frame is what the motion keeps of a state: positions, PD targets, contacts per link and the
env metrics; frame 0 is the reset state, frame t the state after control step t.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import State
from tqdm import tqdm

from graspxl_jax.control import Controller
from graspxl_jax.env import WorldBatch, compute_features, static_maps
from graspxl_jax.env.objectives import Objective
from graspxl_jax.evaluate.metrics import RECORD_KEYS

MAX_CHUNK = 30
"""Most control steps per jitted call (one compiled chunk length per episode length)."""

FRAME_METRICS = RECORD_KEYS
"""Env metrics kept in every frame."""


def chunk_length(n_steps: int) -> int:
    """The largest divisor of ``n_steps`` up to `MAX_CHUNK`."""
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    return max(c for c in range(1, min(n_steps, MAX_CHUNK) + 1) if n_steps % c == 0)


def frame_of(env: WorldBatch, state: State, action: jax.Array) -> dict[str, jax.Array]:
    """What a motion keeps of a batched state (N worlds).

    Args:
      env: the batch; state: its state; action: ``(N, U)`` the action that led to it.

    Returns:
      ``qpos (N, nq)``, ``ctrl (N, U)`` (PD targets), ``action (N, U)``, ``wrist_pos (N, 3)``,
      ``wrist_quat (N, 4)`` w,x,y,z, ``object_pos (N, 3)``, ``object_quat (N, 4)``,
      ``midpoint (N, 3)``, ``link_pos (N, L, 3)``, ``contact_graspable`` /
      ``contact_non_graspable`` ``(N, L)`` 0/1, ``force_graspable`` / ``force_non_graspable``
      ``(N, L)`` N, ``reward (N,)`` and every key of `FRAME_METRICS` ``(N,)``.
    """
    base = env.unwrapped
    idx, maps = base.scene.index, static_maps(base.scene.mj_model, base.scene.index)
    max_vel = base.config.physics.max_velocity
    r = jax.vmap(base.physics.readout)(state.pipeline_state)

    def features(readout, obj, objective):
        return compute_features(readout, idx, maps, obj, objective, max_vel)

    f = jax.vmap(features)(r, env.objects, state.info["objective"])
    out = dict(
        qpos=r.qpos,
        ctrl=r.ctrl,
        action=action,
        wrist_pos=r.wrist_pos,
        wrist_quat=r.wrist_quat,
        object_pos=f.object_pos,
        object_quat=f.object_quat,
        midpoint=f.midpoint,
        link_pos=f.link_pos,
        contact_graspable=f.contact_graspable,
        contact_non_graspable=f.contact_non_graspable,
        force_graspable=f.force_graspable,
        force_non_graspable=f.force_non_graspable,
        reward=state.reward,
    )
    out.update({k: state.metrics[k] for k in FRAME_METRICS})
    return out


@dataclasses.dataclass(frozen=True)
class Simulator:
    """Jitted reset and chunked steps of one batch and controller (compiled on first use).

    Attributes:
      env: the batch (N worlds).
      controller: batched state -> ``(N, U)`` actions.
      n_steps: T control steps per episode.
      chunk: steps per jitted call (a divisor of T).
      start: ``(key, objective) -> (state, frame)``.
      advance: ``(state, actions (chunk, N, U), given ()) -> (state, frames)``.
    """

    env: WorldBatch
    controller: Controller
    n_steps: int
    chunk: int
    start: Callable = dataclasses.field(repr=False)
    advance: Callable = dataclasses.field(repr=False)

    def run(
        self,
        objective: Objective,
        seed: int = 0,
        actions: np.ndarray | None = None,
        progress: bool = False,
        on_step: Callable[[int, int], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """One batch of episodes: the controller's (``actions`` None) or replayed actions.

        Args:
          objective: leaves ``(N, ...)``.
          seed: the reset key's seed (kept in ``state.info``; the reset is deterministic).
          actions: ``(T, N, U)`` actions to apply instead of the controller's.
          progress: show a progress bar.
          on_step: called with ``(steps done, T)`` after each chunk (e.g. a page's progress).

        Returns:
          Every key of `frame_of`, time-major NumPy with ``T + 1`` frames (``(T + 1, N, ...)``);
          ``action`` of frame 0 is zeros.
        """
        n, nu = self.env.n_worlds, self.env.action_size
        given = actions is not None
        if given:
            actions = np.asarray(actions, np.float32)
            if actions.shape != (self.n_steps, n, nu):
                raise ValueError(
                    f"actions must be (T, N, U) = {(self.n_steps, n, nu)}, got {actions.shape}"
                )
        else:
            actions = np.zeros((self.n_steps, n, nu), np.float32)
        state, first = self.start(jax.random.PRNGKey(seed), objective)
        parts = [jax.tree.map(lambda x: np.asarray(x)[None], first)]
        flag = jnp.asarray(given)
        bar = tqdm(total=self.n_steps, unit="step", desc="rollout", disable=not progress)
        for i in range(0, self.n_steps, self.chunk):
            state, frames = self.advance(state, jnp.asarray(actions[i : i + self.chunk]), flag)
            parts.append(jax.tree.map(np.asarray, frames))
            bar.update(self.chunk)
            if on_step is not None:
                on_step(i + self.chunk, self.n_steps)
        bar.close()
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def make_simulator(env: WorldBatch, controller: Controller, n_steps: int) -> Simulator:
    """A `Simulator` of ``env`` and ``controller`` for episodes of ``n_steps`` control steps."""
    chunk = chunk_length(n_steps)

    def start(key, objective):
        state = env.reset_to(key, objective)
        return state, frame_of(env, state, jnp.zeros((env.n_worlds, env.action_size)))

    def advance(state, actions, given):
        def body(s, a_given):
            a = jnp.where(given, a_given, controller(s))
            s = env.step(s, a)
            return s, frame_of(env, s, a)

        return jax.lax.scan(body, state, actions)

    return Simulator(env, controller, n_steps, chunk, jax.jit(start), jax.jit(advance))
