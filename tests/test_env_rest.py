"""The objects' rest pose (`settle_rest_pose`, native MuJoCo): an object that would fall over
does so while it settles, not later in the episode; a stable one keeps its pose."""

import mujoco
import numpy as np
import pytest
from helpers import box_asset, capsule_asset

from graspxl_jax import rotations as rot
from graspxl_jax.env import batch as env_batch
from graspxl_jax.env.config import IMPRATIO
from graspxl_jax.env.worlds import world_scene
from graspxl_jax.hands import resolve_hand
from graspxl_jax.scene.batch import build_object_batch
from graspxl_jax.scene.build import SceneConfig


@pytest.fixture(scope="module")
def scene():
    hand = resolve_hand("test_train_learning:TINY_HAND")
    return world_scene(hand, SceneConfig(n_pieces=1))


def _rest(scene, asset):
    """Rest pose: height of the object frame above the table (m) and its z axis ``(3,)``."""
    model = build_object_batch(scene, [asset], np.zeros(1, int)).mj_models[0]
    pos, quat = env_batch.settle_rest_pose(model, scene, asset, IMPRATIO)
    axis = np.asarray(rot.quat_to_mat(np.asarray(quat, np.float32)))[:, 2]
    return pos[2] - scene.config.table_top, axis


def _drift(scene, asset, pose, seconds=2.0):
    """How far the object moves (m, deg) in ``seconds`` more from ``pose``, hand parked."""
    model = build_object_batch(scene, [asset], np.zeros(1, int)).mj_models[0]
    model.opt.impratio = IMPRATIO  # the env's, at which the pose settled
    ix = scene.index
    d = mujoco.MjData(model)
    d.qpos[ix.wrist_qpos_adr[2]] = d.ctrl[ix.wrist_actuator_ids[2]] = 1.5
    o = ix.object_qpos_adr
    d.qpos[o : o + 3], d.qpos[o + 3 : o + 7] = pose
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, d)
    turn = 2 * np.degrees(np.arccos(min(1.0, abs(float(d.qpos[o + 3 : o + 7] @ pose[1])))))
    return float(np.linalg.norm(d.qpos[o : o + 3] - pose[0])), turn


def test_an_upright_capsule_lies_down_and_stays(scene, monkeypatch):
    """A 16 cm capsule stood on its round end: its rest pose lies on the table (axis
    horizontal, centre about a radius up, not 8 cm) and 2 s more do not move it."""
    capsule = capsule_asset("tall_capsule", radius=0.02, height=0.12)
    monkeypatch.setattr(env_batch, "_rest_cache", {})
    height, axis = _rest(scene, capsule)
    assert abs(axis[2]) < 0.2, axis
    assert height < 0.03
    pose = env_batch._rest_cache[(scene.hand.name, capsule.id, IMPRATIO)]
    moved, turned = _drift(scene, capsule, pose)
    assert moved < 1e-3 and turned < 1.0, (moved, turned)


def test_a_standing_box_keeps_standing(scene, monkeypatch):
    monkeypatch.setattr(env_batch, "_rest_cache", {})
    height, axis = _rest(scene, box_asset("standing", (0.02, 0.02, 0.06)))
    assert abs(axis[2]) > 0.999
    assert height == pytest.approx(0.06, abs=0.003)


def test_a_box_on_a_small_base_lies_down(scene, monkeypatch):
    """A 1.6 x 1.6 x 16 cm box stood on its end tips over at ~6 degrees (a hammer on its
    handle's end): the drop's `SETTLE_TILT` lays it down, where a slight spin left it standing
    at the env's impratio, to fall at the hand's first touch."""
    monkeypatch.setattr(env_batch, "_rest_cache", {})
    height, axis = _rest(scene, box_asset("post", (0.008, 0.008, 0.08)))
    assert abs(axis[2]) < 0.1, axis
    assert height < 0.012
