"""``python -m graspxl_jax.rollout`` on the CPU: motion.npz, replay, exports, errors.

One in-process CLI run (MANO, a one-piece box mesh through the objects pipeline into a
temporary cache, K = 2 objectives, 8-step episodes, the PD baseline) compiles the batch once;
the replay rebuilds the simulator from the saved file, whose programs are the same, so it
reuses that compile through the persistent cache. The error tests compile nothing.
"""

from __future__ import annotations

import importlib
import json

import mujoco
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from graspxl_jax import control
from graspxl_jax.control import choice as control_choice
from graspxl_jax.errors import CheckpointError, GraspXLError, HandError
from graspxl_jax.rollout import (
    export,
    held_frames,
    load_motion,
    replay,
    simulator_for,
    video,
)
from graspxl_jax.rollout.__main__ import main

pytestmark = pytest.mark.xdist_group("rollout")

SHORT = [
    "--set",
    "env.episode.grasp_steps=4",
    "env.episode.hold_steps=2",
    "env.episode.lift_steps=2",
]
K, T = 2, 8


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    """The CLI's outputs: ``(out_dir, cache_dir, printed)``."""
    tmp = tmp_path_factory.mktemp("rollout")
    box = tmp / "box.obj"
    trimesh.creation.box(extents=(0.06, 0.06, 0.1)).export(box)
    out, cache = tmp / "out", tmp / "cache"
    argv = ["--object", str(box), "--policy", "pd", "--num", str(K), "--seed", "3"]
    argv += ["--out", str(out), "--object-cache", str(cache), "--no-progress"]
    argv += ["--export-meshes", "glb", *SHORT]
    assert main(argv) == 0
    return out, cache


@pytest.fixture(scope="session")
def motion(run):
    return load_motion(run[0] / "motion.npz")


@pytest.fixture(scope="session")
def simulator(run, motion):
    return simulator_for(motion, cache_dir=run[1])


def test_motion_shapes(motion):
    f, nq, nu, j, links = T + 1, 58, 51, 45, 16  # MANO: 6 wrist + 45 finger DoF, 16 links
    assert motion["qpos"].shape == (K, f, nq)
    assert motion["hand_qpos"].shape == (K, f, 6 + j)
    assert motion["finger_q"].shape == (K, f, j) and len(motion["finger_joint_names"]) == j
    assert motion["wrist_pos"].shape == (K, f, 3) and motion["wrist_quat"].shape == (K, f, 4)
    assert motion["object_pos"].shape == (K, f, 3) and motion["object_quat"].shape == (K, f, 4)
    assert motion["contact_graspable"].shape == (K, f, links) == motion["force_graspable"].shape
    assert motion["actions"].shape == (K, T, nu) and motion["ctrl"].shape == (K, f, nu)
    assert motion["objective_heading"].shape == (K, 3) and motion["objective_roll"].shape == (K,)
    assert motion["metric_midpoint_error_cm"].shape == (K, f)
    assert motion["final_success"].shape == (K,)
    np.testing.assert_allclose(np.linalg.norm(motion["objective_heading"], axis=1), 1, atol=1e-5)
    # K sampled objectives differ; every frame is finite; the hand moved toward the object.
    assert not np.allclose(motion["objective_heading"][0], motion["objective_heading"][1])
    assert np.isfinite(motion["qpos"]).all()
    err = motion["metric_midpoint_error_cm"]
    assert (err[:, -1] < err[:, 0]).all()
    meta = motion["meta"]
    assert meta["hand"] == "mano" and meta["controller"]["controller"] == "pd"
    assert meta["n_steps"] == T and meta["seed"] == 3 and meta["num"] == K


def test_replay_reproduces_the_saved_trajectory(motion, simulator):
    again = replay(simulator, motion)
    for key in ("qpos", "ctrl", "object_pos", "object_quat", "contact_graspable", "wrist_pos"):
        np.testing.assert_array_equal(again[key], motion[key], err_msg=key)


def test_metrics_video_and_cli_output(run, capsys):
    out, _ = run
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["summary"]["n"] == K and len(summary["worlds"]) == K
    assert summary["controller"]["controller"] == "pd" and summary["episode_steps"] == T
    assert (out / "video.gif").stat().st_size > 1000
    # Per-frame GLB scenes: one per frame and world, with a hand and an object node.
    glbs = sorted((out / "meshes").rglob("*.glb"))
    assert len(glbs) == K * (T + 1)
    scene = trimesh.load(glbs[-1])
    assert set(scene.geometry) == {"hand", "object"}


@pytest.mark.skipif(video.ffmpeg_path() is None, reason="no ffmpeg: the CLI writes no MP4")
def test_the_mp4_is_written(run):
    """With an ffmpeg, the CLI writes the MP4 beside the GIF (skipped, not passed, without)."""
    assert (run[0] / "video.mp4").stat().st_size > 1000


def test_the_saved_frame_is_the_saved_motion_rendered(run, motion, simulator):
    """``frame.png`` (the video's frame at 85 % of the motion, lossless) is `mujoco.Renderer`'s
    own render of the saved ``qpos`` of each world at that frame, the worlds tiled left to
    right (K = 2: one row of two), with the video's camera and headlight (`video.motion_camera`
    and `video.lit`: presentation choices, reused). Tolerance: one GL pipeline on the same
    inputs, so at most 0.1 % of the pixels may differ by more than 8 levels (of 255; measured:
    identical with EGL). And the check can fail: the first frame (the hand still 30 cm away)
    misses on over 1 % of them (measured 3.9 %)."""
    from PIL import Image

    frame = np.asarray(Image.open(run[0] / "frame.png").convert("RGB")).astype(int)
    qpos = motion["qpos"]  # (K, F, nq)
    assert qpos.shape[:2] == (K, T + 1)
    height, width = frame.shape[0], frame.shape[1] // K
    assert frame.shape == (height, K * width, 3)
    shown = min(T, int(0.85 * (T + 1)))
    model = video.lit(simulator.env.unwrapped.scene.mj_model)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height=height, width=width)

    def tiles(t: int) -> np.ndarray:
        out = []
        for w in range(K):
            data.qpos[:] = qpos[w, t]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=video.motion_camera(motion, w))
            out.append(renderer.render().copy())
        return np.concatenate(out, axis=1).astype(int)

    try:
        want, first = tiles(shown), tiles(0)
    finally:
        renderer.close()
    assert frame.std() > 10  # a picture, not a blank
    assert (np.abs(frame - want).max(-1) > 8).mean() < 1e-3
    assert (np.abs(frame - first).max(-1) > 8).mean() > 1e-2


def test_a_world_that_blew_up_shows_its_last_valid_frame(motion, simulator):
    """A world whose last frames are NaN (a physics blow-up) holds its last finite frame in the
    video and the GraspXL layout, instead of failing on a zero quaternion; the others are
    untouched."""
    broken = dict(motion, **{k: np.array(v) for k, v in motion.items() if k != "meta"})
    for key in ("qpos", "wrist_quat", "object_quat", "object_pos", "link_pos", "hand_qpos"):
        broken[key][0, -3:] = np.nan
    shown = held_frames(broken)
    for key in ("qpos", "object_quat", "link_pos", "hand_qpos"):
        np.testing.assert_array_equal(shown[key][0, -3:], np.repeat(motion[key][0, -4:-3], 3, 0))
        np.testing.assert_array_equal(shown[key][0, :-3], motion[key][0, :-3])
        np.testing.assert_array_equal(shown[key][1], motion[key][1])
    assert held_frames(motion) is motion
    model, scene = simulator.env.unwrapped.scene.mj_model, simulator.env.unwrapped.scene
    frames = video.render_motion(model, broken, width=64, height=48, stride=4)
    assert frames.shape[1:] == (48, 128, 3) and frames[-1].any()
    seq = export.graspxl_sequence(shown, 0, "box", model, scene)
    assert all(np.isfinite(part[k]).all() for part in seq.values() for k in part)


def test_graspxl_layout(run, motion, simulator):
    out = run[0] / "graspxl"
    layout = json.loads((out / "layout.json").read_text())
    name = layout["object"]
    seqs = sorted((out / "mano_rollout" / "graspxl_jax" / name).glob("mano_*.npy"))
    assert [p.name for p in seqs] == [f"mano_{k}.npy" for k in range(K)]
    assert (out / "object_mesh" / "graspxl_jax" / name / f"{name}.obj").is_file()
    seq = np.load(seqs[1], allow_pickle=True).item()
    assert set(seq) == {"right_hand", name}
    hand, obj = seq["right_hand"], seq[name]
    assert hand["trans"].shape == hand["rot"].shape == (T + 1, 3)
    assert hand["pose"].shape == (T + 1, 45)
    assert obj["trans"].shape == obj["rot"].shape == (T + 1, 3)
    # rot is the axis-angle of the saved quaternion: R(rot) p + trans places a frame point.
    r = Rotation.from_rotvec(obj["rot"]).as_matrix()
    q = motion["object_quat"][1]
    np.testing.assert_allclose(r, Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(), atol=1e-5)
    np.testing.assert_allclose(obj["trans"], motion["object_pos"][1])


def test_mano_pose_composes_back_to_the_links(simulator):
    """Composing the 15 axis-angles down MANO's chain gives every link's posed orientation."""
    scene = simulator.env.unwrapped.scene
    m = scene.mj_model
    rng = np.random.default_rng(0)
    idx = scene.index
    ranges = np.array([m.jnt_range[j] for j in idx.finger_joint_ids])
    q = np.zeros((3, 6 + len(ranges)))
    q[:, 3:6] = rng.uniform(-1, 1, (3, 3))
    q[:, 6:] = rng.uniform(ranges[:, 0], ranges[:, 1], (3, len(ranges)))
    pose = export.mano_pose(m, scene, q).reshape(3, 15, 3)
    links = list(idx.link_body_ids)
    rest = q.copy()
    rest[:, 6:] = 0
    g = export.link_rotations(m, scene, rest[:1])[0]
    w = export.link_rotations(m, scene, q)
    parents = (0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)  # MANO's, palm = 0
    for f in range(3):
        p = [np.eye(3)]
        for k in range(15):
            p.append(p[parents[k]] @ Rotation.from_rotvec(pose[f, k]).as_matrix())
        for k in range(1, 16):
            np.testing.assert_allclose(p[k] @ g[k], w[f, k], atol=1e-5)
    assert len(links) == 16


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--hand", "nope"], "unknown hand 'nope'"),
        (["--object", "/no/such/mesh.obj"], "does not exist"),
        (["--heading", "0,0,0"], "heading must be a finite non-zero"),
        (["--heading", "1,nan,0"], "heading must be three finite numbers"),
        (["--heading", "1,2"], "heading must be three finite numbers"),
        (["--rotation", "inf"], "rotation must be a finite"),
        (["--object", "procedural:cup-1"], "unknown object name"),
        (["--object", "mug-0000"], "a built-in object is procedural:<family>-<seed>"),
        (["--graspable", "{not json"], "not valid JSON"),
        (["--graspable", "3"], "selector is a JSON object or list"),
        (["--num", "0"], "--num must be an integer >= 1"),
        (["--set", "no_such_key=1"], "unknown key"),
        (["--set", "episode.grasp_steps=4"], "'env.episode.grasp_steps'"),  # the old spelling
        (["--set", "reward.scales.midpoint=-3"], "'reward.free.midpoint'"),
        (["--set", "ppo.num_envs=8"], "training setting"),
        (["--set", "scene.cone=round"], "cone must be one of"),
        (["--policy", "/no/such/policy"], "does not exist"),
        (["--mass", "0"], "--mass must be in (0, 100] kg"),
        (["--mass", "nan"], "--mass must be in"),
        (["--mass", "1e6"], "--mass must be in"),
        (["--attempts", "0"], "--attempts must be in [1, 8]"),
        (["--attempts", "9"], "--attempts must be in [1, 8]"),
        (["--policy", "pd", "--attempts", "2"], "the pd baseline acts the same every time"),
    ],
)
def test_bad_arguments_fail_before_any_compile(argv, message, capsys, monkeypatch):
    generate = importlib.import_module("graspxl_jax.rollout.run")

    def no_build(*a, **k):
        raise AssertionError("reached the build")

    monkeypatch.setattr(generate, "build", no_build)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err


def _fake_checkpoint(path, hand: str):
    """A checkpoint directory whose manifest names ``hand`` (its params are not real)."""
    from graspxl_jax.config import train_config
    from graspxl_jax.train.checkpoint import BRAX_CONFIG, CHUNK_MANIFEST

    path.mkdir(parents=True)
    config = json.loads(json.dumps(train_config(hand).to_dict()))
    (path / CHUNK_MANIFEST).write_text(json.dumps({"identity": {"config": config}}))
    (path / BRAX_CONFIG).write_text("{}")
    (path / "_CHECKPOINT_METADATA").write_text("{}")
    return path


def test_policy_for_another_hand_fails(tmp_path, capsys, monkeypatch):
    generate = importlib.import_module("graspxl_jax.rollout.run")
    monkeypatch.setattr(generate, "build", lambda *a, **k: pytest.fail("reached the build"))
    ckpt = _fake_checkpoint(tmp_path / "shadow_policy", "shadow")
    assert main(["--hand", "mano", "--policy", str(ckpt)]) == 2
    assert "trained for hand 'shadow', not 'mano'" in capsys.readouterr().err


def test_shipped_policy_or_pd_fallback(tmp_path, monkeypatch):
    monkeypatch.setattr(control_choice, "POLICIES_DIR", tmp_path)
    choice = control.build()
    assert choice.kind == "pd" and choice.hand == "mano" and "no shipped policy" in choice.warning
    assert control.build("policy", "allegro", "pd").warning is None
    # A policy folder dropped in place is what the rollout then loads (here: a broken one).
    _fake_checkpoint(tmp_path / "mano", "mano")
    with pytest.raises(CheckpointError, match="shipped policy of 'mano' is broken"):
        control.build(hand="mano")
    assert control.shipped_policy_dir("mano") == tmp_path / "mano"


def test_overrides_reach_the_env_config_and_the_scene():
    """``--set`` addresses the run config: ``env.*`` the env config, ``scene.*`` the scene
    settings, ``reward.free.*`` the weights (`ControllerChoice.configs`)."""
    from graspxl_jax.rollout.run import check_inputs

    items = ["env.episode.grasp_steps=7", "scene.cone=elliptic", "reward.free.midpoint=-3.0"]
    inputs = check_inputs(policy="pd", overrides=items)
    assert inputs.config.episode.grasp_steps == 7 and inputs.config.phase == "free"
    assert inputs.config.reward.scales.midpoint == -3.0
    assert inputs.scene.cone == "elliptic" and inputs.choice.scene_config().cone == "pyramidal"
    assert not inputs.config.guidance.fingers  # the PD baseline's config, then the overrides


def test_a_given_mass_is_the_object_s(tmp_path):
    """``--mass`` reaches the objects pipeline: the prepared object weighs what was given."""
    from graspxl_jax.rollout.run import build, check_inputs

    inputs = check_inputs(policy="pd", source="procedural:mug-0000", mass=0.321)
    assert inputs.mass == 0.321
    asset, _ = build(inputs, cache_dir=tmp_path)
    assert asset.mass == pytest.approx(0.321)


def test_build_gives_each_kind_its_config_and_description():
    """`control.build`: the baselines' env configs (PD: finger guidance and press off), scene
    configs (the defaults, plus named changes) and descriptions; bad arguments refused."""
    pd, guidance = control.build("pd", "mano"), control.build("guidance", "mano")
    assert pd.describe()["controller"] == "pd" and "closure" in pd.describe()["baseline"]
    assert guidance.describe() == dict(controller="guidance") and guidance.baseline is None
    assert not pd.env_config().guidance.fingers and guidance.env_config().guidance.fingers
    assert (
        pd.env_config().episode.lift_steps == control.LIFT_STEPS and pd.env_config().phase == "free"
    )
    assert pd.scene_config(n_pieces=3).n_pieces == 3
    assert pd.scene_config().object_friction == 3.0
    with pytest.raises(GraspXLError, match="no_such_setting"):
        pd.scene_config(no_such_setting=1)
    with pytest.raises(GraspXLError, match="kind must be one of"):
        control.build("random")
    with pytest.raises(GraspXLError, match="takes no policy"):
        control.build("guidance", "mano", "/some/run")
    with pytest.raises(HandError):
        control.build("pd", "no_such_hand")


def test_hand_meshes_follow_the_geoms(simulator, motion):
    m = simulator.env.unwrapped.scene.mj_model
    meshes = export.hand_meshes(m, motion["qpos"][0][:2])
    assert len(meshes) == 2 and len(export.hand_geoms(m)) == 16  # 15 capsules + palm box
    d = mujoco.MjData(m)
    d.qpos[:] = motion["qpos"][0][1]
    mujoco.mj_kinematics(m, d)
    lo = d.geom_xpos[export.hand_geoms(m)].min(0)
    hi = d.geom_xpos[export.hand_geoms(m)].max(0)
    assert (meshes[1].bounds[0] < lo).all() and (meshes[1].bounds[1] > hi).all()
