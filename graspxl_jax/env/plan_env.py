"""The grasp plan as env layers: `PlanWrapper`, one world with a plan, and `PlanEnv`, one whole
grasp episode as one step, for training a grasp-plan policy.

`PlanWrapper` wraps the per-step `GraspEnv` of one world (`build_worlds` puts it in where
``plan.enabled``). Its action is the residual (the env's ``nu`` values, read at every step),
then the plan (`graspxl_jax.env.plan`, read on the episode's first step). Its reset adds the
plan observation ``state.info["plan_obs"]`` and the zero plan ``state.info["plan"]``; its first
step holds the plan in ``info["plan"]`` and writes the plan's edits into the guidance's
``info["guide"]`` (`plan.plan_guide`), which `GraspEnv` steers by all episode. The residual
slot stays beside the plan: today's plan policies give zeros there, a closed-loop policy
trained on top gives its per-step actions.

`PlanEnv` is the DemoGrasp recipe (arXiv 2509.22149): the policy sees the object and the
objective once (`graspxl_jax.env.plan.plan_observation`), chooses one plan, and the guidance
grasps and lifts with it; the step's reward is the episode's outcome. So PPO learns a one-step
decision (a contextual bandit) instead of 180 steps of residuals whose credit it must assign.
``reset(rng)`` samples every world's objective (the `WorldBatch`'s reset); ``step(state,
plan)`` runs the episode (grasp + hold + lift, zero residual), scores its last step and starts
the next episode with new objectives. Each step is done, so Brax's `EpisodeWrapper` with
``episode_length=1`` (`PlanEnv.episode_length`) and no auto-reset wrapper is all the training
needs (`wrap_for_plan`). `training_env` picks the env PPO trains on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env, State, Wrapper
from brax.envs.wrappers.training import EpisodeWrapper

from graspxl_jax.env.objectives import Objective
from graspxl_jax.env.plan import (
    finger_of_actuators,
    plan_guide,
    plan_observation,
    plan_observation_size,
    plan_size,
    split_plan,
)
from graspxl_jax.env.poses import grasp_targets, open_pose

if TYPE_CHECKING:  # batch.py imports this module
    from graspxl_jax.env.batch import WorldBatch
    from graspxl_jax.env.grasp_env import GraspEnv, World

METRICS = ("success", "contact_ratio", "midpoint_error_cm", "heading_error_rad", "lift")
"""The episode's last-step metrics a plan step reports (``unstable`` too: any step's)."""


def plan_reward(final: dict[str, jax.Array], cfg) -> jax.Array:
    """The plan episode's reward from its last step's metrics (leaves ``(N,)``): success plus
    the ``plan.reward_*`` weights times contact ratio, midpoint error (m), heading error;
    ``plan.reward_unstable`` where the physics blew up (``final["unstable"]`` 1)."""
    p = cfg.plan
    scored = (
        final["success"]
        + p.reward_contact * final["contact_ratio"]
        + p.reward_midpoint * final["midpoint_error_cm"] / 100.0
        + p.reward_heading * final["heading_error_rad"]
    )
    return jnp.where(final["unstable"] > 0, p.reward_unstable, scored)


class PlanWrapper(Wrapper):
    """One `GraspEnv` world with a grasp plan (`WorldBatch` batches it).

    Action ``(nu + P,)``: the residual (``nu``, the env's action, every step), then the plan
    (``P`` = `plan_size`, read on the episode's first step, ``info["t"]`` 0, and held).
    """

    def __init__(self, env: GraspEnv):
        super().__init__(env)
        scene, self._cfg = env.scene, env.config
        self._residual = env.action_size
        self._n_fingers = len(scene.index.fingertip_site_ids)
        fingers = np.asarray(scene.index.finger_actuator_ids)
        _, ctrl0, _ = open_pose(scene)
        _, moving = grasp_targets(scene, self._cfg.guidance.closure)
        full, _ = grasp_targets(scene, 1.0)
        span = np.where(moving, full - ctrl0[fingers], 0.0).astype(np.float32)  # (A,)
        finger_range = scene.mj_model.actuator_ctrlrange[fingers].astype(np.float32)  # (A, 2)
        self._closing = span, finger_of_actuators(scene), finger_range  # `plan_guide`'s

    @property
    def action_size(self) -> int:
        """The residual (the env's action), then the plan."""
        return self._residual + self.plan_size

    @property
    def plan_size(self) -> int:
        """The plan's values (`graspxl_jax.env.plan.plan_size`)."""
        return plan_size(self._n_fingers)

    @property
    def plan_observation_size(self) -> int:
        """What a plan policy sees (`graspxl_jax.env.plan.plan_observation`)."""
        return plan_observation_size(self._cfg)

    def reset(self, rng: jax.Array, world: World | None = None) -> State:
        """The env's reset (a sampled objective) in ``world`` (None: the env's default), with
        the plan observation and no plan yet."""
        world = self.unwrapped.default_world if world is None else world
        return self._start(self.env.reset(rng, world), world)

    def reset_to(self, rng: jax.Array, objective: Objective, world: World | None = None) -> State:
        """The env's reset to ``objective`` in ``world`` (None: the env's default), with the
        plan observation and no plan yet."""
        world = self.unwrapped.default_world if world is None else world
        return self._start(self.env.reset_to(rng, objective, world), world)

    def _start(self, state: State, world: World) -> State:
        """The plan observation (fixed for the episode) and the zero plan into ``info``."""
        table_top = self.unwrapped.hand_extent.table_top
        obs = plan_observation(world.object, state.info["objective"], table_top, self._cfg)
        plan = jnp.zeros(self.plan_size)
        return state.replace(info=dict(state.info, plan_obs=obs, plan=plan))

    def step(self, state: State, action: jax.Array, world: World | None = None) -> State:
        """One control step in ``world`` (None: the env's default) with the residual
        ``action[:nu]``; on the episode's first step the plan ``action[nu:]`` goes into
        ``info["plan"]`` and its edits into ``info["guide"]``."""
        n, cfg = self._residual, self._cfg

        def hold_plan(info: dict) -> dict:
            plan = jnp.clip(action[n:], -1.0, 1.0)
            guide = plan_guide(
                info["guide"], split_plan(plan, self._n_fingers), cfg, *self._closing
            )
            return dict(info, plan=plan, guide=guide)

        info = jax.lax.cond(state.info["t"] == 0, hold_plan, lambda info: info, state.info)
        return self.env.step(state.replace(info=info), action[:n], world)


def grasp_plan(env) -> PlanWrapper | None:
    """The `PlanWrapper` of ``env`` (a `WorldBatch`, a `PlanEnv` or a wrapper of either), or
    None where its worlds have no grasp plan."""
    while env is not None:
        if isinstance(env, PlanWrapper):
            return env
        env = env.batch if isinstance(env, PlanEnv) else getattr(env, "env", None)
    return None


class PlanEnv(Env):
    """A `WorldBatch` of N worlds with a grasp plan (`PlanWrapper`), one episode per step.

    Observation: ``(N, O)`` plan observations; action: ``(N, P)`` plans.
    """

    def __init__(self, batch: WorldBatch):
        plan = grasp_plan(batch)
        if plan is None:
            raise ValueError("PlanEnv needs worlds with a grasp plan (plan.enabled = True)")
        self._batch, self._plan = batch, plan
        self._cfg = batch.unwrapped.config
        self._steps = batch.episode_length
        self._residual = batch.action_size - plan.plan_size

    @property
    def observation_size(self) -> int:
        return self._plan.plan_observation_size

    @property
    def action_size(self) -> int:
        return self._plan.plan_size

    @property
    def episode_length(self) -> int:
        """Steps of one episode as Brax counts them: 1 (the step is a whole grasp episode)."""
        return 1

    @property
    def backend(self) -> str:
        return self._batch.unwrapped.backend

    @property
    def batch(self) -> WorldBatch:
        return self._batch

    @property
    def unwrapped(self):
        return self._batch.unwrapped

    def _start(self, rng: jax.Array, reward, done, metrics, info: dict) -> State:
        """New objectives in every world; ``info``'s other entries (a wrapper's) are kept."""
        keys = jax.vmap(jax.random.split)(rng)  # (N, 2, 2)
        inner = self._batch.reset(keys[:, 1])
        info = dict(info, rng=keys[:, 0])
        return State(inner, inner.info["plan_obs"], reward, done, metrics, info)

    def reset(self, rng: jax.Array) -> State:
        """``rng``: one key (split N ways) or ``(N, 2)``."""
        n = self._batch.n_worlds
        if rng.ndim == 1:
            rng = jax.random.split(rng, n)
        zeros = jnp.zeros(n)
        metrics = {k: zeros for k in (*METRICS, "unstable")}
        return self._start(rng, zeros, zeros, metrics, {})

    def step(self, state: State, action: jax.Array) -> State:
        """Run one episode of every world with its plan ``action`` ``(N, P)``; the next state
        holds new objectives."""
        plan = jnp.clip(action, -1.0, 1.0)
        full = jnp.concatenate([jnp.zeros((plan.shape[0], self._residual)), plan], axis=1)

        def body(carry, _):
            s, unstable = carry
            s = self._batch.step(s, full)
            return (s, jnp.maximum(unstable, s.metrics["unstable"])), None

        inner = state.pipeline_state
        start = (inner, jnp.zeros(plan.shape[0]))
        (inner, unstable), _ = jax.lax.scan(body, start, None, length=self._steps)
        # A world that blew up reports zeros (its NaNs would poison the batch's statistics).
        final = {k: jnp.where(unstable > 0, 0.0, inner.metrics[k]) for k in METRICS}
        final["unstable"] = unstable
        reward = plan_reward(final, self._cfg)
        done = jnp.ones_like(reward)
        metrics = {**state.metrics, **final}  # keys a wrapper added (Brax's eval: reward)
        return self._start(state.info["rng"], reward, done, metrics, state.info)


BASE_PLAN = "base_plan"
"""``state.info`` key of the plan a `ResidualEnv` world holds for its episode."""


class ResidualEnv(Wrapper):
    """A `WorldBatch` with a grasp plan, whose plan a frozen plan policy chooses: the closed
    loop's training env. Per step, like the batch, but its action is the residual alone.

    ``choose(plan_obs) -> plan`` (``(N, O)`` to ``(N, P)``, e.g. a trained plan policy's
    deterministic actions) runs at reset; the episode's plan is kept in
    ``info["base_plan"]`` and given beside the residual at every step (the `PlanWrapper`
    reads it on the episode's first step). A world that Brax's auto-reset restarts from its
    first state gets the same plan again, as it gets the same objective.

    Observation: the batch's ``(N, O)`` per-step observation; action: ``(N, nu)`` residuals,
    acting from control step ``residual_from`` on (`residual_gate`; zero before it).
    """

    def __init__(self, batch: WorldBatch, choose, residual_from: int = 0):
        if grasp_plan(batch) is None:
            raise ValueError("ResidualEnv needs worlds with a grasp plan (plan.enabled = True)")
        super().__init__(batch)
        self._choose = choose
        self._residual = batch.action_size - grasp_plan(batch).plan_size
        self._from = int(residual_from)

    @property
    def action_size(self) -> int:
        return self._residual

    @property
    def episode_length(self) -> int:
        return self.env.episode_length

    def _with_plan(self, state: State) -> State:
        plan = jnp.clip(self._choose(state.info["plan_obs"]), -1.0, 1.0)
        return state.replace(info={**state.info, BASE_PLAN: plan})

    def reset(self, rng: jax.Array) -> State:
        return self._with_plan(self.env.reset(rng))

    def reset_to(self, rng: jax.Array, objective: Objective) -> State:
        return self._with_plan(self.env.reset_to(rng, objective))

    def step(self, state: State, action: jax.Array) -> State:
        plan = state.info[BASE_PLAN]
        action = residual_gate(state, action, self._from)
        out = self.env.step(state, jnp.concatenate([action, plan], axis=1))
        return out.replace(info={**out.info, BASE_PLAN: plan})


def residual_gate(state: State, residual: jax.Array, start: int) -> jax.Array:
    """A closed loop's ``(N, nu)`` residual where the worlds' next control step is ``start`` or
    later (``state.info["t"]``, steps done), zero before it (``closed_loop.residual_from``):
    so that the plan alone forms the grasp and the residual acts in the hold and the lift."""
    if start <= 0:
        return residual
    return jnp.where((state.info["t"] >= start)[:, None], residual, 0.0)


def training_env(batch: WorldBatch, choose=None, residual_from: int = 0) -> Env:
    """The env PPO trains on for ``batch``: with ``choose`` (a frozen plan policy's choice,
    see `ResidualEnv`), a `ResidualEnv` (per step, the residual on top of its plans, from
    control step ``residual_from`` on); else a `PlanEnv` (one episode a step) where its worlds
    have a grasp plan, else the batch itself (one control step a step). Each tells its
    ``episode_length``."""
    if choose is not None:
        return ResidualEnv(batch, choose, residual_from)
    return PlanEnv(batch) if grasp_plan(batch) is not None else batch


def wrap_for_plan(env: Env, episode_length: int, action_repeat: int = 1, randomization_fn=None):
    """Brax PPO's ``wrap_env_fn`` for a `PlanEnv`: Brax's `EpisodeWrapper` of one step (every
    step is done and already holds the next episode's start: no auto-reset)."""
    if randomization_fn is not None:
        raise ValueError("randomization_fn is not supported: the WorldBatch owns the models")
    if episode_length != 1 or action_repeat != 1:
        raise ValueError("a PlanEnv episode is one step (episode_length=1, action_repeat=1)")
    return EpisodeWrapper(env, 1, 1)
