"""The Faive P0 hand: counts, canonical frame, couplings, open pose, PD tracking."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from graspxl_jax.hands.faive import DIP_COUPLING, FAIVE, FINGERS, build_faive
from graspxl_jax.hands.mano import HAND_CONAFFINITY, HAND_CONTYPE
from graspxl_jax.hands.spec import HAND_PREFIX, WRIST_JOINTS, mount_on_wrist
from graspxl_jax.scene.build import SceneConfig

pytestmark = pytest.mark.xdist_group("faive")

TIMESTEP = SceneConfig().timestep  # s, the scene's physics step
PD_STEPS = round(1.0 / TIMESTEP)  # native steps (1 s)
PD_TOL = 0.03  # rad
COUPLING_TOL = 1e-4  # rad, joint equalities after PD_STEPS


def _set_pose(model: mujoco.MjModel, data: mujoco.MjData, pose) -> None:
    data.qpos[:] = 0.0
    for joint, angle in pose:
        data.qpos[model.joint(HAND_PREFIX + joint).qposadr[0]] = angle
    mujoco.mj_forward(model, data)


def _qpos(model: mujoco.MjModel, data: mujoco.MjData, joint: str) -> float:
    return float(data.qpos[model.joint(HAND_PREFIX + joint).qposadr[0]])


@pytest.fixture(scope="session")
def model() -> mujoco.MjModel:
    spec = mount_on_wrist(build_faive(), FAIVE)
    spec.option.timestep = TIMESTEP
    return spec.compile()


@pytest.fixture(scope="session")
def open_data(model) -> mujoco.MjData:
    data = mujoco.MjData(model)
    _set_pose(model, data, FAIVE.open_pose)
    return data


def test_counts(model):
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    assert [model.joint(j).name for j in range(6)] == list(WRIST_JOINTS)
    assert model.njnt == 36 and all(model.jnt_type[6:] == hinge)  # 30 finger hinges
    assert model.nu == 17  # 6 wrist + 11 finger actuators
    assert model.neq == 19 and model.njnt - 6 - model.neq == 11  # 11 independent finger DoF
    assert len(FAIVE.links) == 17
    for name in FAIVE.links:
        model.body(HAND_PREFIX + name)
    for name in (*FAIVE.fingertips, *FAIVE.midpoint_sites):
        model.site(HAND_PREFIX + name)
    for g in range(model.ngeom):
        if model.geom_contype[g] or model.geom_conaffinity[g]:
            assert model.geom_type[g] in (
                int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                int(mujoco.mjtGeom.mjGEOM_BOX),
            )
            assert (model.geom_contype[g], model.geom_conaffinity[g]) == (
                HAND_CONTYPE,
                HAND_CONAFFINITY,
            )
            assert int(model.geom_bodyid[g]) in {
                model.body(HAND_PREFIX + n).id for n in FAIVE.links
            }
    assert 0.2 < model.body_subtreemass[model.body(HAND_PREFIX + "palm").id] < 0.3


def test_canonical_frame(model, open_data):
    """Thumb on +y, middle knuckle near +z, flexion curls toward +x, opened thumb palmar."""
    data = mujoco.MjData(model)
    _set_pose(model, data, ())
    knuckle = data.xpos[model.body(HAND_PREFIX + "middle_pp").id]
    assert knuckle[1] == pytest.approx(0.0, abs=1e-9) and knuckle[2] > 0.08
    assert abs(knuckle[0]) < 0.15 * knuckle[2]  # within 9 degrees of +z
    assert data.xpos[model.body(HAND_PREFIX + "index_pp").id][1] > 0.01
    assert data.xpos[model.body(HAND_PREFIX + "pinky_pp").id][1] < -0.01
    assert data.site_xpos[model.site(HAND_PREFIX + "thumb_tip").id][1] > 0.05
    tips = [model.site(HAND_PREFIX + f"{f}_tip").id for f in FINGERS]
    straight = data.site_xpos[tips].copy()
    _set_pose(model, data, [(f"{f}_pp2mp", 0.5) for f in FINGERS])
    assert (data.site_xpos[tips][:, 0] > straight[:, 0] + 0.005).all()
    assert open_data.site_xpos[model.site(HAND_PREFIX + "thumb_tip").id][0] > 0.03


def test_open_pose_has_no_self_contact(model, open_data):
    """No contacts, and every non-adjacent pair of hand geoms is apart."""
    assert open_data.ncon == 0
    excluded = {int(s) for s in model.exclude_signature}
    geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    gap = np.inf
    for a in geoms:
        for b in geoms:
            ba, bb = sorted((int(model.geom_bodyid[a]), int(model.geom_bodyid[b])))
            adjacent = model.body_parentid[bb] == ba or (ba << 16) + bb in excluded
            if a < b and ba != bb and not adjacent:
                gap = min(gap, mujoco.mj_geomDistance(model, open_data, a, b, 0.05, None))
    assert gap > 0.0


def test_pd_reaches_random_target_and_couplings_hold(model, open_data):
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
    for f in FINGERS:
        pip = _qpos(model, data, f"{f}_pp2mp")
        assert _qpos(model, data, f"{f}_pp2mp_virt") == pytest.approx(pip, abs=COUPLING_TOL)
        assert _qpos(model, data, f"{f}_mp2dp_virt") == pytest.approx(
            DIP_COUPLING * pip, abs=COUPLING_TOL
        )
        assert _qpos(model, data, f"{f}_mp2dp") == pytest.approx(
            DIP_COUPLING * pip, abs=COUPLING_TOL
        )
        mcp = _qpos(model, data, f"root2{f}_pp")
        assert _qpos(model, data, f"root2{f}_pp_virt") == pytest.approx(mcp, abs=COUPLING_TOL)
