"""`GraspEnv`: the GraspXL task for one world (Playground/Brax contract), batched by wrappers.

``reset(rng) -> State`` samples an objective with the paper's heuristics; ``reset_to(rng,
objective)`` takes a user's. ``step(state, action) -> State`` applies residual PD targets plus
the objective-driven wrist and finger guidance for one 10 ms control step (2 physics steps of
5 ms).
The physics is a backend (`graspxl_jax.physics`: MJX or native MuJoCo) the env never looks
inside: it reads one `Readout` per step. The env reads ``self._world`` (the backend's handle of
the world's model) and ``self._object`` on every call: `WorldBatch` swaps them per world so
that different worlds hold different objects.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from brax.envs.base import Env, State

from graspxl_jax import rotations as rot
from graspxl_jax.env.config import default_config
from graspxl_jax.env.features import Features, compute_features
from graspxl_jax.env.objectives import HandExtent, ObjectData, Objective, sample_objective
from graspxl_jax.env.rewards import anatomy_cost, reward_terms
from graspxl_jax.hands.spec import HAND_PREFIX
from graspxl_jax.physics import MjxPhysics, Readout, static_maps
from graspxl_jax.scene.build import Scene


def euler_xyz(frame: jax.Array) -> jax.Array:
    """Wrist hinge angles (x, then y, then z, intrinsic) of a rotation ``(3, 3)``: ``(3,)``."""
    b = jnp.arcsin(jnp.clip(frame[0, 2], -1.0, 1.0))
    a = jnp.arctan2(-frame[1, 2], frame[2, 2])
    c = jnp.arctan2(-frame[0, 1], frame[0, 0])
    return jnp.array([a, b, c])


def open_pose(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Open-pose qpos ``(nq,)``, its actuator targets ``(nu,)`` and midpoint in the wrist frame."""
    m = scene.mj_model
    d = mujoco.MjData(m)
    for joint, angle in scene.hand.open_pose:
        d.qpos[m.jnt_qposadr[m.joint(HAND_PREFIX + joint).id]] = angle
    mujoco.mj_forward(m, d)
    mid = d.site_xpos[list(scene.index.midpoint_site_ids)].mean(0)
    return d.qpos.copy(), d.actuator_length.copy(), mid  # wrist at the origin, identity


def closed_pose(ctrlrange: np.ndarray, closure: float, tolerance: float = 0.2):
    """The closed-pose targets of finger actuators from their control ranges.

    Each actuator whose range is lopsided (a flexion-like joint) closes to ``closure`` of the
    way from the range's near end (nearer 0) to its far end; a range symmetric about 0
    (``|lo + hi| <= tolerance * (hi - lo)``: abduction, twist) does not move.

    Args:
      ctrlrange: ``(A, 2)`` low, high.
      closure: fraction of the way from the near end to the far end, in [0, 1].
      tolerance: how lopsided a range must be to close.

    Returns:
      ``(A,)`` closed targets and ``(A,)`` bool: which actuators close (the others hold).
    """
    lo, hi = np.asarray(ctrlrange, np.float64).T
    moving = np.abs(lo + hi) > tolerance * (hi - lo)
    far_is_hi = np.abs(hi) >= np.abs(lo)
    near, far = np.where(far_is_hi, lo, hi), np.where(far_is_hi, hi, lo)
    return near + closure * (far - near), moving


def grasp_targets(
    scene: Scene, closure: float, tolerance: float = 0.2
) -> tuple[np.ndarray, np.ndarray]:
    """The closed-pose targets of the scene's finger actuators: the hand's ``grasp_pose``
    for the joints it names (joint actuators only), `closed_pose`'s range rule for the others.

    Args:
      scene: the scene (its hand and model).
      closure, tolerance: as `closed_pose`.

    Returns:
      ``(A,)`` closed targets and ``(A,)`` bool (which actuators close), in the order of
      ``scene.index.finger_actuator_ids``.
    """
    m = scene.mj_model
    acts = np.asarray(scene.index.finger_actuator_ids)
    closed, moving = closed_pose(m.actuator_ctrlrange[acts], closure, tolerance)
    given = {HAND_PREFIX + joint: angle for joint, angle in scene.hand.grasp_pose}
    for i, a in enumerate(acts):
        if m.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:  # e.g. Shadow's tendons
            continue
        name = m.joint(int(m.actuator_trnid[a, 0])).name
        if name in given:
            lo, hi = m.actuator_ctrlrange[a]
            closed[i], moving[i] = np.clip(given.pop(name), lo, hi), True
    if given:
        raise ValueError(
            f"{scene.hand.name}: grasp_pose names joints no joint actuator drives: {sorted(given)}"
        )
    return closed, moving


def hand_extent(scene: Scene) -> HandExtent:
    """The open hand's colliding geoms as spheres relative to its midpoint (wrist frame =
    hand frame at the open pose), for `objectives.table_clearance`.

    Capsules give their two end spheres, spheres themselves, every other geom (box, mesh,
    cylinder, ellipsoid) the 8 corners of its bounding box with radius 0. Rigid: geoms of the
    palm (``hand.links[0]``) and of the bodies above it.
    """
    m = scene.mj_model
    d = mujoco.MjData(m)
    d.qpos[:], _, mid = open_pose(scene)
    mujoco.mj_forward(m, d)
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    carriers, b = set(), scene.index.link_body_ids[0]
    while b > 0:
        carriers.add(b)
        b = int(m.body_parentid[b])
    points, radii, rigid = [], [], []
    for g in scene.index.hand_geom_ids:
        size, rot_g = m.geom_size[g], d.geom_xmat[g].reshape(3, 3)
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            local, r = np.array([[0, 0, -size[1]], [0, 0, size[1]]]), [size[0]] * 2
        elif m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE:
            local, r = np.zeros((1, 3)), [size[0]]
        else:
            local, r = m.geom_aabb[g, :3] + corners * m.geom_aabb[g, 3:], [0.0] * 8
        points.append(d.geom_xpos[g] + local @ rot_g.T - mid)
        radii += r
        rigid += [float(m.geom_bodyid[g] in carriers)] * len(r)
    return HandExtent(
        jnp.asarray(np.concatenate(points), jnp.float32),
        jnp.asarray(radii, jnp.float32),
        jnp.asarray(rigid, jnp.float32),
        jnp.asarray(scene.config.table_top, jnp.float32),
    )


def wrist_pose(objective: Objective, mid_local, distance) -> jax.Array:
    """The wrist joints ``(6,)`` (slides, hinges) that put the hand at the objective's heading
    and roll with its midpoint ``distance`` back from the target along the heading.

    ``mid_local``: the open pose's midpoint in the wrist frame ``(3,)`` (`open_pose`).
    """
    frame = rot.heading_roll_frame(objective.heading, objective.roll)
    pos = objective.midpoint - distance * objective.heading - frame @ jnp.asarray(mid_local)
    return jnp.concatenate([pos, euler_xyz(frame)])


class GraspEnv(Env):
    """Grasp one object following one objective, in one world.

    Args:
      scene: the compiled scene (hand, table, object slot).
      obj: the default world's `ObjectData` (`WorldBatch` swaps it per world).
      config: `default_config` (or overrides).
      physics: a backend (`graspxl_jax.physics.make_physics`, stepping ``ctrl_dt`` per call);
        None: MJX on ``scene``'s own model.
    """

    def __init__(self, scene: Scene, obj: ObjectData, config=None, physics=None):
        self._scene = scene
        self._index = scene.index
        self._cfg = config if config is not None else default_config()
        frame = self._cfg.wrist_action_frame
        if frame not in ("hand", "world"):
            raise ValueError(f"wrist_action_frame must be 'hand' or 'world', got {frame!r}")
        m = scene.mj_model
        self._n_substeps = max(1, round(self._cfg.ctrl_dt / m.opt.timestep))
        if physics is None:
            physics = MjxPhysics(scene, self._cfg.impratio, self._n_substeps)
        self._physics = physics
        self._world = physics.default_world
        self._object = obj
        self._maps = static_maps(m, self._index)
        self._qpos0, self._ctrl0, self._mid_local = open_pose(scene)
        idx = self._index
        self._wrist_act = np.asarray(idx.wrist_actuator_ids)
        self._finger_act = np.asarray(idx.finger_actuator_ids)
        self._finger_range = m.actuator_ctrlrange[self._finger_act].astype(np.float32)
        closed, moving = grasp_targets(scene, self._cfg.closure)
        self._finger_closed = closed.astype(np.float32)
        self._finger_moving = moving.astype(np.float32)
        self._wrist_range = m.jnt_range[
            [int(np.flatnonzero(m.jnt_qposadr == a)[0]) for a in idx.wrist_qpos_adr]
        ].astype(np.float32)
        names = [m.joint(j).name for j in idx.finger_joint_ids]
        self._twist = np.array([n.endswith("twist") for n in names], np.float32)
        self._abduction = np.array([n.endswith("abd") for n in names], np.float32)
        self._anatomy = scene.hand.anatomy
        self._extent = hand_extent(scene)
        dummy = self._observe(self._dummy_features(), jnp.zeros(()), jnp.zeros(()))
        self._obs_size = int(dummy.shape[0])

    # -- contract -------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return self._obs_size

    @property
    def action_size(self) -> int:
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

    def reset(self, rng: jax.Array) -> State:
        """Sample an objective with the paper's heuristics and start the episode."""
        rng, key = jax.random.split(rng)
        objective = sample_objective(key, self._object, self._cfg, self._extent)
        return self.reset_to(rng, objective)

    def reset_to(self, rng: jax.Array, objective: Objective) -> State:
        """Start an episode for a given objective: wrist 30 cm back along the heading, open
        pose, object at rest."""
        obj, idx = self._object, self._index
        wrist = wrist_pose(objective, self._mid_local, self._cfg.start_distance)
        qpos = jnp.asarray(self._qpos0).at[np.asarray(idx.wrist_qpos_adr)].set(wrist)
        o = idx.object_qpos_adr
        qpos = qpos.at[o : o + 3].set(obj.rest_pos).at[o + 3 : o + 7].set(obj.rest_quat)
        ctrl = jnp.asarray(self._ctrl0).at[self._wrist_act].set(wrist)
        # The hand starts 30 cm away: no hand contacts to read yet.
        data = self._physics.init(self._world, qpos, ctrl)
        info = dict(
            objective=objective,
            targets=ctrl,
            finger_ref=ctrl[self._finger_act],  # finger guidance's reference (A,)
            closing=jnp.zeros(()),  # 1 once the finger guidance closes
            t=jnp.zeros((), jnp.int32),
            rng=rng,
        )
        f = self._features(self._physics.readout(data), objective)
        obs = self._observe(f, jnp.zeros(()), jnp.zeros(()))
        reward, terms = self._reward(f, jnp.zeros(3))
        metrics = self._metrics(f, terms)
        return State(data, obs, jnp.zeros(()), jnp.zeros(()), metrics, info)

    def step(self, state: State, action: jax.Array) -> State:
        """One control step: residual targets + guidance, the physics substeps, features, reward."""
        cfg, idx, info = self._cfg, self._index, state.info
        data = state.pipeline_state
        r = self._physics.readout(data)
        a = jnp.clip(action, -1.0, 1.0)
        objective = info["objective"]
        t = info["t"] + 1

        # Lift: the midpoint target rises after grasp + hold (phase `free`).
        lift = self._lift(t)
        lift_step = lift - self._lift(t - 1)
        up = jnp.array([0.0, 0.0, 1.0])
        goal = objective._replace(midpoint=objective.midpoint + up * lift)

        # Fingers: the guidance's reference plus the accumulated residual (its excess over the
        # range dropped, so that it never winds up).
        mid = r.midpoint_sites.mean(0)
        ref, closing = self._finger_guidance(info, mid, goal, t)
        fa = a[self._finger_act]
        lo, hi = self._finger_range[:, 0], self._finger_range[:, 1]
        residual = info["targets"][self._finger_act] - info["finger_ref"]
        finger = jnp.clip(ref + residual + fa * cfg.action_std_finger, lo, hi)

        # Wrist: current joints + guidance + this step's residual (not accumulated: a constant
        # action offsets the settled midpoint by action x std; the original's scheme), its
        # translation in the hand frame (`wrist_action_frame`) or the slides' own. Without
        # guidance (ablation) the lift still raises the target, by its per-step increment.
        wrist_q = r.qpos[np.asarray(idx.wrist_qpos_adr)]
        residual = a[self._wrist_act] * cfg.action_std_wrist
        if cfg.wrist_action_frame == "hand":  # the frame of the observation's vectors
            residual = residual.at[:3].set(r.wrist_mat @ residual[:3])
        wrist = wrist_q + residual
        if cfg.guidance:
            palm_normal = r.wrist_mat[:, 0]  # the hand frame's x
            wrist = wrist + self._guidance(r, mid, goal)
            wrist = wrist.at[:3].add(cfg.guidance_press * palm_normal)
        else:
            wrist = wrist.at[2].add(lift_step)
        wrist = jnp.clip(wrist, self._wrist_range[:, 0], self._wrist_range[:, 1])
        ctrl = r.ctrl.at[self._finger_act].set(finger).at[self._wrist_act].set(wrist)

        data = self._physics.step(self._world, data, ctrl, hold=cfg.phase == "fixed")
        f = self._features(self._physics.readout(data), goal)
        reward, terms = self._reward(f, up * lift_step / cfg.ctrl_dt)
        unstable = f.unstable > 0
        displaced = (cfg.phase == "free") & (f.displacement > cfg.displacement_limit)
        done = (unstable | displaced).astype(jnp.float32)
        progress = lift / cfg.lift_height if cfg.lift_height > 0 else jnp.zeros(())
        obs = jnp.where(unstable, 0.0, self._observe(f, progress, closing))
        reward = jnp.where(unstable, 0.0, reward)
        metrics = self._metrics(f, terms)
        info = dict(info, targets=ctrl, finger_ref=ref, closing=closing, t=t)
        return state.replace(
            pipeline_state=data, obs=obs, reward=reward, done=done, metrics=metrics, info=info
        )

    # -- pieces ---------------------------------------------------------------------------
    def _lift(self, t: jax.Array) -> jax.Array:
        """The midpoint target's rise (m) at step ``t``: 0 until grasp + hold, then linear.
        Zero in phase `fixed` (the object cannot rise)."""
        cfg = self._cfg
        if cfg.lift_steps <= 0 or cfg.phase == "fixed":
            return jnp.zeros(())
        t0 = cfg.grasp_steps + cfg.hold_steps
        return cfg.lift_height * jnp.clip((t - t0) / cfg.lift_steps, 0.0, 1.0)

    def _finger_guidance(
        self, info: dict, mid: jax.Array, goal: Objective, t: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """The finger reference ``(A,)`` and the closing flag ``()`` after this step.

        Closing starts (and stays on) once the midpoint ``mid`` ``(3,)`` is within
        ``close_distance`` of the goal's, or from ``close_latest`` of the grasp steps on; the
        reference then moves at most ``finger_guidance_step`` per step toward the closed pose.
        Off (``finger_guidance`` False): the reference stays at the open pose.
        """
        cfg = self._cfg
        if not cfg.finger_guidance:
            return info["finger_ref"], info["closing"]
        near = jnp.linalg.norm(goal.midpoint - mid) < cfg.close_distance
        late = t >= cfg.close_latest * cfg.grasp_steps
        closing = jnp.maximum(info["closing"], (near | late).astype(jnp.float32))
        ref = info["finger_ref"]
        step = cfg.finger_guidance_step * closing * self._finger_moving
        return ref + jnp.clip(self._finger_closed - ref, -step, step), closing

    def _guidance(self, r: Readout, mid: jax.Array, goal: Objective) -> jax.Array:
        """Wrist PD-target bias toward the objective: ``(6,)`` (slides, hinges).

        Translation: target minus the current midpoint ``mid`` ``(3,)`` (the slides are
        world-aligned). Rotation: the rotation vector from the current to the target hand
        frame, mapped to the hinge chain through its world axes (damped least squares), each
        part step-limited.
        """
        cfg = self._cfg
        dpos = goal.midpoint - mid
        dpos = dpos * jnp.minimum(1.0, cfg.guidance_pos_step / (jnp.linalg.norm(dpos) + 1e-9))
        frame = r.wrist_mat
        target = rot.heading_roll_frame(goal.heading, goal.roll)
        err = rot.mat_to_rotvec(target @ frame.T)  # world frame
        axes = r.hinge_axes.T  # (3, 3) columns
        dq = jnp.linalg.solve(axes.T @ axes + 1e-3 * jnp.eye(3), axes.T @ err)
        dq = dq * jnp.minimum(1.0, cfg.guidance_rot_step / (jnp.linalg.norm(dq) + 1e-9))
        return jnp.concatenate([dpos, dq])

    def _features(self, r: Readout, objective: Objective) -> Features:
        return compute_features(
            r,
            self._index,
            self._maps,
            self._object,
            objective,
            self._cfg.max_velocity,
        )

    def _reward(self, f: Features, goal_vel: jax.Array) -> tuple[jax.Array, dict[str, jax.Array]]:
        anatomy = anatomy_cost(f.finger_q, self._twist, self._abduction) if self._anatomy else 0.0
        terms = reward_terms(
            f,
            self._object.mass,
            jnp.asarray(self._maps.fingertip_link),
            self._cfg,
            jnp.asarray(anatomy),
            goal_vel,
        )
        scales = self._cfg.reward.scales
        scaled = {k: v * scales[k] for k, v in terms.items()}
        return sum(scaled.values()), scaled

    def _observe(self, f: Features, lift_progress: jax.Array, closing: jax.Array) -> jax.Array:
        """Observation vector (hand frame for vectors); the closing flag only with finger
        guidance (the layout of runs made without it)."""
        r = f.hand_frame.T  # world -> hand frame
        weight = self._object.mass * 9.81
        dist_on = 1.0 if self._cfg.distance_features else 0.0
        parts = [
            f.finger_q,  # J
            f.tracking_error,  # U
            f.wrist_vel,  # 6
            (r @ f.object_vel[:3]),  # 3
            (r @ f.object_vel[3:]),  # 3
            f.contact_graspable,  # L
            f.contact_non_graspable,  # L
            jnp.tanh(f.force_graspable / (weight + 1e-6)),  # L
            jnp.tanh(f.force_non_graspable / (weight + 1e-6)),  # L
            r @ f.heading_error,  # 3
            jnp.array([jnp.sin(f.roll_error), jnp.cos(f.roll_error)]),  # 2
            r @ f.midpoint_error,  # 3
            dist_on * (f.to_graspable @ r.T).ravel(),  # 3 * L
            dist_on * (f.to_non_graspable @ r.T).ravel(),  # 3 * L
            jnp.atleast_1d(lift_progress),  # 1
        ]
        if self._cfg.finger_guidance:
            parts.append(jnp.atleast_1d(closing))  # 1
        return jnp.concatenate(parts)

    def _metrics(self, f: Features, terms: dict[str, jax.Array]) -> dict[str, jax.Array]:
        cfg = self._cfg
        contacts = f.contact_graspable.sum() + f.contact_non_graspable.sum()
        held = contacts > 0
        success = (
            (f.lift > cfg.success_lift)
            & (jnp.linalg.norm(f.midpoint_error) < cfg.success_midpoint)
            & held
        )
        out = {f"reward/{k}": v for k, v in terms.items()}
        out.update(
            success=success.astype(jnp.float32),
            midpoint_error_cm=100.0 * jnp.linalg.norm(f.midpoint_error),
            heading_error_rad=f.heading_angle,
            heading_chord=jnp.linalg.norm(f.heading_error),
            rotation_error_rad=jnp.abs(f.roll_error),
            contact_ratio=jnp.where(held, f.contact_graspable.sum() / jnp.maximum(contacts, 1), 0),
            n_contacts=contacts,
            lift=f.lift,
            unstable=f.unstable,
        )
        return out

    def _dummy_features(self) -> Features:
        idx = self._index
        n_l, n_j, n_u = len(idx.link_body_ids), len(idx.finger_qpos_adr), self.action_size
        z = jnp.zeros
        return Features(
            z(n_j),
            z(n_u),
            z(6),
            z(3),
            z(4),
            z(6),
            z((n_l, 3)),
            jnp.eye(3),
            z(3),
            z(n_l),
            z(n_l),
            z(n_l),
            z(n_l),
            z((n_l, 3)),
            z((n_l, 3)),
            z(3),
            z(()),
            z(()),
            z(3),
            z(()),
            z(()),
            z(()),
            z(()),
        )
