"""The two baselines as action functions: "PD" (a static grasp reference reached by PD control)
and "guidance" (zero actions: the env's wrist and finger guidance alone, where a policy starts).

The paper's PD baseline drives the hand's PD controller to a grasp pose found by optimisation
(SynH2R's). Ours is a documented heuristic that needs no optimisation and no training:

- Wrist: the env's objective guidance (toward the target midpoint, heading and roll; during the
  lift steps the target rises) plus a constant wrist residual action of ``press`` metres along
  the heading (at most the env's ``action.wrist_std`` per step): the guidance then settles the
  midpoint that far beyond the target, inside the object, pressing the palm on the surface.
- Fingers: the reference is a *closed pose*. Each finger actuator whose control range is
  lopsided (a flexion-like joint) closes to ``closure`` of the way from the range's near end to
  its far end (the end farther from 0); actuators with a range symmetric about 0 (abduction,
  twist) keep their open-pose target. The fingers stay open while the hand approaches and
  close, as fast as the env's actions allow (``action.finger_std`` per step), once the hand
  midpoint is within ``close_distance`` of the target, or from ``close_latest`` (a fraction of
  the grasp steps) on in any case.

It runs through the same env and metrics as a policy: ``controller(state) -> action``, with
the env's own finger guidance and press off (``guidance.fingers=False``, ``guidance.press=0``;
the baseline closes the fingers and presses itself). The env's finger guidance and press are
this closing rule and press, for a policy's residual to start from.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import State

from graspxl_jax.env.poses import grasp_targets
from graspxl_jax.scene.build import Scene

Controller = Callable[[State], jax.Array]
"""Batched env state -> actions ``(N, U)``."""


@dataclasses.dataclass(frozen=True)
class PDBaseline:
    """Settings of the PD baseline heuristic.

    Attributes:
      closure: fraction of the way from a flexion joint's near range end to its far end.
      press: wrist residual (m) along the heading: the midpoint settles this far past the target
        (capped by the env's ``action.wrist_std``, the most one step's action offsets).
      close_distance: midpoint error (m) below which the fingers close.
      close_latest: fraction of the grasp steps from which they close regardless.
      symmetric_tolerance: a range counts as symmetric when ``|lo + hi| <= tol * (hi - lo)``.
    """

    closure: float = 0.8
    press: float = 0.005
    close_distance: float = 0.03
    close_latest: float = 0.8
    symmetric_tolerance: float = 0.2

    def __post_init__(self):
        if not 0.0 <= self.closure <= 1.0:
            raise ValueError(f"closure must be in [0, 1], got {self.closure}")
        if min(self.press, self.close_distance, self.close_latest) < 0:
            raise ValueError("press, close_distance and close_latest must be >= 0")


def pd_env_config(cfg):
    """``cfg`` (changed in place and returned) for the PD baseline: the env's finger guidance
    and press off, since the baseline closes the fingers and presses itself."""
    cfg.guidance.fingers = False
    cfg.guidance.press = 0.0
    return cfg


def pd_controller(scene: Scene, cfg, baseline: PDBaseline = PDBaseline()) -> Controller:
    """The PD baseline as a batched ``controller(state) -> action`` for a `WorldBatch`.

    Reads the step count ``info["t"]`` ``(N,)``, the PD targets ``info["targets"]`` ``(N, U)``,
    the heading of ``info["objective"]`` and the last step's ``metrics["midpoint_error_cm"]``
    ``(N,)``. Wrist slide actions offset the target by ``press`` along the heading; once
    closing, every closing finger's target moves toward the closed pose at full action.

    Args:
      scene: the env's scene (hand actuators and ranges).
      cfg: the env config (``episode.grasp_steps``, ``action.finger_std``, ``action.wrist_std``),
        with ``guidance.fingers`` and ``guidance.press`` off (`pd_env_config`).
      baseline: the heuristic's settings.

    Raises:
      ValueError: the env's finger guidance or press is on (it would close the fingers or
        press twice).
    """
    if cfg.guidance.fingers:
        raise ValueError(
            "the PD baseline closes the fingers itself: give it an env config with "
            "guidance.fingers=False (control.pd_env_config)"
        )
    if cfg.guidance.press:
        raise ValueError(
            "the PD baseline presses itself: give it an env config with guidance.press=0 "
            "(control.pd_env_config)"
        )
    idx, m = scene.index, scene.mj_model
    fingers = np.asarray(idx.finger_actuator_ids)
    closed, moving = grasp_targets(scene, baseline.closure, baseline.symmetric_tolerance)
    closed = jnp.asarray(closed, jnp.float32)
    moving = jnp.asarray(moving, jnp.float32)
    latest = baseline.close_latest * cfg.episode.grasp_steps
    near_cm = 100.0 * baseline.close_distance
    std, nu = cfg.action.finger_std, int(m.nu)
    slides = np.asarray(idx.wrist_actuator_ids[:3])
    std_wrist = max(cfg.action.wrist_std, 1e-9)

    def controller(state: State) -> jax.Array:
        near = state.metrics["midpoint_error_cm"] < near_cm  # (N,)
        closing = (near | (state.info["t"] >= latest))[:, None]
        target = state.info["targets"][:, fingers]  # (N, A)
        finger = jnp.clip((closed - target) / std, -1.0, 1.0) * moving * closing
        heading = state.info["objective"].heading  # (N, 3)
        if cfg.action.wrist_frame == "hand":  # the palm normal is the hand frame's x
            heading = jnp.zeros_like(heading).at[:, 0].set(1.0)
        push = baseline.press * heading
        wrist = jnp.clip(push / std_wrist, -1.0, 1.0)
        action = jnp.zeros((target.shape[0], nu)).at[:, fingers].set(finger)
        return action.at[:, slides].set(wrist)

    return controller


def guidance_controller(action_size: int) -> Controller:
    """The guidance baseline: zero actions ``(N, action_size)``, so the env's own wrist and finger
    guidance (and press) act alone; what an untrained policy's residual starts from."""

    def controller(state: State) -> jax.Array:
        return jnp.zeros((state.obs.shape[0], action_size))

    return controller
