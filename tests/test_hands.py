"""Every registered hand: compiles, counts, PD tracking, open pose, errors."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from graspxl_jax.env.poses import grasp_targets, open_pose
from graspxl_jax.errors import HandError
from graspxl_jax.hands import HAND_PREFIX, WRIST_JOINTS, hand_names, hand_spec, load_hand
from graspxl_jax.hands.__main__ import describe
from graspxl_jax.scene.build import SceneConfig, build_scene

# name: (finger DoF, finger actuators)
EXPECTED = {
    "mano": (45, 45),
    "shadow": (24, 20),
    "allegro": (16, 16),
    "leap": (16, 16),
}
FAIVE_ACTUATED = 11
TIMESTEP = SceneConfig().timestep  # s, the scene's physics step
PD_STEPS = round(1.0 / TIMESTEP)  # native steps (1 s)
PD_TOL = 0.03  # rad (or tendon length for Shadow's coupled distal actuators)


def per_hand(fn):
    """Parametrise over hands, one xdist group per hand so its fixtures compile once."""
    params = [pytest.param(n, marks=pytest.mark.xdist_group(f"hand-{n}")) for n in hand_names()]
    return pytest.mark.parametrize("name", params)(fn)


@functools.cache
def compiled(name: str) -> tuple[mujoco.MjModel, object]:
    hand = load_hand(name)
    hand.spec.option.timestep = TIMESTEP
    return hand.compile(), hand.info


def open_pose_data(name: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model, info = compiled(name)
    data = mujoco.MjData(model)
    for joint, angle in info.open_pose:
        data.qpos[model.jnt_qposadr[model.joint(HAND_PREFIX + joint).id]] = angle
    mujoco.mj_forward(model, data)
    return model, data


@per_hand
def test_counts(name):
    row = describe(name)
    assert row["wrist_dof"] == 6
    assert row["n_actuators"] == row["finger_actuators"] + 6
    if name == "faive":
        assert row["finger_actuators"] == FAIVE_ACTUATED
        assert row["finger_dof"] > FAIVE_ACTUATED  # coupled rolling joints are extra DoF
    else:
        assert (row["finger_dof"], row["finger_actuators"]) == EXPECTED[name]
    if name == "mano":
        assert row["n_links"] == 16


@per_hand
def test_names_resolve(name):
    model, info = compiled(name)
    for body in info.links:
        assert model.body(HAND_PREFIX + body).id > 0
    for site in (*info.fingertips, *info.midpoint_sites):
        assert model.site(HAND_PREFIX + site).id >= 0
    for joint, _ in info.open_pose:
        model.joint(HAND_PREFIX + joint)
    assert [model.joint(i).name for i in range(6)] == list(WRIST_JOINTS)


@per_hand
def test_collision_geoms_mjx_friendly(name):
    model, _ = compiled(name)
    g_ = mujoco.mjtGeom
    allowed = {int(t) for t in (g_.mjGEOM_CAPSULE, g_.mjGEOM_SPHERE, g_.mjGEOM_BOX, g_.mjGEOM_MESH)}
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        assert int(model.geom_type[g]) in allowed, model.geom(g).name
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            assert model.mesh_vertnum[model.geom_dataid[g]] <= 32


@per_hand
def test_open_pose_has_no_self_contact(name):
    """No two fingers, nor a finger and the palm, touch in the open pose.

    A link may overlap its own descendants: LEAP's merged boxes (`collision.merge_boxes`) wrap a
    bracket's child motor, as the plates they replace did. Scenes never collide hand with hand.
    """
    model, data = open_pose_data(name)

    def ancestors(b):
        while b:
            yield b
            b = model.body_parentid[b]

    pairs = []
    for c in data.contact[: data.ncon]:
        b1, b2 = model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]
        if b1 not in ancestors(b2) and b2 not in ancestors(b1):
            pairs.append((model.body(b1).name, model.body(b2).name))
    assert pairs == []


@per_hand
def test_canonical_frame(name):
    """Fingers point along +z of the wrist; the midpoint lies in front of the palm (+x side)."""
    model, data = open_pose_data(name)
    _, info = compiled(name)
    middle = data.site_xpos[model.site(HAND_PREFIX + info.midpoint_sites[1]).id]
    assert middle[2] > 0.05 and abs(middle[0]) < 0.05 and abs(middle[1]) < 0.05
    tips = np.array([data.site_xpos[model.site(HAND_PREFIX + s).id] for s in info.fingertips])
    assert (tips[1:, 2] > 0.08).all()  # non-thumb fingertips ahead of the wrist
    assert tips[0, 0] > 0.0  # the opened thumb sits on the palm side


@per_hand
def test_pd_reaches_random_target(name):
    """With self-collision off (as in the scene), random in-range targets are tracked."""
    hand = load_hand(name)
    hand.spec.option.timestep = TIMESTEP
    for g in hand.spec.geoms:
        if g.contype or g.conaffinity:
            g.contype, g.conaffinity = 2, 1  # the scene's hand bits: hand-hand never collides
    model = hand.compile()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    acts = np.arange(6, model.nu)
    lo, hi = model.actuator_ctrlrange[acts].T
    data.ctrl[acts] = rng.uniform(lo, hi)
    for _ in range(PD_STEPS):
        mujoco.mj_step(model, data)
    err = np.abs(data.actuator_length[acts] - data.ctrl[acts])
    assert err.max() < PD_TOL, model.actuator(acts[err.argmax()]).name
    assert np.abs(data.qpos[:6]).max() < 1e-3  # wrist holds still under gravity compensation


def test_unknown_hand_lists_known_names():
    with pytest.raises(HandError, match="known hands: mano, shadow, allegro, faive, leap"):
        load_hand("robotiq")


def test_mano_options_only_for_mano():
    with pytest.raises(HandError, match="mano"):
        load_hand("shadow", mano_pkl="x.pkl")


def test_offline_menagerie_error_says_how_to_fix(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MENAGERIE_ROOT"}
    env["HOME"] = str(tmp_path)  # empty download cache
    env["XDG_CACHE_HOME"] = str(tmp_path)
    env["MENAGERIE_CACHE_DIR"] = str(tmp_path)
    env["https_proxy"] = env["http_proxy"] = "http://127.0.0.1:9"  # no network, quickly
    code = "from graspxl_jax.hands import load_hand; load_hand('allegro')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0
    assert "MENAGERIE_ROOT" in out.stderr


def test_cli_json_lists_five_hands():
    out = subprocess.run(
        [sys.executable, "-m", "graspxl_jax.hands", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    rows = json.loads(out.stdout)
    assert [r["name"] for r in rows] == ["mano", "shadow", "allegro", "faive", "leap"]
    for r in rows:
        assert {"name", "finger_dof", "wrist_dof", "n_actuators", "n_links", "source"} <= set(r)


@per_hand
def test_closing_keeps_the_palm(name):
    """Driven to the env's closed targets (`grasp_targets`), the fingers close (the fingertips
    end nearer the thumb tip) while the palm keeps its orientation on the wrist: no wrist joint
    of the hand itself (Shadow's) takes part in a grasp."""
    spec = hand_spec(name)
    scene = build_scene(spec, spec.build(), SceneConfig(n_pieces=1))
    m = scene.mj_model
    acts = np.asarray(scene.index.finger_actuator_ids)
    qpos, ctrl, _ = open_pose(scene)
    closed, moving = grasp_targets(scene, closure=0.8)
    data = mujoco.MjData(m)
    data.qpos[:], data.ctrl[:] = qpos, ctrl
    lift = m.jnt_qposadr[m.joint("wrist_tz").id]  # clear of the table (wrist slides: qpos 0-2)
    data.qpos[lift] = data.ctrl[scene.index.wrist_actuator_ids[2]] = 0.8
    mujoco.mj_forward(m, data)
    palm = m.body(HAND_PREFIX + spec.links[0]).id
    tips = [m.site(HAND_PREFIX + t).id for t in spec.fingertips]

    def state():
        p = data.site_xpos[tips]
        return data.xmat[palm].reshape(3, 3).copy(), np.linalg.norm(p[1:] - p[0], axis=1)

    rot_open, gap_open = state()
    data.ctrl[acts] = np.where(moving, closed, ctrl[acts])
    for _ in range(PD_STEPS):
        mujoco.mj_step(m, data)
    rot_closed, gap_closed = state()
    turn = np.arccos(np.clip((np.trace(rot_open.T @ rot_closed) - 1) / 2, -1, 1))
    assert turn < 0.05, f"{name}: the palm turned {turn:.3f} rad while closing"
    assert (gap_closed < gap_open).all(), (gap_open, gap_closed)


def test_merge_boxes_keeps_the_outline():
    """Two boxes on a rotated frame merge into their body-frame bounding box; a lone box stays."""
    from graspxl_jax.hands.collision import merge_boxes

    spec = mujoco.MjSpec()
    shell = spec.worldbody.add_body(name="shell")
    shell.add_geom(
        name="a", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.02, 0.002], pos=[0, 0, 0.01]
    )
    shell.add_geom(
        name="b",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.01, 0.002, 0.02],
        pos=[0.0, 0.03, 0.0],
        quat=[np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)],
    )
    shell.add_geom(
        name="seen", type=mujoco.mjtGeom.mjGEOM_BOX, size=[1, 1, 1], contype=0, conaffinity=0
    )
    lone = spec.worldbody.add_body(name="lone", pos=[1, 0, 0])
    lone.add_geom(
        name="c", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.01, 0.01], pos=[0, 0, 0.1]
    )

    assert merge_boxes(spec) == 1
    model = spec.compile()
    a, c = model.geom("a").id, model.geom("c").id
    assert model.ngeom == 3 and model.geom_contype[model.geom("seen").id] == 0
    # b, turned 90 degrees about z, spans x in +-0.002, y in 0.03 +- 0.01, z in +-0.02.
    np.testing.assert_allclose(model.geom_pos[a], [0.0, 0.01, 0.0], atol=1e-9)
    np.testing.assert_allclose(model.geom_size[a], [0.01, 0.03, 0.02], atol=1e-9)
    np.testing.assert_allclose(model.geom_quat[a], [1, 0, 0, 0], atol=1e-9)
    assert model.geom_group[a] == 3 and model.geom_group[c] == 0  # hidden in renders
    np.testing.assert_allclose(model.geom_pos[c], [0, 0, 0.1])
    np.testing.assert_allclose(model.geom_size[c], [0.01, 0.01, 0.01])
