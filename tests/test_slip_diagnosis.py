"""The pure parts of experiments/slip_diagnosis.py: cone margins, finger names, loss steps."""

import importlib.util
import pathlib

import mujoco
import numpy as np
import pytest

_PATH = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "slip_diagnosis.py"
_spec = importlib.util.spec_from_file_location("slip_diagnosis", _PATH)
slip = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(slip)


def test_cone_margin_pyramidal_and_elliptic():
    normal = np.array([10.0, 10.0, 10.0, 0.0])
    tangent = np.array([[0.0, 0.0], [15.0, 15.0], [18.0, 24.0], [1.0, 0.0]])
    pyr = slip.cone_margin(normal, tangent, 3.0, pyramidal=True)
    ell = slip.cone_margin(normal, tangent, 3.0, pyramidal=False)
    np.testing.assert_allclose(pyr[:3], [1.0, 0.0, 1.0 - 42.0 / 30.0])  # L1: |15| + |15| = 30
    np.testing.assert_allclose(ell[:3], [1.0, 1.0 - np.hypot(15, 15) / 30.0, 0.0])  # 30 = 3 x 10
    assert np.isnan(pyr[3]) and np.isnan(ell[3])  # no normal force, no margin


def test_cone_margin_of_a_mujoco_sliding_contact():
    """A box dragged across a plane slides: its contacts sit on the pyramid's edge."""
    xml = """<mujoco><option timestep="0.002" cone="pyramidal"/><worldbody>
      <geom type="plane" size="1 1 .1" friction="0.5"/>
      <body pos="0 0 0.05"><freejoint/><geom type="box" size=".05 .05 .05" mass="1"
        friction="0.5"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for _ in range(200):
        d.xfrc_applied[1, 0] = 6.0  # > mu m g = 4.9 N: it slides (and does not tip)
        mujoco.mj_step(m, d)
    f = np.zeros(6)
    margins = []
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f)
        margins.append(slip.cone_margin(f[0], f[1:3], d.contact[i].friction[0]))
    assert d.ncon > 0 and np.all(np.abs(margins) < 0.02)


@pytest.mark.parametrize(
    "link, finger",
    [
        ("palm", "palm"),
        ("thumb2", "thumb"),
        ("rh_ffdistal", "index"),
        ("rh_lfmetacarpal", "little"),
        ("rh_thbase", "thumb"),
        ("rh_palm", "palm"),
        ("pinky_dp", "little"),
        ("middle3", "middle"),
        ("rh_ffmiddle", "index"),
        ("rh_thmiddle", "thumb"),
    ],
)
def test_finger_of(link, finger):
    assert slip.finger_of(link) == finger


def test_loss_step_and_object_key():
    assert slip.loss_step(np.array([0, 2, 3, 0, 1, 0, 0])) == 5
    assert slip.loss_step(np.array([1, 1])) == 2
    assert slip.loss_step(np.zeros(3)) == 0
    a = slip.object_key("/work/main/objects/../../shared/objects/ycb/028_skillet_lid.ply")
    assert a == slip.object_key("../../shared/objects/ycb/028_skillet_lid.ply")
    assert a == "ycb/028_skillet_lid.ply"
