"""Which controller drives an episode: a trained policy, the shipped one, or a baseline.

`build` is the one way every command (evaluate, rollout, generate, experiment, app) turns its
arguments into a `ControllerChoice`: the controller's hand, its run config (which the
command's ``--set`` overrides, `graspxl_jax.config.apply_overrides`), the env and scene
configs of that and, once an env exists, its batched ``controller(state) -> action``.

Shipped policies live in ``graspxl_jax/policies/<hand>/``: a run directory or a checkpoint
directory as `graspxl_jax.control.load_policy` reads it. Dropping one there is all it takes
for the rollout (and its defaults) to use it; until then the PD baseline stands in, with a
warning.
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Sequence

from graspxl_jax import config
from graspxl_jax.control.baselines import (
    Controller,
    PDBaseline,
    guidance_controller,
    pd_controller,
    pd_env_config,
)
from graspxl_jax.control.policy import Policy, load_policy, policy_controller
from graspxl_jax.env import WorldBatch
from graspxl_jax.env.plan_env import grasp_plan
from graspxl_jax.errors import CheckpointError, GraspXLError, SceneError
from graspxl_jax.hands import HandSpec, resolve_hand
from graspxl_jax.scene.build import SceneConfig

POLICIES_DIR = pathlib.Path(__file__).resolve().parents[1] / "policies"
"""Where shipped policies live, one folder per hand name."""

LIFT_STEPS = 50
"""Lift steps of an episode (the evaluation protocol's)."""

PD = "pd"
"""The kind (and the rollout CLIs' ``--policy`` value) of the PD baseline."""

GUIDANCE = "guidance"
"""The kind of the guidance baseline (zero actions)."""

POLICY = "policy"
"""The kind of a trained policy."""

KINDS = (POLICY, PD, GUIDANCE)

DEFAULT_HAND = "mano"
"""The hand of a baseline or shipped policy when none is named."""


def shipped_policy_dir(hand: str) -> pathlib.Path:
    """``graspxl_jax/policies/<hand>/`` (it may not exist)."""
    return POLICIES_DIR / hand.rsplit(":", 1)[-1]


@dataclasses.dataclass(frozen=True)
class ControllerChoice:
    """A controller before any env exists (from `build`).

    Attributes:
      kind: one of `KINDS`.
      hand: the hand name the controller acts for (as given: a registered name or
        ``module:ATTR``).
      spec: that hand.
      policy: the loaded policy (kind ``"policy"``), else None.
      baseline: the PD settings (kind ``"pd"``), else None.
      warning: a note for the user (e.g. no shipped policy yet), or None.
    """

    kind: str
    hand: str
    spec: HandSpec
    policy: Policy | None = None
    baseline: PDBaseline | None = None
    warning: str | None = None

    def run_config(self, lift_steps: int = LIFT_STEPS):
        """The run config an episode starts from (a locked copy, for the command's ``--set``):
        the policy's run's, else the hand's defaults (`graspxl_jax.config.train_config`; the
        PD baseline's with finger guidance and press off, `pd_env_config`), with
        ``lift_steps`` lift steps. Its episodes run phase ``free`` (`env_config`)."""
        if self.policy is not None:
            cfg = self.policy.train_config.copy_and_resolve_references()
        else:
            cfg = config.train_config(self.hand)
            if self.kind == PD:
                pd_env_config(cfg.env)
        cfg.env.episode.lift_steps = lift_steps
        return cfg

    def env_config(self, lift_steps: int = LIFT_STEPS):
        """The env config of an episode, phase ``free`` with ``lift_steps`` lift steps: the
        `run_config`'s (`graspxl_jax.config.env_config`)."""
        return config.env_config(self.run_config(lift_steps), "free")

    def configs(
        self, overrides: Sequence[str] = (), lift_steps: int = LIFT_STEPS
    ) -> tuple[object, SceneConfig]:
        """The env config (phase ``free``) and the scene settings of an episode with a
        command's ``--set`` ``overrides``: keys of the `run_config` that a command that does
        not train takes (``env.*``, ``scene.*``, ``reward.free.*``;
        `graspxl_jax.config.apply_overrides`).

        Raises:
          GraspXLError: a bad override (SceneError: a scene setting `SceneConfig` rejects).
        """
        cfg = config.apply_overrides(self.run_config(lift_steps), overrides, phase="free")
        return config.env_config(cfg, "free"), config.scene_config(cfg)

    def scene_config(self, **changes) -> SceneConfig:
        """The scene settings of an episode: the policy's (what its run trained with), else the
        defaults, with ``changes`` set.

        ``n_pieces`` is the objects' piece count, not a setting of the controller. Any other key
        in ``changes`` is an explicit override of the physics a policy trained with (e.g. the
        experiments' ``object_friction=None``, each object's own friction): naming it is the
        only way to evaluate a policy in other physics than its run's.

        Raises:
          SceneError: an unknown key, or a value `SceneConfig` rejects.
        """
        base = config.scene_config(self.run_config())
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(SceneConfig)})
        if unknown:
            raise SceneError(f"unknown scene settings {unknown}")
        return dataclasses.replace(base, **changes)

    @property
    def name(self) -> str:
        """The controller in words: ``policy <folder>``, or ``the <kind> baseline``."""
        return f"policy {self.policy.path}" if self.policy else f"the {self.kind} baseline"

    @property
    def draws_plans(self) -> bool:
        """Whether ``make`` takes ``explore``: a policy that chooses a grasp plan (a plan
        policy, or a closed loop on one), whose later attempts at a trial draw other plans."""
        return self.policy is not None and (self.policy.plans or self.policy.closed_loop)

    def check_attempts(self, attempts: int) -> None:
        """Refuse ``--attempts`` above 1 for a controller that draws no other plan.

        Raises:
          GraspXLError: ``attempts`` > 1 and not `draws_plans`.
        """
        if attempts > 1 and not self.draws_plans:
            raise GraspXLError(
                f"--attempts {attempts}: only a policy that chooses a grasp plan draws another "
                f"one for a retry; {self.name} acts the same every time"
            )

    def make(self, env: WorldBatch, explore=None) -> Controller:
        """The batched controller for ``env``; with ``explore`` (``(N, 2)`` PRNG keys, one per
        world) its plans are drawn from the policy's distribution (`policy_controller`).

        Raises:
          CheckpointError: the policy's observation size is not the env's.
          GraspXLError: ``explore`` for a controller that chooses no plan (`draws_plans`).
        """
        if explore is not None and not self.draws_plans:
            raise GraspXLError(
                f"only a policy that chooses a grasp plan draws others; {self.name} does not"
            )
        if self.kind == GUIDANCE:
            return guidance_controller(env.action_size)
        if self.kind == PD:
            return pd_controller(env.unwrapped.scene, env.unwrapped.config, self.baseline)
        if self.policy.plans:
            return self._plan_controller(env, explore)
        if self.policy.closed_loop:
            return self._closed_loop_controller(env, explore)
        if grasp_plan(env) is not None:
            raise CheckpointError(
                f"policy {self.policy.path} is not a grasp-plan policy; this env's actions "
                "include a plan (plan.enabled): leave it off"
            )
        if env.observation_size != self.policy.observation_size:
            raise CheckpointError(
                f"policy {self.policy.path} takes {self.policy.observation_size} observations; "
                f"this env gives {env.observation_size} (a different hand or env version?)"
            )
        return policy_controller(self.policy)

    def _plan_controller(self, env: WorldBatch, explore=None) -> Controller:
        """A grasp-plan policy's controller, once its sizes are the env's plan's."""
        plan = grasp_plan(env)
        sizes = (plan.plan_observation_size, plan.plan_size) if plan is not None else (0, 0)
        if sizes != (self.policy.observation_size, self.policy.action_size):
            raise CheckpointError(
                f"grasp-plan policy {self.policy.path} takes {self.policy.observation_size} "
                f"observations and gives {self.policy.action_size} plan values; this env has "
                f"{sizes[0]} and {sizes[1]} (plan.enabled off, another hand or env version?)"
            )
        return policy_controller(self.policy, env.action_size, explore)

    def _closed_loop_controller(self, env: WorldBatch, explore=None) -> Controller:
        """A closed-loop policy's controller, once its plan policy's sizes are the env's plan's
        and its own observation the env's."""
        plan, base = grasp_plan(env), self.policy.plan_policy
        sizes = (plan.plan_observation_size, plan.plan_size) if plan is not None else (0, 0)
        if sizes != (base.observation_size, base.action_size):
            raise CheckpointError(
                f"closed-loop policy {self.policy.path}: its plan policy takes "
                f"{base.observation_size} observations and gives {base.action_size} plan "
                f"values; this env has {sizes[0]} and {sizes[1]}"
            )
        if env.observation_size != self.policy.observation_size:
            raise CheckpointError(
                f"policy {self.policy.path} takes {self.policy.observation_size} observations; "
                f"this env gives {env.observation_size} (a different hand or env version?)"
            )
        return policy_controller(self.policy, env.action_size, explore)

    def describe(self) -> dict:
        """JSON-able description (evaluation protocols, metrics.json, a motion's metadata):
        ``controller`` (the kind), plus ``policy`` and ``steps_done`` of a policy or
        ``baseline`` (its settings) of the PD baseline."""
        if self.kind == POLICY:
            return dict(
                controller=POLICY,
                policy=str(self.policy.path),
                steps_done=self.policy.manifest.get("steps_done"),
            )
        if self.kind == PD:
            return dict(controller=PD, baseline=dataclasses.asdict(self.baseline))
        return dict(controller=self.kind)


def _terms(policy: Policy) -> str | None:
    """The note a policy trained on objects with their own terms comes with, or None."""
    if not policy.terms:
        return None
    return f"note: {policy.path} was trained on " + "; ".join(policy.terms)


SHIPPED = "shipped"
"""The CLIs' ``--policy`` value of the hand's shipped policy (`shipped`)."""


def shipped(hand: str | None = None) -> ControllerChoice:
    """The shipped policy of ``hand`` (default `DEFAULT_HAND`), never the PD fallback: what a
    command asked for by name (``--policy shipped``) is what it gets.

    Raises:
      CheckpointError: no shipped policy for the hand, or a broken one.
    """
    hand = hand or DEFAULT_HAND
    folder = shipped_policy_dir(hand)
    if not (folder.is_dir() and any(folder.iterdir())):
        raise CheckpointError(f"no shipped policy for {hand!r} (looked in {folder})")
    return build(POLICY, hand)


def build(
    kind: str = POLICY, hand: str | None = None, policy: str | pathlib.Path | None = None
) -> ControllerChoice:
    """The controller of plain arguments (no env, no compile).

    Args:
      kind: ``"policy"`` (a trained policy), ``"pd"`` (the PD baseline) or ``"guidance"``
        (zero actions).
      hand: the hand name, or ``module:ATTR`` (None: the policy's, else ``"mano"``); a
        policy's must match.
      policy: with kind ``"policy"``: a run or checkpoint directory, or None for the shipped
        policy of the hand (the PD baseline when there is none yet, with a warning). The rollout
        CLIs' ``--policy pd`` is accepted as kind ``"pd"``.

    Raises:
      GraspXLError: an unknown kind, or a policy given to a baseline.
      HandError: an unknown hand (before any policy is read), or a policy trained for another
        hand than ``hand``.
      CheckpointError: a policy directory that is missing or not a policy, or a broken
        shipped policy.
    """
    if kind not in KINDS:
        raise GraspXLError(f"controller kind must be one of {', '.join(KINDS)}; got {kind!r}")
    if kind == POLICY and str(policy) == PD:
        kind, policy = PD, None
    if kind != POLICY and policy is not None:
        raise GraspXLError(f"the {kind} baseline takes no policy (got {policy})")
    if hand is not None:
        resolve_hand(hand)  # an unknown hand fails before a policy is read
    if kind == PD:
        hand = hand or DEFAULT_HAND
        return ControllerChoice(PD, hand, resolve_hand(hand), baseline=PDBaseline())
    if kind == GUIDANCE:
        hand = hand or DEFAULT_HAND
        return ControllerChoice(GUIDANCE, hand, resolve_hand(hand))
    if policy is not None:
        loaded = load_policy(policy, hand)
        return ControllerChoice(
            POLICY, loaded.hand, resolve_hand(loaded.hand), policy=loaded, warning=_terms(loaded)
        )
    hand = hand or DEFAULT_HAND
    shipped = shipped_policy_dir(hand)
    if shipped.is_dir() and any(shipped.iterdir()):
        try:
            loaded = load_policy(shipped, hand)
        except CheckpointError as e:
            raise CheckpointError(f"the shipped policy of {hand!r} is broken: {e}") from None
        return ControllerChoice(
            POLICY, loaded.hand, resolve_hand(loaded.hand), policy=loaded, warning=_terms(loaded)
        )
    warning = (
        f"warning: no shipped policy for hand {hand!r} yet ({shipped} is missing); using the "
        "PD baseline, which does not grasp as a trained policy would (pass --policy DIR)"
    )
    return ControllerChoice(PD, hand, resolve_hand(hand), baseline=PDBaseline(), warning=warning)
