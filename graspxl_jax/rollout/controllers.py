"""Which controller drives a rollout: a trained policy, the shipped one, or the PD baseline.

Shipped policies live in ``graspxl_jax/policies/<hand>/``: a run directory or a checkpoint
directory as `graspxl_jax.evaluate.load_policy` reads it. Dropping one there is all it takes
for the rollout (and its defaults) to use it; until then the PD baseline stands in, with a
warning.
"""

from __future__ import annotations

import dataclasses
import pathlib

from graspxl_jax.env import WorldBatch, default_config
from graspxl_jax.errors import CheckpointError
from graspxl_jax.evaluate.baseline import Controller, PDBaseline, pd_controller, pd_env_config
from graspxl_jax.evaluate.policy import Policy, load_policy, policy_controller

POLICIES_DIR = pathlib.Path(__file__).resolve().parents[1] / "policies"
"""Where shipped policies live, one folder per hand name."""

LIFT_STEPS = 50
"""Lift steps of a rollout episode (the evaluation protocol's)."""

PD = "pd"
"""The ``--policy`` value that selects the PD baseline."""


def shipped_policy_dir(hand: str) -> pathlib.Path:
    """``graspxl_jax/policies/<hand>/`` (it may not exist)."""
    return POLICIES_DIR / hand.rsplit(":", 1)[-1]


@dataclasses.dataclass(frozen=True)
class ControllerChoice:
    """The controller of a rollout, before any env exists.

    Attributes:
      kind: ``"policy"`` or ``"pd"``.
      hand: the hand name the controller acts for.
      policy: the loaded policy (kind ``"policy"``), else None.
      baseline: the PD settings (kind ``"pd"``), else None.
      warning: a note for the user (e.g. no shipped policy yet), or None.
    """

    kind: str
    hand: str
    policy: Policy | None = None
    baseline: PDBaseline | None = None
    warning: str | None = None

    def env_config(self):
        """The env config of a rollout: the policy's env settings (or the defaults, the PD
        baseline's: finger guidance off), phase ``free``, with `LIFT_STEPS` lift steps."""
        if self.policy is not None:
            return self.policy.env_config(LIFT_STEPS)
        cfg = default_config("free")
        cfg.episode.lift_steps = LIFT_STEPS
        return pd_env_config(cfg)

    def make(self, env: WorldBatch) -> Controller:
        """The batched controller for ``env``.

        Raises:
          CheckpointError: the policy's observation size is not the env's.
        """
        if self.policy is None:
            return pd_controller(env.unwrapped.scene, env.unwrapped.config, self.baseline)
        if env.observation_size != self.policy.observation_size:
            raise CheckpointError(
                f"policy {self.policy.path} takes {self.policy.observation_size} observations; "
                f"this env gives {env.observation_size} (a different hand or env version?)"
            )
        return policy_controller(self.policy)

    def describe(self) -> dict:
        """JSON-able description (for metrics.json and the motion's metadata)."""
        if self.policy is None:
            return dict(controller=PD, baseline=dataclasses.asdict(self.baseline))
        return dict(
            controller="policy",
            policy=str(self.policy.path),
            steps_done=self.policy.manifest.get("steps_done"),
        )


def choose_controller(hand: str | None, policy: str | None = None) -> ControllerChoice:
    """Resolve ``--hand`` and ``--policy`` to a controller (no env, no compile).

    Args:
      hand: the hand name (None: the policy's hand, else ``"mano"``).
      policy: a policy directory, `PD`, or None for the shipped policy of the hand (the PD
        baseline when there is none yet, with a warning).

    Raises:
      CheckpointError: a policy directory that is missing or not a policy.
      HandError: a policy trained for another hand than ``hand``.
    """
    if policy == PD:
        hand = hand or "mano"
        return ControllerChoice(PD, hand, baseline=PDBaseline())
    if policy is not None:
        loaded = load_policy(policy, hand)
        return ControllerChoice("policy", loaded.hand, policy=loaded)
    hand = hand or "mano"
    shipped = shipped_policy_dir(hand)
    if shipped.is_dir() and any(shipped.iterdir()):
        try:
            loaded = load_policy(shipped, hand)
        except CheckpointError as e:
            raise CheckpointError(f"the shipped policy of {hand!r} is broken: {e}") from None
        return ControllerChoice("policy", loaded.hand, policy=loaded)
    warning = (
        f"warning: no shipped policy for hand {hand!r} yet ({shipped} is missing); using the "
        "PD baseline, which does not grasp as a trained policy would (pass --policy DIR)"
    )
    return ControllerChoice(PD, hand, baseline=PDBaseline(), warning=warning)
