"""Trained policies from disk: a run directory, or one checkpoint directory, to a controller.

A policy brings what it was trained with: its run's stored config, read back through
`graspxl_jax.config.read_config` (`Policy.train_config`), from which come its env settings
(`Policy.env_config`) and the physics of its scene (`Policy.scene_config`; a run made before
the ``scene`` section was stored counts at the default `SceneConfig`).
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib

import jax
import jax.numpy as jnp

from graspxl_jax.config import env_config, scene_config
from graspxl_jax.control.baselines import Controller
from graspxl_jax.env.plan_env import residual_gate
from graspxl_jax.errors import CheckpointError
from graspxl_jax.objects import source_terms
from graspxl_jax.scene.build import SceneConfig
from graspxl_jax.train import checkpoint as ckpt

RETRY_STD_SCALE = 0.5
"""The std (times the policy's own) of the plans drawn for an evaluation's later attempts
(docs/evaluation.md, "Attempts"; chosen on validation)."""


@dataclasses.dataclass(frozen=True)
class Policy:
    """A trained policy and what it was trained with.

    Attributes:
      path: its checkpoint directory.
      train_config: the run's config (`graspxl_jax.config.read_config` of its manifest: hand,
        network, env settings, scene).
      observation_size: what the network takes.
      action_size: what it gives.
      params: ``(normalizer, policy, value)`` params.
      manifest: the checkpoint's ``graspxl_manifest.json``.
      plan_policy: a closed-loop policy's grasp-plan policy (the checkpoint's copy,
        ``plan/``), which chooses each episode's plan under its per-step residual; None for
        any other policy.
    """

    path: pathlib.Path
    train_config: object
    observation_size: int
    action_size: int
    params: tuple
    manifest: dict
    plan_policy: Policy | None = None

    @property
    def hand(self) -> str:
        return self.train_config.hand

    @functools.cached_property
    def digest(self) -> str:
        """The sha256 (hex) of its parameters (`graspxl_jax.train.checkpoint.params_digest`):
        whose results an evaluation's resume folder or a dataset holds."""
        return ckpt.params_digest(self.params)

    @property
    def terms(self) -> list[str]:
        """Terms beyond Apache-2.0 that its training objects carry (`source_terms` of the run's
        objects; e.g. non-commercial for the paper's training objects); empty for none."""
        objects = self.manifest.get("identity", {}).get("objects", [])
        return source_terms([o.get("source", "") for o in objects])

    @property
    def verified(self) -> bool:
        """Whether its files were checked against the digests its manifest lists (a
        checkpoint written before the list existed loads unverified, with a warning)."""
        return "files" in self.manifest

    @property
    def plans(self) -> bool:
        """A grasp-plan policy (`graspxl_jax.env.plan_env`): it sees ``info["plan_obs"]`` and
        chooses the plan part of the action, once per episode; the residual is zero."""
        return bool(self.train_config.env.plan.enabled) and self.plan_policy is None

    @property
    def closed_loop(self) -> bool:
        """A per-step residual policy on top of a grasp-plan policy (`plan_policy`)."""
        return self.plan_policy is not None

    def env_config(self, lift_steps: int):
        """The env config of evaluation: the run's env settings, phase ``free``, with lift."""
        cfg = env_config(self.train_config, "free")
        cfg.episode.lift_steps = lift_steps
        return cfg

    @property
    def scene_config(self) -> SceneConfig:
        """The scene settings the run trained with (``n_pieces`` at its default: the objects
        being evaluated give it)."""
        return scene_config(self.train_config)


def load_policy(path: str | pathlib.Path, hand: str | None = None) -> Policy:
    """Load a trained policy with the manifest's hand, config and network settings.

    Args:
      path: a run directory (its latest checkpoint is used) or a checkpoint directory.
      hand: when given, the hand the policy must have been trained for.

    Raises:
      CheckpointError: missing, corrupt or incomplete checkpoint files.
      HandError: the policy was trained for another hand than ``hand``.
    """
    stored = ckpt.read_checkpoint(path, hand)
    chunk, cfg = stored.path, stored.config
    plan = chunk / ckpt.PLAN_DIR
    plan_policy = load_policy(plan, cfg.hand) if plan.is_dir() else None
    if plan_policy is not None and not plan_policy.plans:
        raise CheckpointError(f"{plan} is not a grasp-plan policy")
    return Policy(
        chunk,
        cfg,
        stored.observation_size,
        stored.action_size,
        stored.params,
        stored.manifest,
        plan_policy,
    )


def _stored(policy: Policy) -> ckpt.Stored:
    return ckpt.Stored(
        policy.path,
        policy.manifest,
        policy.train_config,
        policy.observation_size,
        policy.action_size,
        policy.params,
    )


def _actor(policy: Policy):
    """``act(obs) -> action``: the policy's deterministic actions (leading axis N)."""
    return ckpt.deterministic_actor(_stored(policy))


def plan_noise(keys: jax.Array, action_size: int) -> jax.Array:
    """``(N, U)`` standard-normal noise of a plan draw, world i's from ``keys[i]`` alone."""
    return jax.vmap(lambda k: jax.random.normal(k, (action_size,)))(keys)


def _plan_sampler(policy: Policy, keys: jax.Array, std_scale: float):
    """``choose(plan_obs) -> plan``: a draw per world from the plan policy's distribution,
    its std times ``std_scale``; world i's noise comes from ``keys[i]`` alone (`plan_noise`),
    so a world's plan does not depend on the other worlds of its batch."""
    sample = ckpt.sampling_actor(_stored(policy), std_scale)
    noise = plan_noise(keys, policy.action_size)
    return lambda obs: sample(obs, noise)


def policy_controller(
    policy: Policy,
    action_size: int | None = None,
    explore: jax.Array | None = None,
    std_scale: float = RETRY_STD_SCALE,
) -> Controller:
    """The policy's deterministic actions (the mode of its distribution) as a controller.

    A grasp-plan policy's controller gives ``action_size`` values (the env's): zeros for the
    residual, then the plan; a closed-loop policy's, its residual at every step, then the plan
    its `Policy.plan_policy` chooses. The plan is chosen from ``state.info["plan_obs"]`` only
    where an episode starts (``info["t"]`` 0; skipped on steps where none does); later steps
    give the plan the env holds (``info["plan"]``, `graspxl_jax.env.plan_env.PlanWrapper`).

    ``explore``: ``(N, 2)`` PRNG keys, one per world: the plan is then drawn from the plan
    policy's distribution with its std times ``std_scale`` instead of its mode (another
    attempt at a trial, `graspxl_jax.evaluate.protocol.evaluate`'s ``attempts``); the residual
    stays deterministic. Only a policy that chooses a plan takes it.
    """
    act = _actor(policy)
    if not policy.plans and not policy.closed_loop:
        if explore is not None:
            raise ValueError("only a grasp-plan or closed-loop policy draws other plans")
        return lambda state: act(state.obs)
    if action_size is None:
        raise ValueError("a grasp-plan policy's controller needs the env's action_size")
    if explore is not None:
        choose = _plan_sampler(policy.plan_policy or policy, explore, std_scale)
    else:
        choose = _actor(policy.plan_policy) if policy.closed_loop else act

    start = int(policy.train_config.closed_loop.residual_from) if policy.closed_loop else 0

    def plan_controller(state) -> jax.Array:
        held, first = state.info["plan"], state.info["t"] == 0  # (N, P), (N,)

        def pick():
            return jnp.where(first[:, None], choose(state.info["plan_obs"]), held)

        plan = jax.lax.cond(jnp.any(first), pick, lambda: held)
        if policy.closed_loop:
            residual = residual_gate(state, act(state.obs), start)
        else:
            residual = jnp.zeros((plan.shape[0], action_size - plan.shape[1]))
        return jnp.concatenate([residual, plan], axis=1)

    return plan_controller
