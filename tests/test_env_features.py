"""Feature oracle: `compute_features` (MJX forward) against native MuJoCo ``mj_forward``.

Hand `helpers.ORACLE_HAND`, two worlds holding two different boxes. Two states per world:
(a) the env state after two steps of random actions (kinematic features), (b) a contact probe:
the open hand lowered palm-down until a finger penetrates the object by 3 mm. Native runs use
``batch.mj_models[assignment[w]]``, the world's own object.

Tolerances: positions, frames, quaternions, velocities 2e-5 (float32 vs float64);
contact counts and per-link contact flags exact; per-link normal force sums (pyramidal cone,
``mj_contactForce``) within 15 % + 5 mN (MJX's capsule-convex contact depth differs from
native's by ~0.1 mm).
"""

import mujoco
import numpy as np
import pytest
from helpers import ORACLE_HAND, rollout

from graspxl_jax.env import static_maps

pytestmark = pytest.mark.xdist_group(f"env-{ORACLE_HAND}")
ATOL = 2e-5


@pytest.fixture(scope="session")
def run():
    return rollout(ORACLE_HAND)


def _native(r, w: int, state: int):
    """Native data of world ``w`` at state ``state`` (0: after step 1, 1: the probe)."""
    batch = r.env._batch
    m = batch.mj_models[batch.assignment[w]]
    d = mujoco.MjData(m)
    if state == 0:
        s = r.out["steps"]
        d.qpos[:], d.qvel[:], d.ctrl[:] = s["qpos"][1, w], s["qvel"][1, w], s["ctrl"][1, w]
    else:
        d.qpos[:], d.ctrl[:] = r.probe_qpos[w], r.probe_ctrl[w]
    mujoco.mj_forward(m, d)
    return m, d


def _feat(r, w: int, state: int):
    return type(r.out["features"])(*[x[w, state] for x in r.out["features"]])


def _hand_object(maps, d):
    """Penetrating hand-object contacts of native ``d``: ``[(index, link)]``."""
    out = []
    for i in range(d.ncon):
        g1, g2 = d.contact[i].geom
        if d.contact[i].dist >= 0:
            continue
        l1, l2 = maps.geom_link[g1], maps.geom_link[g2]
        if (l1 >= 0 and maps.geom_object[g2]) or (l2 >= 0 and maps.geom_object[g1]):
            out.append((i, int(max(l1, l2))))
    return out


def test_world_objects_differ(run):
    batch = run.env._batch
    assert list(batch.assignment) == [0, 1]
    sizes = [m.geom_rbound[run.scene.index.piece_geom_ids[0]] for m in batch.mj_models]
    assert abs(sizes[0] - sizes[1]) > 1e-3


@pytest.mark.parametrize("w", [0, 1])
@pytest.mark.parametrize("state", [0, 1], ids=["after_steps", "contact_probe"])
def test_kinematic_features_match_native(run, w, state):
    idx = run.scene.index
    maps = static_maps(run.scene.mj_model, idx)
    m, d = _native(run, w, state)
    f = _feat(run, w, state)
    assert np.isfinite(f.link_pos).all()
    np.testing.assert_allclose(f.link_pos, d.xpos[list(idx.link_body_ids)], atol=ATOL)
    mid = d.site_xpos[list(idx.midpoint_site_ids)].mean(0)
    np.testing.assert_allclose(f.midpoint, mid, atol=ATOL)
    frame = d.xmat[maps.wrist_body].reshape(3, 3)
    np.testing.assert_allclose(f.hand_frame, frame, atol=ATOL)
    ob = idx.object_body_id
    np.testing.assert_allclose(f.object_pos, d.xpos[ob], atol=ATOL)
    np.testing.assert_allclose(f.object_quat, d.xquat[ob], atol=ATOL)
    np.testing.assert_allclose(f.finger_q, d.qpos[list(idx.finger_qpos_adr)], atol=ATOL)
    np.testing.assert_allclose(f.tracking_error, d.ctrl - d.actuator_length, atol=1e-4)
    np.testing.assert_allclose(f.wrist_vel, d.qvel[list(idx.wrist_dof_adr)], atol=ATOL)
    v = idx.object_dof_adr
    np.testing.assert_allclose(f.object_vel, d.qvel[v : v + 6], atol=ATOL)
    # Objective errors against the reset objective.
    obj = run.out["objective"]
    np.testing.assert_allclose(f.heading_error, frame[:, 0] - obj.heading[w], atol=ATOL)
    np.testing.assert_allclose(f.midpoint_error, obj.midpoint[w] - mid, atol=ATOL)
    cos = np.clip(frame[:, 0] @ obj.heading[w], -1, 1)
    np.testing.assert_allclose(f.heading_angle, np.arccos(cos), atol=1e-3)
    # Nearest graspable / non-graspable object points of every link (object at its pose).
    pts = np.asarray(run.env.objects.points[w]) @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    mask = run.graspable[w] > 0
    links = d.xpos[list(idx.link_body_ids)]
    for sel, got in ((mask, f.to_graspable), (~mask, f.to_non_graspable)):
        if not sel.any():
            np.testing.assert_array_equal(got, 0.0)
            continue
        cand = pts[sel]
        near = cand[np.linalg.norm(links[:, None] - cand[None], axis=-1).argmin(1)]
        np.testing.assert_allclose(got, near - links, atol=1e-4)
    rest = np.asarray(run.env.objects.rest_pos[w])
    np.testing.assert_allclose(f.displacement, np.linalg.norm(d.xpos[ob] - rest), atol=ATOL)
    np.testing.assert_allclose(f.lift, d.xpos[ob][2] - rest[2], atol=ATOL)
    assert f.unstable == 0.0


@pytest.mark.parametrize("w", [0, 1])
def test_contact_features_match_native(run, w):
    idx = run.scene.index
    n_links = len(idx.link_body_ids)
    maps = static_maps(run.scene.mj_model, idx)
    m, d = _native(run, w, 1)
    f = _feat(run, w, 1)
    native = _hand_object(maps, d)
    assert native, "the probe must put the hand in contact with the object"

    # Same number of penetrating hand-object contacts in MJX and native.
    geom, dist, _ = (x[w, 1] for x in run.out["contacts"])
    l1, l2 = maps.geom_link[geom[:, 0]], maps.geom_link[geom[:, 1]]
    o1, o2 = maps.geom_object[geom[:, 0]], maps.geom_object[geom[:, 1]]
    mjx_hand_obj = (dist < 0) & (((l1 >= 0) & o2) | ((l2 >= 0) & o1))
    assert int(mjx_hand_obj.sum()) == len(native)

    # Per-link flags and normal-force sums, split by the nearest object point's label.
    ob = idx.object_body_id
    pts = np.asarray(run.env.objects.points[w]) @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    label = run.graspable[w] > 0
    flags, forces = np.zeros((2, n_links)), np.zeros((2, n_links))
    for i, link in native:
        wrench = np.zeros(6)
        mujoco.mj_contactForce(m, d, i, wrench)
        graspable = label[np.linalg.norm(pts - d.contact[i].pos, axis=1).argmin()]
        row = 0 if graspable else 1
        flags[row, link] = 1.0
        forces[row, link] += wrench[0]
    assert forces.sum() > 0
    np.testing.assert_array_equal(f.contact_graspable, flags[0])
    np.testing.assert_array_equal(f.contact_non_graspable, flags[1])
    np.testing.assert_allclose(f.force_graspable, forces[0], rtol=0.15, atol=5e-3)
    np.testing.assert_allclose(f.force_non_graspable, forces[1], rtol=0.15, atol=5e-3)
    # The object rests on the table in both.
    table = idx.table_geom_id
    native_table = any(
        table in d.contact[i].geom and ob == m.geom_bodyid[d.contact[i].geom].max()
        for i in range(d.ncon)
    )
    assert f.table_contact == float(native_table) == 1.0
    # World 1's graspable half is x < 0: its probe contacts (at x > 0) are non-graspable.
    if w == 1:
        assert f.contact_graspable.sum() == 0 and f.contact_non_graspable.sum() > 0
