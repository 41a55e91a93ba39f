"""Scene builder and per-world objects: index, contact scheme, errors, static fields, oracles.

Oracles: a batch of 16 worlds (16 different objects) is dropped onto the table and settles
(hand parked far away). Worlds holding a 1-piece box, a 3-piece dumbbell and an 8-piece cluster
are compared with (a) a single-object, unbatched MJX run of that world's model (1e-4) and
(b) native MuJoCo on a scene built for that object alone, with exactly its own pieces, no
padding and no unused slots (looser: MJX's box-mesh collider and MuJoCo's differ). Two jitted
functions in all (batched and single rollouts), shared by the module.
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from scipy.spatial import ConvexHull

from graspxl_jax.errors import SceneError
from graspxl_jax.hands.spec import HAND_PREFIX, HandSpec
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.batch import build_object_batch, object_model, static_structure
from graspxl_jax.scene.build import (
    HAND_BIT,
    OBJECT_BIT,
    TABLE_BIT,
    SceneConfig,
    build_scene,
)

pytestmark = pytest.mark.xdist_group("scene")

N_STEPS = 200  # 0.5 s: a 4 cm drop lands (~0.09 s) and settles.
DROP = 0.04  # object frame starts this far above the table top (m)
ORACLE_WORLDS = (0, 1, 2)  # box (1 piece), dumbbell (3 pieces), cluster (8 = P pieces)
MJX_TOL = 1e-4  # m, on every hull vertex's world position
NATIVE_TOL = 2e-3  # m, likewise
# A contact counts when its distance is below TOUCH (m). Not 0: resting contacts sit at ~1e-7 m
# and flicker across 0 with float noise (the 8-cube cluster rests on four coplanar faces).
TOUCH = 1e-4


# ---------------------------------------------------------------- a tiny two-finger hand
def _bare_hand() -> mujoco.MjSpec:
    s = mujoco.MjSpec()
    palm = s.worldbody.add_body(name="palm")
    palm.add_geom(
        name="palm", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.04, 0.04], pos=[0, 0, 0.04]
    )
    palm.add_geom(name="palm_visual", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0])
    s.geom("palm_visual").contype = 0
    s.geom("palm_visual").conaffinity = 0
    for k, y in enumerate((-0.025, 0.025)):
        f1 = palm.add_body(name=f"f{k}_1", pos=[0.0, y, 0.08])
        f2 = f1.add_body(name=f"f{k}_2", pos=[0, 0, 0.04])
        for j, (body, length, r) in enumerate(((f1, 0.04, 0.008), (f2, 0.03, 0.007)), start=1):
            body.add_joint(
                name=f"j{k}_{j}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], range=[0, 1.5]
            )
            body.add_geom(
                name=f"f{k}_{j}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, 0, 0, length],
                size=[r, 0, 0],
            )
            act = s.add_actuator(name=f"a{k}_{j}", target=f"j{k}_{j}")
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.set_to_position(kp=1.0, kv=0.05)
        f2.add_site(name=f"tip{k}", pos=[0, 0, 0.03])
        f1.add_site(name=f"mid{k}", pos=[0, 0, 0.02])
    return s


HAND = HandSpec(
    name="test2f",
    source="tests/test_scene.py",
    licence="Apache-2.0",
    build=_bare_hand,
    links=("palm", "f0_1", "f0_2", "f1_1", "f1_2"),
    fingertips=("tip0", "tip1"),
    midpoint_sites=("tip0", "mid1"),
)


# ---------------------------------------------------------------- procedural objects
def _box(half, center=(0.0, 0.0, 0.0)) -> np.ndarray:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return corners * np.asarray(half, float) + np.asarray(center, float)


def _ball(r: float, n: int = 32) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi, th = np.arccos(1 - 2 * i / n), np.pi * (1 + 5**0.5) * i
    return r * np.stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], 1)


def _asset(name: str, pieces, iquat=(1.0, 0.0, 0.0, 0.0), density: float = 400.0) -> ObjectAsset:
    """An asset whose mass is density x the sum of hull volumes, inertia that of its bbox."""
    vols = np.array([ConvexHull(p).volume for p in pieces])
    cents = np.array([np.mean(p, 0) for p in pieces])
    com = (vols[:, None] * cents).sum(0) / vols.sum()
    pieces = tuple(np.asarray(p - com, np.float32) for p in pieces)
    pts = np.concatenate(pieces)
    ext = pts.max(0) - pts.min(0)
    mass = density * vols.sum()
    inertia = mass / 12 * (ext @ ext - ext**2)
    return ObjectAsset(
        id=name,
        name=name,
        pieces=pieces,
        mass=float(mass),
        inertia=inertia.astype(np.float32),
        inertia_quat=np.asarray(iquat, np.float32),
        friction=3.0,
        points=pts,
        normals=pts / np.linalg.norm(pts, axis=1, keepdims=True),
        point_graspable=np.ones(len(pts), bool),
        piece_graspable=np.ones(len(pieces), bool),
        extents=ext.astype(np.float32),
    )


def _assets(k: int) -> list[ObjectAsset]:
    """k objects: the three oracle objects and a ball first, then random variations."""
    rng = np.random.default_rng(0)
    corners8 = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    out = [
        _asset("box", [_box([0.03, 0.02, 0.025])]),
        _asset(
            "dumbbell",
            [
                _box([0.015] * 3, (-0.04, 0, 0)),
                _box([0.03, 0.008, 0.008]),
                _box([0.015] * 3, (0.04, 0, 0)),
            ],
        ),
        _asset("cluster", [_box([0.012] * 3, 0.013 * c) for c in corners8]),
        _asset("ball", [_ball(0.03)], iquat=(0.9, 0.1, 0.3, 0.2)),
    ]
    while len(out) < k:
        n = int(rng.integers(1, 9))
        half = rng.uniform(0.008, 0.02, size=(n, 3))
        centers = rng.uniform(-0.02, 0.02, size=(n, 3))
        if len(out) % 2:
            pieces = [_box(h, c) for h, c in zip(half, centers, strict=True)]
        else:
            pieces = [
                _ball(h[0], int(rng.integers(12, 33))) + c
                for h, c in zip(half, centers, strict=True)
            ]
        q = rng.normal(size=4)
        out.append(_asset(f"rand{len(out)}", pieces, iquat=q / np.linalg.norm(q)))
    return out


# ---------------------------------------------------------------- fixtures and rollouts
@pytest.fixture(scope="session")
def scene():
    return build_scene(HAND, HAND.build())


@pytest.fixture(scope="session")
def assets16():
    return _assets(16)


@pytest.fixture(scope="session")
def batch16(scene, assets16):
    return build_object_batch(scene, assets16, np.arange(16))


def _start(scene) -> tuple[np.ndarray, np.ndarray]:
    """qpos and ctrl of the drop: hand parked 1 m away and above, object DROP above the table."""
    ix, m = scene.index, scene.mj_model
    qpos = np.array(m.qpos0)
    park = np.array([-1.0, 0.0, 1.0])
    qpos[list(ix.wrist_qpos_adr[:3])] = park
    qpos[ix.object_qpos_adr + 2] = scene.config.table_top + DROP
    ctrl = np.zeros(m.nu)
    ctrl[list(ix.wrist_actuator_ids[:3])] = park
    return qpos, ctrl


def _rollout(m: mjx.Model, d: mjx.Data):
    """N_STEPS of mjx.step; returns the final data and per-step (dist, geom) of every contact."""

    def body(d, _):
        d = mjx.step(m, d)
        return d, (d._impl.contact.dist, d._impl.contact.geom)

    return jax.lax.scan(body, d, None, length=N_STEPS)


@pytest.fixture(scope="session")
def start_data(scene, batch16):
    qpos, ctrl = _start(scene)
    d = mjx.make_data(batch16.world_model(0))
    return d.replace(qpos=jnp.asarray(qpos, d.qpos.dtype), ctrl=jnp.asarray(ctrl, d.ctrl.dtype))


@pytest.fixture(scope="session")
def batched_run(batch16, start_data):
    run = jax.jit(jax.vmap(_rollout, in_axes=(batch16.in_axes, None)))
    return jax.device_get(run(batch16.model_v, start_data))


@pytest.fixture(scope="session")
def single_runs(batch16, start_data):
    run = jax.jit(_rollout)
    return {w: jax.device_get(run(batch16.world_model(w), start_data)) for w in ORACLE_WORLDS}


def _object_pose(scene, qpos) -> np.ndarray:
    a = scene.index.object_qpos_adr
    return np.asarray(qpos)[..., a : a + 7]


def _hull_points(scene, asset: ObjectAsset, qpos) -> np.ndarray:
    """``(V, 3)`` world positions of every hull vertex of ``asset`` at ``qpos``: the object's
    pose as lengths, so one tolerance in metres covers translation and rotation."""
    pose = _object_pose(scene, qpos).astype(np.float64)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, pose[3:] / np.linalg.norm(pose[3:]))
    return np.concatenate(asset.pieces) @ rot.reshape(3, 3).T + pose[:3]


# ---------------------------------------------------------------- scene structure
def test_index_resolves_hand_names(scene):
    m, ix = scene.mj_model, scene.index
    assert [m.body(b).name for b in ix.link_body_ids] == [HAND_PREFIX + n for n in HAND.links]
    assert [m.site(s).name for s in ix.fingertip_site_ids] == [
        HAND_PREFIX + n for n in HAND.fingertips
    ]
    assert len(ix.wrist_qpos_adr) == 6 and len(ix.finger_qpos_adr) == 4
    assert ix.wrist_actuator_ids == tuple(range(6)) and ix.finger_actuator_ids == (6, 7, 8, 9)
    assert m.jnt_type[m.body_jntadr[ix.object_body_id]] == mujoco.mjtJoint.mjJNT_FREE
    assert ix.n_pieces == scene.config.n_pieces == 8
    assert m.opt.timestep == scene.config.timestep == 0.005
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    top = m.geom_pos[ix.table_geom_id, 2] + m.geom_size[ix.table_geom_id, 2]
    assert top == pytest.approx(0.5)


def test_contacts_only_where_they_can_happen(scene):
    m, ix = scene.mj_model, scene.index
    hand = set(ix.hand_geom_ids)
    assert len(hand) == 5  # palm box + 4 capsules; the visual sphere stays off
    kind = {g: "hand" for g in hand} | {g: "object" for g in ix.piece_geom_ids}
    kind[ix.table_geom_id] = "table"
    allowed = {("hand", "object"), ("hand", "table"), ("object", "table")}
    for g1 in range(m.ngeom):
        for g2 in range(g1 + 1, m.ngeom):
            hit = (m.geom_contype[g1] & m.geom_conaffinity[g2]) or (
                m.geom_contype[g2] & m.geom_conaffinity[g1]
            )
            pair = tuple(sorted((kind.get(g1, "none"), kind.get(g2, "none"))))
            assert bool(hit) == (pair in allowed and m.geom_bodyid[g1] != m.geom_bodyid[g2])
    assert set(m.geom_contype[list(hand)]) == {HAND_BIT}
    assert m.geom_contype[ix.table_geom_id] == TABLE_BIT
    assert set(m.geom_contype[list(ix.piece_geom_ids)]) == {OBJECT_BIT}


@pytest.mark.parametrize(
    "pieces, match",
    [
        ([_box([0.01] * 3, (0.03 * i, 0, 0)) for i in range(9)], "9 pieces"),
        ([_ball(0.02, 40)], "V <= 32"),
    ],
)
def test_object_that_does_not_fit_raises(scene, pieces, match):
    with pytest.raises(SceneError, match=match):
        scene.with_object(_asset("too_big", pieces))


def test_solver_and_bench_overrides(scene):
    """`SceneConfig.solver` reaches the model; the benchmarks' KEY=VALUE overrides are typed."""
    from graspxl_jax.bench.env import scene_config
    from graspxl_jax.errors import GraspXLError

    cg = build_scene(scene.hand, scene.hand.build(), SceneConfig(n_pieces=2, solver="cg"))
    assert cg.mj_model.opt.solver == mujoco.mjtSolver.mjSOL_CG
    assert scene.mj_model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    with pytest.raises(SceneError, match="solver"):
        SceneConfig(solver="pgs")
    with pytest.raises(SceneError, match="iterations"):
        SceneConfig(iterations=0)
    # Solver iterations: the hand's unless the scene config names them.
    assert scene.mj_model.opt.iterations == HAND.solver_iterations == 4
    stiff = dataclasses.replace(HAND, solver_iterations=8)
    assert build_scene(stiff, stiff.build(), SceneConfig(n_pieces=2)).mj_model.opt.iterations == 8
    cfg = SceneConfig(n_pieces=2, iterations=3)
    assert build_scene(stiff, stiff.build(), cfg).mj_model.opt.iterations == 3
    cfg = scene_config(4, ["max_contact_points=32", "cone=elliptic", "iterations=16"])
    got = (cfg.n_pieces, cfg.max_contact_points, cfg.cone, cfg.iterations)
    assert got == (4, 32, "elliptic", 16)
    for bad in (["nope=1"], ["max_contact_points"], ["iterations=four"], ["table_half_size=1"]):
        with pytest.raises(GraspXLError):
            scene_config(4, bad)


def test_generator_bench_refuses_a_bad_scene_override(capsys):
    from graspxl_jax.generate.bench import main

    assert main(["--scene", "iterations=two", "--batch", "1"]) == 2
    out = capsys.readouterr()
    assert "iterations" in out.err and not out.out  # stdout stays for the JSON report


def test_bad_assignment_raises(scene, assets16):
    with pytest.raises(SceneError, match=r"\[0, 2\)"):
        build_object_batch(scene, assets16[:2], [0, 2])


# ---------------------------------------------------------------- per-world objects
def test_static_fields_identical_across_58_objects(scene):
    assets = _assets(58)
    batch = build_object_batch(scene, assets, np.arange(16) % 58)
    ref = static_structure(batch.world_model(0))
    models = [object_model(batch.models, batch.in_axes, k) for k in range(58)]
    assert all(static_structure(mk) == ref for mk in models)
    for field in ("body_simple", "body_sameframe", "geom_sameframe", "dof_simplenum"):
        vals = {getattr(mj, field).tobytes() for mj in batch.mj_models}
        assert len(vals) == 1, field
    for field in ("M_rowadr", "M_rownnz", "M_colind", "geom_type", "geom_dataid", "geom_contype"):
        vals = {np.asarray(getattr(mj, field)).tobytes() for mj in batch.mj_models}
        assert len(vals) == 1, field
    assert batch.model_v.geom_size.shape[0] == 16


def test_batched_worlds_match_single_object_mjx(scene, assets16, batched_run, single_runs):
    (d_b, (dist_b, geom_b)) = batched_run
    for w, (d_s, (dist_s, geom_s)) in single_runs.items():
        np.testing.assert_allclose(
            _hull_points(scene, assets16[w], d_b.qpos[w]),
            _hull_points(scene, assets16[w], d_s.qpos),
            atol=MJX_TOL,
        )
        for t in range(N_STEPS):  # the same geom pairs touch at every step
            pairs_b = {tuple(g) for g in geom_b[w, t][dist_b[w, t] < TOUCH]}
            assert pairs_b == {tuple(g) for g in geom_s[t][dist_s[t] < TOUCH]}, t
        n_b, n_s = (dist_b[w] < TOUCH).sum(-1), (dist_s < TOUCH).sum(-1)
        # Contact points: equal, but for MJX's box-mesh manifold, which on a face lying flat
        # on the table may return 1 point instead of 4 for a step (a tie broken by float
        # noise, at different steps in the two runs: seen on up to 4 of the 200 steps, in the
        # cluster world and in the dumbbell's).
        off = np.flatnonzero(n_b != n_s)
        assert len(off) <= N_STEPS // 20, (w, off, n_b[off], n_s[off])
        assert n_b[-1] == n_s[-1] > 0, w


def test_batched_worlds_match_native_mujoco(scene, assets16, batched_run):
    d_b = batched_run[0]
    qpos, ctrl = _start(scene)
    for w in ORACLE_WORLDS:
        asset = assets16[w]
        own = build_scene(
            HAND, HAND.build(), dataclasses.replace(scene.config, n_pieces=asset.n_pieces), asset
        )
        d = mujoco.MjData(own.mj_model)
        d.qpos[:], d.ctrl[:] = qpos, ctrl
        for _ in range(N_STEPS):
            mujoco.mj_step(own.mj_model, d)
        np.testing.assert_allclose(
            _hull_points(scene, asset, d_b.qpos[w]),
            _hull_points(scene, asset, d.qpos),
            atol=NATIVE_TOL,
        )
        assert d.ncon > 0


def test_unused_slots_never_touch(scene, batch16, assets16, batched_run):
    _, (dist, geom) = batched_run  # (N, T, ncon), (N, T, ncon, 2)
    ids = np.array(scene.index.piece_geom_ids)
    for w, k in enumerate(batch16.assignment):
        unused = ids[assets16[k].n_pieces :]
        involved = np.isin(geom[w], unused).any(-1)
        if involved.any():  # MJX reports separated pairs at a sentinel distance of 1 m
            assert dist[w][involved].min() > 0.1


def test_k16_batch_settles_without_nan(scene, batched_run):
    d_b = batched_run[0]
    assert np.isfinite(d_b.qpos).all() and np.isfinite(d_b.qvel).all()
    pose = _object_pose(scene, d_b.qpos)
    assert (pose[:, 2] > scene.config.table_top).all()
    assert (pose[:, 2] < scene.config.table_top + DROP).all()
    assert (np.abs(pose[:, :2]) < 0.05).all()  # some random shapes roll, slowly
