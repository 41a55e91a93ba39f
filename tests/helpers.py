"""Shared test helpers: small object assets from trimesh primitives and tiny batched envs."""

from __future__ import annotations

import numpy as np
import trimesh

from graspxl_jax.env import ObjectData, build_worlds, default_config, world_scene
from graspxl_jax.hands import hand_spec
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.build import SceneConfig


def rodrigues(v) -> np.ndarray:
    """The rotation matrix ``(3, 3)`` of rotation vector ``v`` ``(3,)`` (Rodrigues' formula, a
    NumPy reference for the package's rotations)."""
    v = np.asarray(v, np.float64)
    a = np.linalg.norm(v)
    if a < 1e-12:
        return np.eye(3)
    k = v / a
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx


def _asset_from_mesh(
    name: str, mesh: trimesh.Trimesh, density: float, n_points: int, seed: int, graspable=None
) -> ObjectAsset:
    """An `ObjectAsset` with one convex piece (the mesh's hull vertices) and surface samples.

    ``graspable``: optional callable ``(N, 3) points -> (N,) bool``; default all graspable.
    """
    hull = mesh.convex_hull
    pts, face = trimesh.sample.sample_surface(mesh, n_points, seed=seed)
    mask = np.ones(n_points, bool) if graspable is None else np.asarray(graspable(pts), bool)
    mass = density * mesh.volume
    return ObjectAsset(
        id=name,
        name=name,
        pieces=(np.asarray(hull.vertices, np.float64),),
        mass=float(mass),
        inertia=np.diag(mesh.moment_inertia * density).copy(),
        inertia_quat=np.array([1.0, 0.0, 0.0, 0.0]),
        friction=1.0,
        points=np.asarray(pts, np.float32),
        normals=np.asarray(mesh.face_normals[face], np.float32),
        point_graspable=mask,
        piece_graspable=np.array([mask.mean() > 0.5]),
        extents=np.asarray(mesh.extents, np.float64),
    )


def box_asset(
    name: str = "box",
    half=(0.03, 0.03, 0.05),
    density: float = 400.0,
    n_points: int = 200,
    seed: int = 0,
    graspable=None,
) -> ObjectAsset:
    """A box of half extents ``half`` (m), centred on its centre of mass."""
    mesh = trimesh.creation.box(extents=2 * np.asarray(half, np.float64))
    return _asset_from_mesh(name, mesh, density, n_points, seed, graspable)


def capsule_asset(
    name: str = "capsule",
    radius: float = 0.02,
    height: float = 0.06,
    density: float = 400.0,
    n_points: int = 200,
    seed: int = 0,
) -> ObjectAsset:
    """A capsule along z (cylinder part ``height``), hull of 26 vertices."""
    mesh = trimesh.creation.capsule(height=height, radius=radius, count=[6, 4])
    return _asset_from_mesh(name, mesh, density, n_points, seed)


def object_data(asset: ObjectAsset, rest_pos=(0.0, 0.0, 0.55), rest_quat=(1, 0, 0, 0)):
    """`ObjectData` of ``asset`` at a given rest pose (no scene, no settling)."""
    import jax.numpy as jnp

    return ObjectData(
        points=jnp.asarray(asset.points, jnp.float32),
        normals=jnp.asarray(asset.normals, jnp.float32),
        graspable=jnp.asarray(asset.point_graspable, jnp.float32),
        rest_pos=jnp.asarray(rest_pos, jnp.float32),
        rest_quat=jnp.asarray(rest_quat, jnp.float32),
        mass=jnp.asarray(asset.mass, jnp.float32),
    )


def small_env(
    hand: str,
    assets=None,
    n_worlds: int = 2,
    config=None,
    n_pieces: int = 1,
    backend: str = "mjx",
):
    """``(scene, env)``: a `WorldBatch` of ``n_worlds`` worlds of ``hand`` over ``assets``."""
    spec = hand_spec(hand)
    scene = world_scene(spec, SceneConfig(n_pieces=n_pieces))
    assets = assets if assets is not None else [box_asset()]
    cfg = config if config is not None else default_config()
    return scene, build_worlds(
        scene.hand, assets, n_worlds, cfg, scene=scene, backend=backend, threads=1
    )


def poison_qvel(d, poison):
    """Pipeline state ``d`` (N worlds, either backend) with a NaN qvel where ``poison`` (N,)."""
    import dataclasses

    import jax.numpy as jnp

    from graspxl_jax.physics import NativeData

    if not isinstance(d, NativeData):
        return d.replace(qvel=jnp.where(poison[:, None], jnp.nan, d.qvel))
    # The physics reads the float64 state (uint32 pairs): time, qpos, qvel, ...
    nq, nv = d.qpos.shape[-1], d.qvel.shape[-1]
    words = d.state.reshape(d.state.shape[0], -1, 2)
    nan = jnp.asarray(np.array([np.nan]).view(np.uint32))
    part = slice(1 + nq, 1 + nq + nv)
    words = words.at[:, part].set(jnp.where(poison[:, None, None], nan, words[:, part]))
    qvel = jnp.where(poison[:, None], jnp.nan, d.qvel)
    return dataclasses.replace(d, state=words.reshape(d.state.shape), qvel=qvel)


# -- one compiled rollout per hand, shared by the smoke, determinism, blow-up and oracle tests --
ORACLE_HAND = "mano"
N_STEPS = 3  # steps 0 and 1: random actions; step 2: world 0 gets a NaN qvel first
POISON_STEP = 2


def _oracle_assets():
    """Two boxes of different size (world 0, world 1) for the feature oracle."""
    return [box_asset("box_a", (0.03, 0.03, 0.05)), box_asset("box_b", (0.025, 0.04, 0.04), seed=1)]


def make_rollout(env, with_features: bool):
    """A jitted ``run(key, actions, poison, probe_qpos, probe_ctrl, graspable)``.

    Reset, then `N_STEPS` env steps (``actions`` ``(T, N, U)``); before step t, worlds with
    ``poison[t]`` get a NaN qvel. With ``with_features``, also ``compute_features`` of
    ``mjx.forward`` at (a) the data after step 1 and (b) a given probe state, per world, with the
    reset objective's graspable mask replaced by ``graspable`` ``(N, P)``.
    """
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from graspxl_jax.env import compute_features, static_maps

    batch = env._batch
    scene = env.unwrapped.scene
    maps = static_maps(scene.mj_model, scene.index)
    max_vel = env.unwrapped.config.physics.max_velocity

    def forward_features(m, obj, objective, qpos, qvel, ctrl):
        d = mjx.make_data(m).replace(qpos=qpos, qvel=qvel, ctrl=ctrl)
        d = mjx.forward(m, d)
        r = env.unwrapped.physics.readout(d)
        f = compute_features(r, scene.index, maps, obj, objective, max_vel)
        con = d._impl.contact
        return f, (con.geom, con.dist, con.pos)

    def run(key, actions, poison, probe_qpos, probe_ctrl, graspable):
        s0 = env.reset(key)

        def body(s, x):
            a, p = x
            d = poison_qvel(s.pipeline_state, p)
            s = env.step(s.replace(pipeline_state=d), a)
            d = s.pipeline_state
            out = dict(
                obs=s.obs,
                reward=s.reward,
                done=s.done,
                unstable=s.metrics["unstable"],
                qpos=d.qpos,
                qvel=d.qvel,
                ctrl=d.ctrl,
            )
            return s, out

        _, steps = jax.lax.scan(body, s0, (actions, poison))
        out = dict(
            reset_obs=s0.obs,
            reset_reward=s0.reward,
            reset_done=s0.done,
            objective=s0.info["objective"],
            steps=steps,
        )
        if with_features:
            objective = s0.info["objective"]._replace(graspable=graspable)
            qpos = jnp.stack([steps["qpos"][1], probe_qpos], axis=1)  # (N, 2, nq)
            qvel = jnp.stack([steps["qvel"][1], jnp.zeros_like(steps["qvel"][1])], axis=1)
            ctrl = jnp.stack([steps["ctrl"][1], probe_ctrl], axis=1)
            inner = jax.vmap(forward_features, in_axes=(None, None, None, 0, 0, 0))
            outer = jax.vmap(inner, in_axes=(batch.in_axes, 0, 0, 0, 0, 0))
            out["features"], out["contacts"] = outer(
                batch.model_v, env.objects, objective, qpos, qvel, ctrl
            )
        return out

    return jax.jit(run)


def contact_probe(env, w: int, min_penetration: float = 0.003):
    """Native ``(qpos, ctrl)`` of world ``w``: open hand, palm down, lowered onto the object's
    top until some hand geom penetrates it by ``min_penetration``; object at rest."""
    import jax.numpy as jnp
    import mujoco

    from graspxl_jax import rotations as rot
    from graspxl_jax.env import static_maps
    from graspxl_jax.env.poses import euler_xyz
    from graspxl_jax.hands import HAND_PREFIX

    batch, scene = env._batch, env.unwrapped.scene
    idx = scene.index
    maps = static_maps(scene.mj_model, idx)
    m = batch.mj_models[batch.assignment[w]]
    d = mujoco.MjData(m)
    for joint, angle in scene.hand.open_pose:
        d.qpos[m.jnt_qposadr[m.joint(HAND_PREFIX + joint).id]] = angle
    rest_pos = np.asarray(env.objects.rest_pos[w], np.float64)
    o = idx.object_qpos_adr
    d.qpos[o : o + 3] = rest_pos
    d.qpos[o + 3 : o + 7] = np.asarray(env.objects.rest_quat[w])
    wrist = list(idx.wrist_qpos_adr)
    frame = rot.heading_roll_frame(jnp.array([0.0, 0.0, -1.0]), jnp.array(0.3))
    d.qpos[wrist[3:]] = np.asarray(euler_xyz(frame))
    mujoco.mj_forward(m, d)
    mid_offset = d.site_xpos[list(idx.midpoint_site_ids)].mean(0) - d.qpos[wrist[:3]]
    top = rest_pos[2] + float(np.asarray(env.objects.points[w])[:, 2].max())
    for depth in np.arange(-0.05, 0.1, 0.0005):
        d.qpos[wrist[:3]] = np.array([rest_pos[0], rest_pos[1], top - depth]) - mid_offset
        mujoco.mj_forward(m, d)
        pen = [
            c.dist
            for c in (d.contact[i] for i in range(d.ncon))
            if maps.geom_object[c.geom].any() and (maps.geom_link[c.geom] >= 0).any()
        ]
        if pen and min(pen) < -min_penetration:
            break
    else:
        raise AssertionError("no hand-object contact found for the probe")
    d.ctrl[list(idx.wrist_actuator_ids)] = d.qpos[wrist]
    return d.qpos.copy(), d.ctrl.copy()


class Rollout:
    """One hand's env, compiled rollout, inputs and (numpy) outputs; built once per process.

    The oracle hand runs on MJX (the feature oracle is about MJX, and `test_physics_native`
    compares the native backend with this run); the other hands on the native backend, whose
    compile is a fraction of MJX's on a CPU."""

    def __init__(self, hand: str):
        import jax

        oracle = hand == ORACLE_HAND
        assets = _oracle_assets() if oracle else [box_asset()]
        self.hand = hand
        # The oracle compares feature extraction with native MuJoCo at a probe pushed into the
        # object, and the per-link force split between two touching phalanges is sensitive to
        # where that probe lands: it keeps MuJoCo's default impratio (rest pose and steps), at
        # which the probe was chosen (at the env's 10 the object settles elsewhere and MJX and
        # native split the force 0.016 / 0.086 against 0.030 / 0.029).
        config = default_config()
        if oracle:
            config.physics.impratio = 1.0
        self.backend = "mjx" if oracle else "native"
        self.scene, self.env = small_env(
            hand, assets, n_worlds=2, config=config, backend=self.backend
        )
        self.fn = make_rollout(self.env, with_features=oracle)
        n, nu, nq = self.env.n_worlds, self.env.action_size, self.scene.mj_model.nq
        rng = np.random.default_rng(0)
        self.actions = rng.uniform(-1, 1, (N_STEPS, n, nu)).astype(np.float32)
        self.poison = np.zeros((N_STEPS, n), bool)
        self.poison[POISON_STEP, 0] = True
        if oracle:
            probes = [contact_probe(self.env, w) for w in range(n)]
            self.probe_qpos = np.stack([q for q, _ in probes]).astype(np.float32)
            self.probe_ctrl = np.stack([c for _, c in probes]).astype(np.float32)
            # World 0 all graspable; world 1 only the half with x < 0 (object frame).
            pts = np.asarray(self.env.objects.points)
            self.graspable = np.stack([np.ones(len(pts[0])), pts[1][:, 0] < 0]).astype(np.float32)
        else:
            self.probe_qpos = np.zeros((n, nq), np.float32)
            self.probe_ctrl = np.zeros((n, nu), np.float32)
            self.graspable = np.zeros((n, 1), np.float32)
        self.key = jax.random.PRNGKey(0)
        self.out = self.call(self.key)

    def call(self, key):
        import jax

        out = self.fn(
            key, self.actions, self.poison, self.probe_qpos, self.probe_ctrl, self.graspable
        )
        return jax.tree.map(np.asarray, out)


_ROLLOUTS: dict[str, Rollout] = {}


def rollout(hand: str) -> Rollout:
    """The process-wide `Rollout` of ``hand`` (tests of one hand share one xdist group)."""
    if hand not in _ROLLOUTS:
        _ROLLOUTS[hand] = Rollout(hand)
    return _ROLLOUTS[hand]
