"""Feature oracle for the robot hands (Shadow, Allegro, LEAP, Faive) against native MuJoCo.

MANO has its oracle on MJX (`test_env_features`) and on the native readout
(`test_physics_native`); these tests hold the other four hands to MuJoCo itself, on the native
backend (the subject is the hand's features, not MJX, and the native env compiles in seconds on
a CPU). Each hand's env is the smoke tests' (`helpers.rollout`, one box, native), shared through
its xdist group; the tests add no compile of their own beyond a few small eager ops.

The expected values are computed from the ``MjData`` of ``mj_forward`` / ``mj_step`` and the
hand's names (`HandSpec` links, midpoint sites, `WRIST_JOINTS`), not from the scene's index, so
a wrong index, link map or frame convention fails here. Two states per hand:

- a contact probe (`helpers.contact_probe`: the open hand palm down, lowered until a hand geom
  penetrates the box by 3 mm), read by the backend's ``init`` (a forward pass at rest);
- one control step from that probe (the hand's PD pushing on the box, so velocities are not
  zero), against a plain ``mj_step`` loop from the same state.

Tolerances: the readout is a float32 copy of MuJoCo's float64 numbers, so positions, frames
and quaternions within 2e-5 (float32 of ~0.6 m is 6e-8; 2e-5 leaves room for the float32
frame products of the nearest-point and error terms), velocities within 1e-5 + 1e-6 relative;
contact flags exact; per-link normal-force sums within 1e-3 relative + 1e-5 N (float32).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from helpers import contact_probe, rollout

from graspxl_jax.env import Objective, compute_features, static_maps
from graspxl_jax.hands import HAND_PREFIX, hand_spec
from graspxl_jax.hands.spec import WRIST_BODY, WRIST_JOINTS
from graspxl_jax.rotations import heading_roll_frame

HANDS = ("shadow", "allegro", "leap", "faive")
ATOL = 2e-5  # m, rad: float32 copies of float64 poses
VEL_ATOL, VEL_RTOL = 1e-5, 1e-6  # float32 copies of velocities up to ~100


def _per_hand(names):
    return [pytest.param(n, marks=pytest.mark.xdist_group(f"env-{n}")) for n in names]


class Probe:
    """One hand's env (the smoke tests'), its contact probe and a hand-made objective."""

    def __init__(self, hand: str):
        self.hand = hand
        self.spec = hand_spec(hand)
        r = rollout(hand)
        self.env, self.scene = r.env, r.scene
        self.physics = self.env.unwrapped.physics
        self.model = self.physics.models[int(self.env.object_index[0])]
        # float32, as the backend receives them: MuJoCo then starts both runs from the same
        # state (float64 probe values stepped against their float32 copies differ by 2e-5 in
        # velocity after one step, the stiff contact amplifying the 1e-8 m rounding).
        self.qpos, self.ctrl = (x.astype(np.float32) for x in contact_probe(self.env, 0))
        self.obj = type(self.env.objects)(*[x[0] for x in self.env.objects])
        points = np.asarray(self.obj.points)
        # An objective off the probe's pose (heading 20 deg off straight down, a roll, a
        # midpoint above the object) and half the object graspable (x < 0 in its frame), so
        # that every error and both contact labels are non-trivial.
        heading = np.array([0.3, -0.2, -1.0])
        self.objective = Objective(
            heading=jnp.asarray(heading / np.linalg.norm(heading), jnp.float32),
            roll=jnp.asarray(0.7, jnp.float32),
            midpoint=jnp.asarray(np.asarray(self.obj.rest_pos) + [0.01, 0.0, 0.05], jnp.float32),
            graspable=jnp.asarray(points[:, 0] < 0, jnp.float32),
        )
        maps = static_maps(self.scene.mj_model, self.scene.index)

        def features(data):
            ro = self.physics.readout(data)
            return ro, compute_features(ro, self.scene.index, maps, self.obj, self.objective, 100.0)

        self._features = jax.jit(features)

    def features(self, data):
        """The backend's `Readout` and `compute_features` of one world's ``data`` (numpy)."""
        return jax.tree.map(np.asarray, self._features(data))

    def init(self):
        world = jnp.asarray(self.env.object_index[0])
        return self.physics.init(world, jnp.asarray(self.qpos), jnp.asarray(self.ctrl))

    def mj_data(self):
        """Native data at the probe after ``mj_forward`` (the backend's ``init``)."""
        d = mujoco.MjData(self.model)
        d.qpos[:], d.ctrl[:] = self.qpos, self.ctrl
        mujoco.mj_forward(self.model, d)
        return d


_PROBES: dict[str, Probe] = {}


@pytest.fixture
def probe(hand):
    if hand not in _PROBES:
        _PROBES[hand] = Probe(hand)
    return _PROBES[hand]


def _ids(m, kind, names):
    return [mujoco.mj_name2id(m, kind, HAND_PREFIX + n) for n in names]


def _link_of_geom(m, link_bodies: list[int], g: int) -> int:
    """The link a hand geom belongs to: its body's nearest ancestor (itself included) among the
    links. Every colliding hand geom must have one (asserted)."""
    b = int(m.geom_bodyid[g])
    while b > 0 and b not in link_bodies:
        b = int(m.body_parentid[b])
    assert b in link_bodies, f"geom {m.geom(g).name} is on no link"
    return link_bodies.index(b)


def _expected_kinematics(p: Probe, d) -> dict[str, np.ndarray]:
    """Every kinematic feature from MuJoCo's data and the hand's names."""
    m, spec, obj = p.model, p.spec, p.objective
    links = _ids(m, mujoco.mjtObj.mjOBJ_BODY, spec.links)
    mids = _ids(m, mujoco.mjtObj.mjOBJ_SITE, spec.midpoint_sites)
    wrist_j = [m.joint(n).id for n in WRIST_JOINTS]
    finger_j = [
        j for j in range(m.njnt) if m.joint(j).name.startswith(HAND_PREFIX) and j not in wrist_j
    ]
    ob = m.body("object").id
    frame = d.xmat[m.body(WRIST_BODY).id].reshape(3, 3)
    mid = d.site_xpos[mids].mean(0)
    heading = np.asarray(obj.heading, np.float64)
    # Roll error: the signed angle, about the objective's heading, from the target frame's y
    # axis to the hand's y axis projected off the heading.
    target_y = np.asarray(heading_roll_frame(obj.heading, obj.roll))[:, 1]
    y = frame[:, 1] - (frame[:, 1] @ heading) * heading
    roll = np.arctan2(np.cross(target_y, y) @ heading, target_y @ y)
    # Nearest graspable / non-graspable object point of every link.
    pts = np.asarray(p.obj.points) @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    mask = np.asarray(obj.graspable) > 0
    link_pos = d.xpos[links]
    near = {}
    for key, sel in (("to_graspable", mask), ("to_non_graspable", ~mask)):
        cand = pts[sel]
        k = np.linalg.norm(link_pos[:, None] - cand[None], axis=-1).argmin(1)
        near[key] = cand[k] - link_pos
    rest = np.asarray(p.obj.rest_pos, np.float64)
    return dict(
        link_pos=link_pos,
        midpoint=mid,
        hand_frame=frame,
        object_pos=d.xpos[ob],
        object_quat=d.xquat[ob],
        finger_q=d.qpos[m.jnt_qposadr[finger_j]],
        tracking_error=d.ctrl - d.actuator_length,
        heading_error=frame[:, 0] - heading,
        heading_angle=np.arccos(np.clip(frame[:, 0] @ heading, -1, 1)),
        roll_error=roll,
        midpoint_error=np.asarray(obj.midpoint) - mid,
        lift=d.xpos[ob][2] - rest[2],
        displacement=np.linalg.norm(d.xpos[ob] - rest),
        **near,
    )


def _velocities(p: Probe, d) -> dict[str, np.ndarray]:
    m = p.model
    wrist_dof = [m.jnt_dofadr[m.joint(n).id] for n in WRIST_JOINTS]
    v = m.jnt_dofadr[m.joint("object_free").id]
    return dict(wrist_vel=d.qvel[wrist_dof], object_vel=d.qvel[v : v + 6])


def _expected_contacts(p: Probe, d):
    """Per-link contact flags and normal-force sums ``(2, L)`` (row 0 graspable, 1 not) from
    MuJoCo's contact list, each labelled by the nearest object point, and the number of
    hand-object contacts."""
    m = p.model
    links = _ids(m, mujoco.mjtObj.mjOBJ_BODY, p.spec.links)
    ob = m.body("object").id
    wrist = m.body(WRIST_BODY).id

    def on_hand(g):
        b = int(m.geom_bodyid[g])
        while b > 0 and b != wrist:
            b = int(m.body_parentid[b])
        return b == wrist

    pts = np.asarray(p.obj.points) @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    label = np.asarray(p.objective.graspable) > 0
    flags, forces = np.zeros((2, len(links))), np.zeros((2, len(links)))
    n = 0
    for i in range(d.ncon):
        g1, g2 = (int(g) for g in d.contact[i].geom)
        b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
        if b2 == ob and on_hand(g1):
            hand_geom = g1
        elif b1 == ob and on_hand(g2):
            hand_geom = g2
        else:
            continue
        n += 1
        link = _link_of_geom(m, links, hand_geom)
        wrench = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, wrench)
        row = 0 if label[np.linalg.norm(pts - d.contact[i].pos, axis=1).argmin()] else 1
        flags[row, link] = 1.0
        forces[row, link] += wrench[0]
    table = m.geom("table").id
    on_table = any(
        table in d.contact[i].geom and ob in m.geom_bodyid[d.contact[i].geom] for i in range(d.ncon)
    )
    return flags, forces, n, on_table


def _assert_features(f, want: dict, atol=ATOL):
    for k, v in want.items():
        np.testing.assert_allclose(getattr(f, k), v, atol=atol, err_msg=k)


@pytest.mark.parametrize("hand", _per_hand(HANDS))
def test_features_at_contact_match_mj_forward(probe):
    """At the probe (a forward pass, hand pressing into the box): every kinematic feature, the
    wrist hinges' world axes, per-link contact flags and normal forces by label, and the
    object-table contact equal MuJoCo's."""
    d = probe.mj_data()
    ro, f = probe.features(probe.init())
    _assert_features(f, _expected_kinematics(probe, d))
    _assert_features(f, _velocities(probe, d))  # at rest: zeros, read from the right place
    m = probe.model
    hinges = [m.joint(n).id for n in WRIST_JOINTS[3:]]
    np.testing.assert_allclose(ro.hinge_axes, d.xaxis[hinges], atol=ATOL)
    flags, forces, n, on_table = _expected_contacts(probe, d)
    assert n > 0 and forces.sum() > 0, "the probe must press the hand into the object"
    np.testing.assert_array_equal(f.contact_graspable, flags[0])
    np.testing.assert_array_equal(f.contact_non_graspable, flags[1])
    np.testing.assert_allclose(f.force_graspable, forces[0], rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(f.force_non_graspable, forces[1], rtol=1e-3, atol=1e-5)
    assert f.table_contact == float(on_table) == 1.0
    assert f.unstable == 0.0


@pytest.mark.parametrize("hand", _per_hand(HANDS))
def test_features_after_a_step_match_mj_step(probe):
    """One control step from the probe with the probe's PD targets, against the same substeps
    of ``mj_step``: poses, contacts and actuator lengths of the last substep's forward pass,
    qpos and qvel after it (the `Readout` timing), with the hand and object moving."""
    world = jnp.asarray(probe.env.object_index[0])
    data = probe.physics.step(world, probe.init(), jnp.asarray(probe.ctrl), False)
    _, f = probe.features(data)
    m = probe.model
    d = probe.mj_data()
    for _ in range(probe.env.unwrapped.n_substeps):
        mujoco.mj_step(m, d)
    # After mj_step, MjData holds the last substep's forward pass (poses, contacts, actuator
    # lengths) and the integrated qpos / qvel: the readout's timing, so one expectation.
    _assert_features(f, _expected_kinematics(probe, d))
    obj = m.jnt_qposadr[m.joint("object_free").id]
    vel = _velocities(probe, d)
    assert np.abs(vel["wrist_vel"]).max() > 1e-3, "the hand must move in this step"
    for k, v in vel.items():
        np.testing.assert_allclose(getattr(f, k), v, rtol=VEL_RTOL, atol=VEL_ATOL, err_msg=k)
    np.testing.assert_allclose(
        np.asarray(data.qpos)[obj : obj + 7], d.qpos[obj : obj + 7], atol=ATOL
    )
    flags, _, n, _ = _expected_contacts(probe, d)
    assert n > 0
    np.testing.assert_array_equal(f.contact_graspable, flags[0])
    np.testing.assert_array_equal(f.contact_non_graspable, flags[1])


@pytest.mark.parametrize("hand", _per_hand(HANDS))
def test_feature_lengths_follow_the_hand(probe):
    """Per-link blocks have one row per `HandSpec` link, finger joints one per hand joint off
    the wrist, the tracking error one per actuator (the wrist's 6 included)."""
    _, f = probe.features(probe.init())
    m, spec = probe.model, probe.spec
    n_links = len(spec.links)
    for k in ("link_pos", "to_graspable", "to_non_graspable"):
        assert getattr(f, k).shape == (n_links, 3), k
    for k in ("contact_graspable", "contact_non_graspable", "force_graspable"):
        assert getattr(f, k).shape == (n_links,), k
    n_hand_joints = sum(m.joint(j).name.startswith(HAND_PREFIX) for j in range(m.njnt))
    assert f.finger_q.shape == (n_hand_joints,)
    n_hand_act = sum(m.actuator(a).name.startswith(HAND_PREFIX) for a in range(m.nu))
    assert f.tracking_error.shape == (m.nu,) == (6 + n_hand_act,)
