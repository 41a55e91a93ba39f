"""`GraspEnv`: the GraspXL task for one world (Playground/Brax contract), batched by wrappers.

``reset(rng) -> State`` samples an objective with the paper's heuristics; ``reset_to(rng,
objective)`` takes a user's. ``step(state, action) -> State`` applies residual PD targets plus
the objective-driven wrist and finger guidance for one 10 ms control step (2 physics steps of
5 ms). Where the guidance steers and how it grasps is the episode's `guidance.Guide` in
``state.info["guide"]``, the objective's own from the reset; a wrapper may edit it
(`graspxl_jax.env.plan_env.PlanWrapper`).
The physics is a backend (`graspxl_jax.physics`: MJX or native MuJoCo) the env never looks
inside: it reads one `Readout` per step. What a world holds is data, a `World` (the backend's
handle of its model and its `ObjectData`), passed to every call: `WorldBatch` gives each world
its own, so that different worlds hold different objects; without one, the env's
``default_world``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env, State

from graspxl_jax.env import guidance, randomize
from graspxl_jax.env.config import check_config, default_config
from graspxl_jax.env.features import Features, compute_features, zero_features
from graspxl_jax.env.objectives import HandExtent, ObjectData, Objective, sample_objective
from graspxl_jax.env.observation import observe
from graspxl_jax.env.poses import grasp_targets, hand_extent, open_pose, wrist_pose
from graspxl_jax.env.rewards import anatomy_cost, reward_terms, scale_terms, step_metrics
from graspxl_jax.physics import MjxPhysics, Readout, static_maps
from graspxl_jax.scene.build import Scene


class World(NamedTuple):
    """What one world holds (a pytree; `WorldBatch` batches it with a leading axis N).

    Attributes:
      model: the physics backend's handle of the world's model (MJX: an ``mjx.Model``;
        native: a ``()`` int32 object index).
      object: the world's `ObjectData`.
    """

    model: Any
    object: ObjectData


class GraspEnv(Env):
    """Grasp one object following one objective, in one world.

    Args:
      scene: the compiled scene (hand, table, object slot).
      obj: the `ObjectData` of the env's ``default_world`` (a `WorldBatch` passes each world
        its own `World`).
      config: `default_config` (or overrides).
      physics: a backend (`graspxl_jax.physics.make_physics`, stepping ``ctrl_dt`` per call);
        None: MJX on ``scene``'s own model.
    """

    def __init__(self, scene: Scene, obj: ObjectData, config=None, physics=None):
        self._scene = scene
        self._index = scene.index
        self._cfg = check_config(config if config is not None else default_config())
        m = scene.mj_model
        self._n_substeps = max(1, round(self._cfg.episode.ctrl_dt / m.opt.timestep))
        if physics is None:
            physics = MjxPhysics(scene, self._cfg.physics.impratio, self._n_substeps)
        self._physics = physics
        self._default_world = World(physics.default_world, obj)
        self._maps = static_maps(m, self._index)
        self._qpos0, self._ctrl0, self._mid_local = open_pose(scene)
        idx = self._index
        self._wrist_act = np.asarray(idx.wrist_actuator_ids)
        self._finger_act = np.asarray(idx.finger_actuator_ids)
        self._finger_range = m.actuator_ctrlrange[self._finger_act].astype(np.float32)
        closed, moving = grasp_targets(scene, self._cfg.guidance.closure)
        self._finger_closed = closed.astype(np.float32), moving.astype(np.float32)  # (A,) each
        self._wrist_range = m.jnt_range[
            [int(np.flatnonzero(m.jnt_qposadr == a)[0]) for a in idx.wrist_qpos_adr]
        ].astype(np.float32)
        names = [m.joint(j).name for j in idx.finger_joint_ids]
        self._twist = np.array([n.endswith("twist") for n in names], np.float32)
        self._abduction = np.array([n.endswith("abd") for n in names], np.float32)
        self._anatomy = scene.hand.anatomy
        self._extent = hand_extent(scene)
        sizes = len(idx.link_body_ids), len(idx.finger_qpos_adr), int(m.nu)
        dummy = self._observe(zero_features(*sizes), obj.mass, jnp.zeros(()), jnp.zeros(()))
        self._obs_size = int(dummy.shape[0])

    # -- contract -------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return self._obs_size

    @property
    def action_size(self) -> int:
        """The actuators' residual (nu)."""
        return int(self._scene.mj_model.nu)

    @property
    def backend(self) -> str:
        """The physics backend: ``"mjx"`` or ``"native"``."""
        return self._physics.name

    @property
    def physics(self):
        return self._physics

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return self._n_substeps

    @property
    def config(self):
        return self._cfg

    @property
    def scene(self) -> Scene:
        return self._scene

    @property
    def hand_extent(self) -> HandExtent:
        """The open hand's geometry and the table height, for `sample_objective`."""
        return self._extent

    @property
    def default_world(self) -> World:
        """The world a call without one runs in (the scene's model, the constructor's object)."""
        return self._default_world

    def reset(self, rng: jax.Array, world: World | None = None) -> State:
        """Sample an objective with the paper's heuristics and start the episode in ``world``
        (None: `default_world`)."""
        world = self._default_world if world is None else world
        rng, key = jax.random.split(rng)
        objective = sample_objective(key, world.object, self._cfg, self._extent)
        return self.reset_to(rng, objective, world)

    def reset_to(self, rng: jax.Array, objective: Objective, world: World | None = None) -> State:
        """Start an episode for a given objective in ``world`` (None: `default_world`): wrist
        30 cm back along the heading, open pose, object at rest."""
        world = self._default_world if world is None else world
        rng, drawn = randomize.draw(rng, self._cfg)  # the episode's object physics, or None
        obj, idx = randomize.drawn_object(world.object, drawn), self._index
        wrist = wrist_pose(objective, self._mid_local, self._cfg.episode.start_distance)
        qpos = jnp.asarray(self._qpos0).at[np.asarray(idx.wrist_qpos_adr)].set(wrist)
        o = idx.object_qpos_adr
        qpos = qpos.at[o : o + 3].set(obj.rest_pos).at[o + 3 : o + 7].set(obj.rest_quat)
        ctrl = jnp.asarray(self._ctrl0).at[self._wrist_act].set(wrist)
        # The hand starts 30 cm away: no hand contacts to read yet.
        data = self._physics.init(world.model, qpos, ctrl, drawn)
        info = dict(
            objective=objective,
            guide=guidance.own_guide(objective, self._finger_closed[0], self._cfg.guidance.press),
            targets=ctrl,
            finger_ref=ctrl[self._finger_act],  # finger guidance's reference (A,)
            closing=jnp.zeros(()),  # 1 once the finger guidance closes
            t=jnp.zeros((), jnp.int32),
            rng=rng,
            **randomize.info(drawn),
        )
        f = self._features(self._physics.readout(data), obj, objective)
        obs = self._observe(f, obj.mass, jnp.zeros(()), jnp.zeros(()))
        reward, terms = self._reward(f, obj.mass, jnp.zeros(3))
        metrics = self._metrics(f, terms)
        return State(data, obs, jnp.zeros(()), jnp.zeros(()), metrics, info)

    def step(self, state: State, action: jax.Array, world: World | None = None) -> State:
        """One control step in ``world`` (None: `default_world`): residual targets + guidance,
        the physics substeps, features, reward."""
        world = self._default_world if world is None else world
        cfg, idx, info, drawn = self._cfg, self._index, state.info, state.info.get(randomize.DRAW)
        obj = randomize.drawn_object(world.object, drawn)
        data = state.pipeline_state
        r = self._physics.readout(data)
        a = jnp.clip(action, -1.0, 1.0)
        objective = info["objective"]
        t = info["t"] + 1

        # Lift: the midpoint target rises after grasp + hold (phase `free`).
        lift = guidance.lift(t, cfg)
        lift_step = lift - guidance.lift(t - 1, cfg)
        up = jnp.array([0.0, 0.0, 1.0])
        goal = objective._replace(midpoint=objective.midpoint + up * lift)
        edits = info["guide"]  # where the guidance steers, how far it closes and presses
        guide = guidance.steered(goal, edits)

        # PD targets: the fingers' and the wrist's guidance plus the policy's residual.
        mid = r.midpoint_sites.mean(0)
        fa, closing, moving = self._finger_act, info["closing"], self._finger_closed[1]
        ref, closing = guidance.finger_guidance(
            cfg, info["finger_ref"], closing, mid, guide.midpoint, t, edits.closed, moving
        )
        prev = info["finger_ref"], info["targets"][fa]
        finger = guidance.finger_targets(cfg, ref, *prev, a[fa], self._finger_range)
        wrist_q = r.qpos[np.asarray(idx.wrist_qpos_adr)]
        wrist = guidance.wrist_targets(
            cfg,
            wrist_q,
            r.wrist_mat,
            r.hinge_axes,
            a[self._wrist_act],
            mid,
            guide,
            lift_step,
            self._wrist_range,
            edits.press,
        )
        ctrl = r.ctrl.at[fa].set(finger).at[self._wrist_act].set(wrist)

        data = self._physics.step(world.model, data, ctrl, cfg.phase == "fixed", drawn)
        f = self._features(self._physics.readout(data), obj, goal)
        reward, terms = self._reward(f, obj.mass, up * lift_step / cfg.episode.ctrl_dt)
        unstable = f.unstable > 0
        displaced = (cfg.phase == "free") & (f.displacement > cfg.episode.displacement_limit)
        done = (unstable | displaced).astype(jnp.float32)
        height = cfg.episode.lift_height
        progress = lift / height if height > 0 else jnp.zeros(())
        obs = jnp.where(unstable, 0.0, self._observe(f, obj.mass, progress, closing))
        reward = jnp.where(unstable, 0.0, reward)
        metrics = self._metrics(f, terms)
        info = dict(info, targets=ctrl, finger_ref=ref, closing=closing, t=t)
        return state.replace(
            pipeline_state=data, obs=obs, reward=reward, done=done, metrics=metrics, info=info
        )

    # -- pieces (thin: the logic is in the pure functions) --------------------------------
    def _features(self, r: Readout, obj: ObjectData, objective: Objective) -> Features:
        max_vel = self._cfg.physics.max_velocity
        return compute_features(r, self._index, self._maps, obj, objective, max_vel)

    def _reward(self, f: Features, mass, goal_vel: jax.Array) -> tuple[jax.Array, dict]:
        anatomy = anatomy_cost(f.finger_q, self._twist, self._abduction) if self._anatomy else 0.0
        tips = jnp.asarray(self._maps.fingertip_link)
        terms = reward_terms(f, mass, tips, self._cfg, jnp.asarray(anatomy), goal_vel)
        return scale_terms(terms, self._cfg.reward.scales)

    def _observe(self, f: Features, mass, lift_progress: jax.Array, closing: jax.Array):
        return observe(self._cfg, f, mass, lift_progress, closing)

    def _metrics(self, f: Features, terms: dict[str, jax.Array]) -> dict[str, jax.Array]:
        return step_metrics(self._cfg, f, terms)
