"""Scene builder and per-world objects: index, contact scheme, errors, static fields, oracles.

Oracles: a batch of 16 worlds (16 different objects) is dropped onto the table and settles
(hand parked far away). Worlds holding a 1-piece box, a 3-piece dumbbell and an 8-piece cluster
are held, step by step, to (a) a single-object, unbatched MJX run of that world's model and
(b) native MuJoCo on a scene built for that object alone, with exactly its own pieces, no
padding and no unused slots, by one check, `_oracle_violations` (its tolerances, and why: at the
top of this module and in docs/design.md). Isolation is tested exactly: the same compiled batch
with other objects in the other worlds gives bit-identical trajectories, and a world given
another object's model row fails the oracle. Two jitted functions in all (batched and single
rollouts), shared by the module.
"""

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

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

N_STEPS = 200  # 1 s at the 5 ms step: a 4 cm drop touches down at step ~11 and settles.
DROP = 0.04  # object frame starts this far above the table top (m)
ORACLE_WORLDS = (0, 1, 2)  # box (1 piece), dumbbell (3 pieces), cluster (8 = P pieces)
# A contact counts when its distance is below TOUCH (m). Not 0: resting contacts sit at ~1e-7 m
# and flicker across 0 with float noise (the 8-cube cluster rests on four coplanar faces).
TOUCH = 1e-4
# Oracle tolerances (`_oracle_violations`; docs/design.md says the same). Two runs of one world
# (batched vs single MJX: two programs, so another float32 operation order; MJX vs native
# float64) agree to rounding only while the drop does not amplify rounding: in flight and during
# the impact, which the critically damped contact (time constant TAU, MuJoCo's default solref on
# the pieces and the table) absorbs within IMPACT_TAUS * TAU of touchdown. Once the object rests
# on a face, near-ties decide: MJX's box-mesh manifold returns 1 point instead of 4 (4 instead of
# 16) for a step when coplanar contact depths tie, and the solver stops at its tolerance on a
# redundant contact set; rounding then grows into rocking (the box, batched vs single: 2e-9 m
# up to step 51, 3e-5 m by step 155 at rest, 0.6 mm in a tie at step 156).
TAU = 0.02  # s (test_oracle_tolerances_fit_the_scene checks it, the step and gravity)
IMPACT_TAUS = 5  # the 0.5 m/s impact speed has decayed by ~e^-5, to ~1 cm/s: the bounce is over
# In the window: float32 positions at 0.5 m carry 6e-8 m, and the impact's split among redundant
# coplanar contacts is set by where the solver stops; the damped impact does not amplify either.
# Measured at most 2.6e-6 m (the cluster at touchdown) over AVX-512, AVX2, AVX and SSE4.2 (no
# FMA) builds and native float64. A world holding another object's data misses by millimetres
# (another touchdown step, another rest height).
WINDOW_TOL = 1e-5  # m, every hull vertex at every step of the window
# At rest: a tie drops support for one step; pivoting about the contact left, a flat object's
# far corner gains at most ~1.7 g dt of speed (a plate about a corner; 1.5 g dt about an edge),
# which the contact stops within TAU: a rock of at most 2 g dt TAU. Height and tilt come back
# (stable); in-plane position and yaw are neutral and keep a fraction of each rock (friction 3
# stops sliding). One rock's worth is allowed at the last step (measured: 0.6 mm peak in a rock,
# at most 0.41 mm left at the last step over the four builds).
REST_TOL = 2 * 9.81 * 0.005 * TAU  # m (2 mm), every hull vertex at the last step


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
    """N_STEPS of mjx.step: the final data and, per step, qpos and (dist, geom) of every contact."""

    def body(d, _):
        d = mjx.step(m, d)
        return d, (d.qpos, d._impl.contact.dist, d._impl.contact.geom)

    return jax.lax.scan(body, d, None, length=N_STEPS)


@pytest.fixture(scope="session")
def start_data(scene, batch16):
    qpos, ctrl = _start(scene)
    d = mjx.make_data(batch16.world_model(0))
    return d.replace(qpos=jnp.asarray(qpos, d.qpos.dtype), ctrl=jnp.asarray(ctrl, d.ctrl.dtype))


@pytest.fixture(scope="session")
def run_batched(batch16, start_data):
    """The one compiled batched rollout: ``(model_v, start data) -> (final data, per-step
    outputs)``; the start defaults to the drop's."""
    run = jax.jit(jax.vmap(_rollout, in_axes=(batch16.in_axes, None)))
    return lambda model_v, start=start_data: jax.device_get(run(model_v, start))


@pytest.fixture(scope="session")
def batched_run(batch16, run_batched):
    return run_batched(batch16.model_v)


@pytest.fixture(scope="session")
def single_runs(batch16, start_data):
    run = jax.jit(_rollout)
    return {w: jax.device_get(run(batch16.world_model(w), start_data)) for w in ORACLE_WORLDS}


@pytest.fixture(scope="session")
def altered_run(batch16, run_batched):
    """The same compiled batch with world 0 given object 1's model row (a deliberate leak: the
    dumbbell's data in the box's world) and worlds 3-15 holding other objects (in reverse);
    worlds 1 and 2 keep their objects. Returns ``(assignment, run)``."""
    rows = np.array([1, 1, 2, *range(15, 2, -1)])
    model_v = jax.tree.map(
        lambda x, a: x if a is None else x[jnp.asarray(rows)], batch16.models, batch16.in_axes
    )
    return rows, run_batched(model_v)


def _object_pose(scene, qpos) -> np.ndarray:
    a = scene.index.object_qpos_adr
    return np.asarray(qpos)[..., a : a + 7]


def _hull_points(scene, asset: ObjectAsset, qpos) -> np.ndarray:
    """``(..., V, 3)`` world positions of every hull vertex of ``asset`` at ``qpos`` ``(..., nq)``:
    the object's pose as lengths, so one tolerance in metres covers translation and rotation."""
    pose = _object_pose(scene, qpos).astype(np.float64)
    quat = pose.reshape(-1, 7)[:, [4, 5, 6, 3]]  # scipy's x, y, z, w (normalised by scipy)
    rot = Rotation.from_quat(quat).as_matrix().reshape(*pose.shape[:-1], 3, 3)
    verts = np.concatenate(asset.pieces).astype(np.float64)
    return np.einsum("...ij,vj->...vi", rot, verts) + pose[..., None, :3]


@dataclasses.dataclass(frozen=True)
class Track:
    """One world's drop, step by step: ``qpos`` ``(T, nq)``, and per step the number of touching
    contacts ``count`` ``(T,)`` and the set of touching geom pairs ``pairs``."""

    qpos: np.ndarray
    count: np.ndarray
    pairs: tuple[frozenset, ...]


def _mjx_track(run, w: int | None = None) -> Track:
    """`Track` of world ``w`` of a batched run (``w`` None: a single-world run)."""
    _, (qpos, dist, geom) = run
    if w is not None:
        qpos, dist, geom = qpos[w], dist[w], geom[w]
    touch = dist < TOUCH
    pairs = tuple(frozenset(map(tuple, g[t].tolist())) for g, t in zip(geom, touch, strict=True))
    return Track(np.asarray(qpos), touch.sum(-1), pairs)


def _native_track(m: mujoco.MjModel, qpos, ctrl) -> Track:
    """`Track` of N_STEPS of native ``mj_step`` on ``m`` from ``qpos``, ``ctrl``."""
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = qpos, ctrl
    out_q, count, pairs = [], [], []
    for _ in range(N_STEPS):
        mujoco.mj_step(m, d)
        touch = [tuple(int(g) for g in c.geom) for c in d.contact[: d.ncon] if c.dist < TOUCH]
        out_q.append(d.qpos.copy())
        count.append(len(touch))
        pairs.append(frozenset(touch))
    return Track(np.array(out_q), np.array(count), tuple(pairs))


def _oracle_violations(scene, asset: ObjectAsset, got: Track, ref: Track) -> list[str]:
    """How ``got`` departs from ``ref`` beyond float noise (see the tolerances at the top);
    ``[]`` when it does not.

    Window (release to IMPACT_TAUS * TAU after touchdown): the same touchdown step, and at every
    step the same touching pairs, the same number of contact points and every hull vertex within
    WINDOW_TOL. Rest (the remaining steps): the same pairs and the same number of points at most
    steps (ties flip single steps), and every vertex within REST_TOL at the last step.
    """
    land = [int(np.argmax(t.count > 0)) if t.count.any() else -1 for t in (got, ref)]
    if land[0] != land[1] or land[1] < 0:
        return [f"touchdown at step {land[0]}, reference at {land[1]}"]
    end = land[1] + round(IMPACT_TAUS * TAU / scene.mj_model.opt.timestep)
    out = []
    gap = np.abs(_hull_points(scene, asset, got.qpos) - _hull_points(scene, asset, ref.qpos))
    gap = gap.max((1, 2))  # (T,) worst vertex coordinate per step
    if (bad := np.flatnonzero(gap[:end] > WINDOW_TOL)).size:
        out.append(f"window: vertices {gap[bad].max():.2e} m apart from step {bad[0]}")
    if bad := [t for t in range(end) if got.pairs[t] != ref.pairs[t]]:
        out.append(f"window: other touching pairs at steps {bad[:5]}")
    if (bad := np.flatnonzero(got.count[:end] != ref.count[:end])).size:
        out.append(f"window: other contact counts at steps {bad[:5].tolist()}")

    def usual(track):  # the pairs touching, and the count, at most of the rest steps
        rest = range(end, N_STEPS)
        pairs = {p for t in rest for p in track.pairs[t]}
        common = {p for p in pairs if 2 * sum(p in track.pairs[t] for t in rest) > len(rest)}
        values, n = np.unique(track.count[end:], return_counts=True)
        return common, int(values[n.argmax()])

    if usual(got) != usual(ref):
        out.append(f"rest: touching pairs / count {usual(got)} vs {usual(ref)}")
    if gap[-1] > REST_TOL:
        out.append(f"rest: vertices {gap[-1]:.2e} m apart at the last step")
    return out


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


@pytest.mark.parametrize("table_contact", [True, False])
def test_contacts_only_where_they_can_happen(scene, table_contact):
    """Hand-object, object-table and (unless ``hand_table_contact`` is off, the paper's RaiSim
    scenes) hand-table pairs collide; nothing else does."""
    if not table_contact:
        scene = build_scene(HAND, HAND.build(), SceneConfig(hand_table_contact=False))
    m, ix = scene.mj_model, scene.index
    hand = set(ix.hand_geom_ids)
    assert len(hand) == 5  # palm box + 4 capsules; the visual sphere stays off
    kind = {g: "hand" for g in hand} | {g: "object" for g in ix.piece_geom_ids}
    kind[ix.table_geom_id] = "table"
    allowed = {("hand", "object"), ("object", "table")} | (
        {("hand", "table")} if table_contact else set()
    )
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
    """`SceneConfig.solver` reaches the model; the benchmarks' ``--set scene.KEY=VALUE``
    overrides are typed."""
    from graspxl_jax.bench.env import bench_config
    from graspxl_jax.config import scene_config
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
    items = ["scene.max_contact_points=32", "scene.cone=elliptic", "scene.iterations=16"]
    cfg = scene_config(bench_config("mano", items), 4)
    got = (cfg.n_pieces, cfg.max_contact_points, cfg.cone, cfg.iterations)
    assert got == (4, 32, "elliptic", 16)
    for bad in (
        ["scene.nope=1"],
        ["scene.max_contact_points"],
        ["scene.iterations=four"],
        ["scene.table_half_size=1"],
        ["scene.cone=round"],
        ["cone=elliptic"],
    ):
        with pytest.raises(GraspXLError):
            scene_config(bench_config("mano", bad), 4)


def test_the_ab_knobs_reach_the_model(scene):
    """Issue 46's physics knobs: ``object_condim`` and ``object_torsional`` on every piece,
    ``hand_solref`` / ``hand_solimp`` on every colliding hand geom, ``finger_gain`` on the
    hand's own actuators' kp and force limits but not the wrist's; their defaults leave the
    model as it was; bad values are refused."""
    m0 = scene.mj_model
    cfg = SceneConfig(
        object_condim=4,
        object_torsional=0.02,
        hand_solref=(0.005, 1.0),
        hand_solimp=(0.5, 0.99, 0.0001, 0.5, 2.0),
        finger_gain=2.0,
    )
    m = build_scene(HAND, HAND.build(), cfg).mj_model
    pieces = [i for i in range(m.ngeom) if m.geom_contype[i] == OBJECT_BIT]
    hand = [i for i in range(m.ngeom) if m.geom_contype[i] == HAND_BIT]
    assert set(m0.geom_condim[pieces]) == {3} and set(m.geom_condim[pieces]) == {4}
    np.testing.assert_allclose(m0.geom_friction[pieces, 1], 0.005)
    np.testing.assert_allclose(m.geom_friction[pieces, 1], 0.02)
    np.testing.assert_allclose(m.geom_solref[hand], [[0.005, 1.0]] * len(hand))
    np.testing.assert_allclose(m.geom_solimp[hand, :3], [[0.5, 0.99, 0.0001]] * len(hand))
    np.testing.assert_array_equal(m.geom_solref[pieces], m0.geom_solref[pieces])
    wrist = slice(0, 6)
    np.testing.assert_array_equal(m.actuator_gainprm[wrist], m0.actuator_gainprm[wrist])
    np.testing.assert_allclose(m.actuator_gainprm[6:, 0], 2 * m0.actuator_gainprm[6:, 0])
    np.testing.assert_allclose(m.actuator_biasprm[6:, 1], 2 * m0.actuator_biasprm[6:, 1])
    np.testing.assert_allclose(m.actuator_biasprm[6:, 2], m0.actuator_biasprm[6:, 2])  # kv
    np.testing.assert_allclose(m.actuator_forcerange, 2 * m0.actuator_forcerange)
    for bad in (
        dict(object_condim=2),
        dict(hand_solref=(0.01,)),
        dict(hand_solimp=(0.9, 0.95)),
        dict(finger_gain=0.0),
        dict(object_torsional=-1.0),
    ):
        with pytest.raises(SceneError):
            SceneConfig(**bad)


def test_generator_bench_refuses_a_bad_scene_override(capsys):
    from graspxl_jax.bench.generate import main

    assert main(["--set", "scene.iterations=two", "--batch", "1"]) == 2
    out = capsys.readouterr()
    assert "iterations" in out.err and not out.out  # stdout stays for the JSON report
    assert main(["--scene", "iterations=2", "--batch", "1"]) == 2  # the old spelling
    assert "--set scene.iterations=2" in capsys.readouterr().err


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


def test_oracle_tolerances_fit_the_scene(scene):
    """The tolerances above assume this step, gravity and contact time constant."""
    m, ix = scene.mj_model, scene.index
    assert m.opt.timestep == 0.005 and m.opt.gravity[2] == pytest.approx(-9.81)
    geoms = [ix.table_geom_id, *ix.piece_geom_ids]
    np.testing.assert_array_equal(m.geom_solref[geoms], [[TAU, 1.0]] * len(geoms))
    assert REST_TOL == pytest.approx(2 * 9.81 * m.opt.timestep * TAU)


def test_batched_worlds_match_single_object_mjx(scene, assets16, batched_run, single_runs):
    for w, run in single_runs.items():
        assert (
            _oracle_violations(scene, assets16[w], _mjx_track(batched_run, w), _mjx_track(run))
            == []
        )


def test_batched_worlds_are_isolated(batched_run, altered_run):
    """Worlds 1 and 2 of one compiled batch, given the same model rows and start, are bit-identical
    at every step whatever the other 14 worlds hold: nothing flows between worlds. (Exact: the
    same program on the same inputs; no tolerance to tune.)"""
    rows, altered = altered_run
    assert rows[0] != 0 and list(rows[1:3]) == [1, 2] and set(rows[3:]) == set(range(3, 16))
    for w in (1, 2):
        for a, b in zip(jax.tree.leaves(batched_run), jax.tree.leaves(altered), strict=True):
            np.testing.assert_array_equal(a[w], b[w])


def test_oracle_detects_another_worlds_object(scene, assets16, altered_run, single_runs):
    """World 0 run with the dumbbell's model row fails the box's oracle, in its window."""
    _, altered = altered_run
    found = _oracle_violations(
        scene, assets16[0], _mjx_track(altered, 0), _mjx_track(single_runs[0])
    )
    assert found and found[0].startswith("touchdown"), found


def test_batched_worlds_match_native_mujoco(scene, assets16, batched_run):
    qpos, ctrl = _start(scene)
    for w in ORACLE_WORLDS:
        asset = assets16[w]
        own = build_scene(
            HAND, HAND.build(), dataclasses.replace(scene.config, n_pieces=asset.n_pieces), asset
        )
        ref = _native_track(own.mj_model, qpos, ctrl)
        assert ref.count[-1] > 0
        assert _oracle_violations(scene, asset, _mjx_track(batched_run, w), ref) == [], w


def test_unused_slots_never_touch(scene, batch16, assets16, batched_run):
    _, (_, dist, geom) = batched_run  # (N, T, ncon), (N, T, ncon, 2)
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


# ---------------------------------------------------------------- isolation under hand contact
PRESS_TARGET = 0.055  # m above the table top: the wrist's PD target in the press
PRESS_ROWS = np.array([0, 3, 2, 1, *range(15, 3, -1)])  # worlds 0, 2 keep their objects


def _press_start(scene, template):
    """The drop with the hand palm down over the object (wrist_ry = pi/2 turns the palm normal
    to -z; the palm box spans x in [-4, 4] cm, y in [-4, 4] cm, its underside 1 cm below the
    wrist), starting 8 cm above the table top and driven down to `PRESS_TARGET`: its underside
    5 mm into every object taller than 4.5 cm at rest (the box, the cluster, the ball, ...),
    while the dumbbell (3 cm) and the small random objects stay clear of it."""
    ix, m = scene.index, scene.mj_model
    top = scene.config.table_top
    qpos = np.array(m.qpos0)
    qpos[list(ix.wrist_qpos_adr)] = [-0.04, 0.0, top + 0.09, 0.0, np.pi / 2, 0.0]
    qpos[ix.object_qpos_adr + 2] = top + DROP
    ctrl = np.zeros(m.nu)
    ctrl[list(ix.wrist_actuator_ids)] = [-0.04, 0.0, top + PRESS_TARGET, 0.0, np.pi / 2, 0.0]
    return template.replace(
        qpos=jnp.asarray(qpos, template.qpos.dtype), ctrl=jnp.asarray(ctrl, template.ctrl.dtype)
    )


@pytest.fixture(scope="session")
def press_runs(scene, batch16, start_data, run_batched):
    """The compiled batch from the press: every world its own object, then `PRESS_ROWS`."""
    start = _press_start(scene, start_data)
    model_v = jax.tree.map(
        lambda x, a: x if a is None else x[jnp.asarray(PRESS_ROWS)], batch16.models, batch16.in_axes
    )
    return run_batched(batch16.model_v, start), run_batched(model_v, start)


def _hand_object_touches(scene, run) -> np.ndarray:
    """``(N, T)`` number of touching hand-object contacts per world and step."""
    _, (_, dist, geom) = run
    hand, pieces = np.array(scene.index.hand_geom_ids), np.array(scene.index.piece_geom_ids)
    g0, g1 = geom[..., 0], geom[..., 1]
    pair = (np.isin(g0, hand) & np.isin(g1, pieces)) | (np.isin(g1, hand) & np.isin(g0, pieces))
    return (pair & (dist < TOUCH)).sum(-1)


def test_batched_worlds_are_isolated_under_hand_contact(scene, batched_run, press_runs):
    """With the palm pressing on the object (measured: touching from step ~25 on, 173 and 178
    of the 200 steps in worlds 0 and 2), worlds 0 and 2 are bit-identical whatever the other
    14 worlds hold (exact, as the drop's isolation). Two checks that the test can fail: the
    press changes the object's motion (its rest pose differs from the hand-free drop's by more
    than a millimetre), and a world given another object (world 3: the ball, then the dumbbell
    that stays clear of the palm) moves its hand otherwise."""
    own, other = press_runs
    assert list(PRESS_ROWS[[0, 2]]) == [0, 2] and sorted(PRESS_ROWS) == list(range(16))
    touches = _hand_object_touches(scene, own)
    for w in (0, 2):
        assert (touches[w] > 0).sum() >= 100, (w, (touches[w] > 0).sum())
        for a, b in zip(jax.tree.leaves(own), jax.tree.leaves(other), strict=True):
            np.testing.assert_array_equal(a[w], b[w])
        pressed, free = _object_pose(scene, own[1][0][w]), _object_pose(scene, batched_run[1][0][w])
        assert np.abs(pressed[-1, :3] - free[-1, :3]).max() > 1e-3, w
    assert (_hand_object_touches(scene, other)[3] == 0).all() and (touches[3] > 0).any()
    hand = list(scene.index.wrist_qpos_adr) + list(scene.index.finger_qpos_adr)
    moved = np.abs(own[1][0][3][:, hand] - other[1][0][3][:, hand]).max()
    assert moved > 1e-4, moved


def test_hand_box_capsules_turns_each_box_along_its_longest_side(scene):
    """``hand_box_capsules`` (the MJX parity diagnosis of Allegro's box fingers): every box of
    the hand becomes the capsule along the box's longest side, in the box's place, of its larger
    other half width and its length; off, the model keeps its boxes."""
    from graspxl_jax.scene.build import _box_to_capsule

    s = mujoco.MjSpec()
    body = s.worldbody.add_body(
        name="b", quat=Rotation.from_rotvec([0.3, -0.2, 0.5]).as_quat()[[3, 0, 1, 2]]
    )
    halves = ([0.05, 0.01, 0.02], [0.01, 0.04, 0.015], [0.012, 0.01, 0.03])
    for k, half in enumerate(halves):
        turn = Rotation.from_rotvec([0.1 * k, 0.4, -0.2 * k]).as_quat()[[3, 0, 1, 2]]
        body.add_geom(
            name=f"g{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=[0.1 * k, 0, 0], quat=turn
        )
    boxes = s.compile()
    for g in s.worldbody.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        _box_to_capsule(g)
    caps = s.compile()
    db, dc = mujoco.MjData(boxes), mujoco.MjData(caps)
    mujoco.mj_forward(boxes, db)
    mujoco.mj_forward(caps, dc)
    for k, half in enumerate(halves):
        axis = int(np.argmax(half))
        assert caps.geom_type[k] == mujoco.mjtGeom.mjGEOM_CAPSULE
        np.testing.assert_allclose(dc.geom_xpos[k], db.geom_xpos[k], atol=1e-12)
        box_axis = db.geom_xmat[k].reshape(3, 3)[:, axis]
        cap_axis = dc.geom_xmat[k].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(abs(box_axis @ cap_axis), 1.0, atol=1e-9)
        radius = max(h for i, h in enumerate(half) if i != axis)
        np.testing.assert_allclose(caps.geom_size[k, :2], [radius, half[axis] - radius])

    m = build_scene(HAND, HAND.build(), SceneConfig(hand_box_capsules=True)).mj_model
    palm = m.geom(HAND_PREFIX + "palm").id
    assert scene.mj_model.geom_type[palm] == mujoco.mjtGeom.mjGEOM_BOX
    assert m.geom_type[palm] == mujoco.mjtGeom.mjGEOM_CAPSULE
    table = m.geom("table").id
    assert m.geom_type[table] == mujoco.mjtGeom.mjGEOM_BOX  # the table is not the hand's
