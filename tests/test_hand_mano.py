"""The MANO-topology capsule hand: counts, canonical frame, open pose, PD, MANO-file path."""

from __future__ import annotations

import dataclasses
import pickle

import mujoco
import numpy as np
import pytest
import scipy.sparse

from graspxl_jax.env.poses import closed_pose, grasp_targets
from graspxl_jax.errors import HandError
from graspxl_jax.hands.mano import (
    FINGERS,
    HAND_CONAFFINITY,
    HAND_CONTYPE,
    MANO,
    anthropometric_geometry,
    build_mano,
)
from graspxl_jax.hands.mano_pkl import MANO_PARENTS, build_mano_from_pkl
from graspxl_jax.hands.spec import HAND_PREFIX, WRIST_JOINTS, mount_on_wrist
from graspxl_jax.scene.build import SceneConfig, build_scene

pytestmark = pytest.mark.xdist_group("mano")

TIMESTEP = SceneConfig().timestep  # s, the scene's physics step
PD_STEPS = round(1.0 / TIMESTEP)  # native steps (1 s)
PD_TOL = 0.03  # rad
N_VERTS = 778


def _mounted(bare: mujoco.MjSpec) -> mujoco.MjModel:
    spec = mount_on_wrist(bare, MANO)
    spec.option.timestep = TIMESTEP
    return spec.compile()


def _set_pose(model: mujoco.MjModel, data: mujoco.MjData, pose) -> None:
    data.qpos[:] = 0.0
    for joint, angle in pose:
        data.qpos[model.joint(HAND_PREFIX + joint).qposadr[0]] = angle
    mujoco.mj_forward(model, data)


@pytest.fixture(scope="session")
def model() -> mujoco.MjModel:
    return _mounted(build_mano())


@pytest.fixture(scope="session")
def open_data(model) -> mujoco.MjData:
    data = mujoco.MjData(model)
    _set_pose(model, data, MANO.open_pose)
    return data


def _hand_geoms(model: mujoco.MjModel) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]


def test_counts(model):
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    finger = [j for j in range(model.njnt) if model.joint(j).name.startswith(HAND_PREFIX)]
    assert [model.joint(j).name for j in range(6)] == list(WRIST_JOINTS)
    assert len(finger) == 45 and all(model.jnt_type[j] == hinge for j in finger)
    assert model.nv == 51 and model.nu == 51
    assert len(MANO.links) == 16
    assert sum(model.body(i).name.startswith(HAND_PREFIX) for i in range(model.nbody)) == 16
    for name in MANO.links:
        model.body(HAND_PREFIX + name)
    for name in (*MANO.fingertips, *MANO.midpoint_sites):
        model.site(HAND_PREFIX + name)
    np.testing.assert_allclose(model.actuator_ctrlrange[6:], model.jnt_range[6:])
    allowed = {int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_BOX)}
    assert {int(model.geom_type[g]) for g in _hand_geoms(model)} == allowed
    assert 0.35 < model.body_subtreemass[model.body(HAND_PREFIX + "palm").id] < 0.45


def test_canonical_frame(model):
    """Middle knuckle on +z, index toward the thumb on +y, flexion curls toward +x."""
    data = mujoco.MjData(model)
    _set_pose(model, data, ())
    knuckle = data.xpos[model.body(HAND_PREFIX + "middle1").id]
    np.testing.assert_allclose(knuckle[:2], 0.0, atol=1e-9)
    assert knuckle[2] > 0.06
    assert data.xpos[model.body(HAND_PREFIX + "index1").id][1] > 0.01
    assert data.xpos[model.body(HAND_PREFIX + "little1").id][1] < -0.01
    assert data.site_xpos[model.site(HAND_PREFIX + "thumb_tip").id][1] > 0.05
    tips = [model.site(HAND_PREFIX + f"{f}_tip").id for f in FINGERS]
    straight = data.site_xpos[tips].copy()
    _set_pose(model, data, [(f"{f}{k}_flex", 0.5) for f in FINGERS for k in (1, 2, 3)])
    assert (data.site_xpos[tips][:, 0] > straight[:, 0] + 0.01).all()


def test_open_pose_has_no_self_contact(model, open_data):
    assert open_data.ncon == 0
    parent = model.body_parentid
    gap = np.inf
    geoms = _hand_geoms(model)
    for a in geoms:
        for b in geoms:
            ba, bb = model.geom_bodyid[a], model.geom_bodyid[b]
            if a < b and ba != bb and parent[ba] != bb and parent[bb] != ba:
                gap = min(gap, mujoco.mj_geomDistance(model, open_data, a, b, 0.05, None))
    assert gap > 0.0


def test_contact_bits_hand_touches_objects_only():
    """Hand geoms are 2/1: hand-hand never pairs, an object with contype=1 conaffinity=3 does."""
    spec = mount_on_wrist(build_mano(), MANO)
    probe = spec.worldbody.add_body(name="probe", pos=[0.02, 0.0, 0.04])
    probe.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], contype=1, conaffinity=3)
    model = spec.compile()
    for g in _hand_geoms(model)[:-1]:
        assert (model.geom_contype[g], model.geom_conaffinity[g]) == (
            HAND_CONTYPE,
            HAND_CONAFFINITY,
        )
    data = mujoco.MjData(model)
    _set_pose(model, data, MANO.open_pose)
    pairs = {tuple(sorted(data.contact.geom[i])) for i in range(data.ncon)}
    assert pairs == {(model.geom("hand/palm_col").id, model.ngeom - 1)}


def test_pd_reaches_random_target(model, open_data):
    """From the open pose, a random in-range target is within PD_TOL after PD_STEPS steps."""
    data = mujoco.MjData(model)
    data.qpos[:] = open_data.qpos
    lo, hi = model.actuator_ctrlrange[6:].T
    data.ctrl[6:] = np.random.default_rng(0).uniform(lo, hi)
    for _ in range(PD_STEPS):
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all()
    err = np.abs(data.actuator_length[6:] - data.ctrl[6:])
    assert err.max() < PD_TOL, model.actuator(6 + int(err.argmax())).name
    assert np.abs(data.qpos[:6]).max() < 1e-3


def test_grasp_pose_opposes_the_thumb():
    """The env's closed targets bring the thumb tip onto the index and middle fingertips
    (within 2.5 cm of their mean; over 7 cm away in the open pose), where the range rule alone
    leaves it over 5 cm away, closing toward the wrist. Unlisted joints follow the range rule."""
    scene = build_scene(MANO, build_mano(), SceneConfig(n_pieces=1))
    m, acts = scene.mj_model, np.asarray(scene.index.finger_actuator_ids)
    joints = [m.joint(int(m.actuator_trnid[a, 0])).name[len(HAND_PREFIX) :] for a in acts]

    def tip_gap(targets) -> float:
        data = mujoco.MjData(m)
        _set_pose(m, data, list(zip(joints, targets, strict=True)))
        tip = {n: data.site(HAND_PREFIX + f"{n}_tip").xpos for n in ("thumb", "index", "middle")}
        return float(np.linalg.norm(tip["thumb"] - 0.5 * (tip["index"] + tip["middle"])))

    closed, moving = grasp_targets(scene, closure=0.8)
    rule, rule_moving = closed_pose(m.actuator_ctrlrange[acts], 0.8)
    given = dict(MANO.grasp_pose)
    for i, name in enumerate(joints):
        if name in given:
            assert moving[i] and closed[i] == pytest.approx(given[name])
        else:
            assert (closed[i], moving[i]) == (rule[i], rule_moving[i])
    opened = np.array([dict(MANO.open_pose).get(n, 0.0) for n in joints])
    assert tip_gap(np.where(moving, closed, opened)) < 0.025  # the held joints stay open
    assert tip_gap(opened) > 0.07
    assert tip_gap(np.where(rule_moving, rule, opened)) > 0.05

    bad = dataclasses.replace(MANO, grasp_pose=(("thumb9_flex", 0.1),))
    with pytest.raises(ValueError, match="thumb9_flex"):
        grasp_targets(build_scene(bad, build_mano(), SceneConfig(n_pieces=1)), closure=0.8)


# ---------------------------------------------------------------- MANO file (synthetic data) --


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def synthetic_mano(rng: np.random.Generator) -> tuple[dict, np.ndarray]:
    """MANO-format arrays built around the anthropometric skeleton, in a random frame.

    Each joint's regressor row averages a ring of 6 vertices around it; each link's vertices
    lie on a cylinder of its capsule radius around its bone; the distal links also own a vertex
    at the fingertip; the remaining vertices fill the palm box and belong to the wrist.

    Returns:
      The pickle dict and the (16, 3) canonical joint centres it encodes.
    """
    geo = anthropometric_geometry()
    ends = [geo.tips[(j - 1) // 3] if j % 3 == 0 else geo.joints[j + 1] for j in range(1, 16)]
    verts, owner = [], []

    def around(centre, axis, radius, t_end, n, joint):
        axis_n = axis / np.linalg.norm(axis)
        u = np.cross(axis_n, [1.0, 0.0, 0.0] if abs(axis_n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis_n, u)
        ang = np.arange(n) * 2 * np.pi / n if t_end == 0 else rng.uniform(0, 2 * np.pi, n)
        t = np.zeros(n) if t_end == 0 else rng.uniform(0, t_end, n)
        pts = (
            centre
            + t[:, None] * axis
            + radius * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
        )
        verts.extend(pts)
        owner.extend([joint] * n)

    for j in range(16):
        bone = ends[j - 1] - geo.joints[j] if j else np.array([0.0, 0.0, 1.0])
        around(geo.joints[j], bone, geo.radii[j - 1] if j else 0.01, 0, 6, j)
    for j in range(1, 16):
        around(geo.joints[j], ends[j - 1] - geo.joints[j], geo.radii[j - 1], 1.0, 38, j)
        if j % 3 == 0:
            verts.append(ends[j - 1])
            owner.append(j)
    n_palm = N_VERTS - len(verts)
    verts.extend(geo.palm_center + rng.uniform(-1, 1, (n_palm, 3)) * geo.palm_half)
    owner.extend([0] * n_palm)
    verts, owner = np.array(verts), np.array(owner)

    regressor = np.zeros((16, N_VERTS))
    for j in range(16):
        regressor[j, 6 * j : 6 * j + 6] = 1.0 / 6.0
    weights = np.eye(16)[owner] + rng.uniform(0, 0.02, (N_VERTS, 16))
    rot, offset = _rotation(rng), rng.normal(size=3) * 0.1
    kintree = np.array([[2**32 - 1, *MANO_PARENTS[1:]], list(range(16))], dtype=np.int64)
    arrays = {
        "v_template": verts @ rot.T + offset,
        "J_regressor": scipy.sparse.csc_matrix(regressor),
        "weights": weights / weights.sum(1, keepdims=True),
        "shapedirs": rng.normal(size=(N_VERTS, 3, 10)) * 1e-3,
        "kintree_table": kintree,
        "f": rng.integers(0, N_VERTS, (1538, 3)),
        "posedirs": np.zeros((N_VERTS, 3, 135)),
        "hands_components": np.eye(45),
        "hands_mean": np.zeros(45),
    }
    return arrays, geo.joints


def _write(path, obj) -> str:
    with open(path, "wb") as f:
        pickle.dump(obj, f)
    return str(path)


@pytest.fixture(scope="session")
def synthetic(tmp_path_factory):
    arrays, joints = synthetic_mano(np.random.default_rng(1))
    return _write(tmp_path_factory.mktemp("mano") / "MANO_RIGHT.pkl", arrays), arrays, joints


def _names(model: mujoco.MjModel) -> dict[str, list[str]]:
    return {
        "body": [model.body(i).name for i in range(model.nbody)],
        "joint": [model.joint(i).name for i in range(model.njnt)],
        "actuator": [model.actuator(i).name for i in range(model.nu)],
        "site": [model.site(i).name for i in range(model.nsite)],
    }


def test_pkl_builds_same_topology(model, synthetic):
    path, _, joints = synthetic
    fitted = _mounted(build_mano_from_pkl(path))
    assert _names(fitted) == _names(model)
    np.testing.assert_allclose(fitted.jnt_range, model.jnt_range)
    data = mujoco.MjData(fitted)
    mujoco.mj_forward(fitted, data)
    hand_bodies = [fitted.body(HAND_PREFIX + n).id for n in MANO.links]
    order = [0, *[1 + 3 * i + k for i in range(5) for k in range(3)]]  # MANO.links order
    np.testing.assert_allclose(data.xpos[hand_bodies], joints[order], atol=1e-9)
    capsules = fitted.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert capsules.sum() == 15
    np.testing.assert_allclose(fitted.geom_size[capsules], model.geom_size[capsules], atol=1e-9)


def test_pkl_betas_change_the_shape(synthetic):
    path, _, _ = synthetic
    a = build_mano_from_pkl(path).compile()
    b = build_mano_from_pkl(path, betas=np.full(10, 3.0)).compile()
    assert a.nbody == b.nbody and not np.allclose(a.body_pos, b.body_pos)
    with pytest.raises(HandError, match="betas"):
        build_mano_from_pkl(path, betas=np.zeros(11))


@pytest.mark.parametrize(
    "case, match",
    [
        ("missing", "not found"),
        ("garbage", "not a readable MANO pickle"),
        ("list", "expected a dict"),
        ("no_weights", "missing MANO keys"),
        ("bad_shape", "J_regressor has shape"),
        ("bad_tree", "kinematic tree"),
        ("chumpy", "chumpy"),
    ],
)
def test_pkl_bad_inputs_raise_hand_error(tmp_path, synthetic, case, match):
    _, arrays, _ = synthetic
    path = tmp_path / "bad.pkl"
    if case == "garbage":
        path.write_bytes(b"not a pickle at all")
    elif case == "list":
        _write(path, [1, 2, 3])
    elif case == "no_weights":
        _write(path, {k: v for k, v in arrays.items() if k != "weights"})
    elif case == "bad_shape":
        _write(path, arrays | {"J_regressor": np.zeros((15, N_VERTS))})
    elif case == "bad_tree":
        _write(path, arrays | {"kintree_table": np.zeros((2, 16), dtype=np.int64)})
    elif case == "chumpy":
        path.write_bytes(b"cchumpy.ch\nCh\n.")  # a pickle that imports chumpy's array class
    with pytest.raises(HandError, match=match):
        build_mano_from_pkl(path)
