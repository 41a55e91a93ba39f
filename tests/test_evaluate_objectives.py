"""Evaluation inputs, all on the host: objectives files, trial plans, the PD baseline's closed
pose, policy-directory errors, source re-rooting and the training/validation lists."""

from __future__ import annotations

import json
import os
import pathlib

import numpy as np
import pytest

from graspxl_jax.control import PDBaseline, find_checkpoint, load_policy
from graspxl_jax.env import Objective
from graspxl_jax.env.poses import closed_pose
from graspxl_jax.errors import CheckpointError, HandError, ObjectiveError
from graspxl_jax.evaluate import data
from graspxl_jax.evaluate.objectives import (
    match_objects,
    object_seed,
    parse_entries,
    read_objectives,
    to_entries,
)
from graspxl_jax.evaluate.protocol import _chunk_length, plan_trials
from graspxl_jax.objects import FAMILIES, split_names

ROOT = pathlib.Path(__file__).resolve().parents[1]
GOOD = {
    "object": "procedural:mug-0100",
    "heading": [0, 0, -2],
    "roll": 0.5,
    "midpoint": [0.0, 0.01, 0.6],
    "graspable": {"part": "handle"},
}


def test_parse_entries_accepts_the_documented_forms(tmp_path):
    specs = parse_entries([GOOD, {"object": "b", "heading": [1, 0, 0]}])
    assert specs[0].heading == (0.0, 0.0, -2.0) and specs[0].roll == 0.5
    assert specs[0].graspable == {"part": "handle"} and specs[0].midpoint == (0.0, 0.01, 0.6)
    assert specs[1].roll is None and specs[1].midpoint is None and specs[1].graspable is None
    path = tmp_path / "o.json"
    path.write_text(json.dumps({"objectives": [GOOD], "overall": {"n": 1}}))  # extra keys ok
    assert read_objectives(path) == specs[:1]


@pytest.mark.parametrize(
    "entry, message",
    [
        ({**GOOD, "colour": 1}, "unknown keys"),
        ({k: v for k, v in GOOD.items() if k != "heading"}, "heading' is required"),
        ({k: v for k, v in GOOD.items() if k != "object"}, "'object'"),
        ({**GOOD, "heading": [0, 0, 0]}, "non-zero"),
        ({**GOOD, "heading": [0, 0]}, "3 finite numbers"),
        ({**GOOD, "midpoint": [0, float("nan"), 0]}, "3 finite numbers"),
        ({**GOOD, "roll": "left"}, "roll must be"),
        ({**GOOD, "graspable": "handle"}, "selector object"),
        ("mug", "JSON object"),
    ],
)
def test_parse_entries_rejects(entry, message):
    with pytest.raises(ObjectiveError, match=message):
        parse_entries([entry])


def test_read_objectives_file_errors(tmp_path):
    with pytest.raises(ObjectiveError, match="does not exist"):
        read_objectives(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{heading: 1")
    with pytest.raises(ObjectiveError, match="not valid JSON"):
        read_objectives(tmp_path / "bad.json")
    (tmp_path / "obj.json").write_text(json.dumps({"trials": []}))
    with pytest.raises(ObjectiveError, match="expected a list"):
        read_objectives(tmp_path / "obj.json")


def test_entries_round_trip_and_matching():
    o = Objective(
        heading=np.array([[0, 0, -1.0], [1, 0, 0]]),
        roll=np.array([0.25, 1.0]),
        midpoint=np.array([[0, 0, 0.6], [0.1, 0, 0.55]]),
        graspable=np.ones((2, 4)),
    )
    entries = to_entries(o, ["procedural:mug-0100", "x/y.obj"])
    specs = parse_entries(json.loads(json.dumps({"objectives": entries})))
    assert specs[1].heading == (1.0, 0.0, 0.0) and specs[0].roll == 0.25
    aliases = [{"procedural:mug-0100", "mug-0100"}, {"x/y.obj", "y"}]
    assert match_objects(specs, aliases) == [0, 1]
    assert match_objects(
        parse_entries([{"object": "gone", "heading": [1, 0, 0]}]), aliases, {"gone"}
    ) == [None]
    with pytest.raises(ObjectiveError, match="no object 'z'"):
        match_objects(parse_entries([{"object": "z", "heading": [1, 0, 0]}]), aliases)
    with pytest.raises(ObjectiveError, match="names 2 objects"):
        match_objects(parse_entries([{"object": "y", "heading": [1, 0, 0]}]), [{"y"}, {"y"}])


def test_plan_trials_file_objectives_replace_sampled_ones():
    specs = parse_entries([{"object": "b", "heading": [1, 0, 0]}] * 2)
    trials = plan_trials(3, 2, specs, [1, 1])
    assert [(t.object, t.index, t.spec is not None) for t in trials] == [
        (0, 0, False),
        (0, 1, False),
        (1, 0, True),
        (1, 1, True),
        (2, 0, False),
        (2, 1, False),
    ]
    assert object_seed("abc") == object_seed("abc") != object_seed("abd")
    assert _chunk_length(180) == 30 and _chunk_length(8) == 8 and _chunk_length(31) == 1


def test_closed_pose_closes_flexion_and_holds_symmetric_ranges():
    ranges = np.array([[-0.2, 1.6], [-0.35, 0.35], [-1.5, 0.1], [0.0, 1.0]])
    closed, moving = closed_pose(ranges, 0.8, 0.2)
    np.testing.assert_array_equal(moving, [True, False, True, True])
    np.testing.assert_allclose(closed[moving], [-0.2 + 0.8 * 1.8, 0.1 - 0.8 * 1.6, 0.8])
    with pytest.raises(ValueError):
        PDBaseline(closure=1.5)


def _fake_checkpoint(path: pathlib.Path, hand: str) -> pathlib.Path:
    from graspxl_jax.config import train_config
    from graspxl_jax.train import checkpoint as ckpt

    path.mkdir(parents=True)
    config = json.loads(json.dumps(train_config(hand).to_dict()))
    (path / ckpt.CHUNK_MANIFEST).write_text(json.dumps({"identity": {"config": config}}))
    (path / ckpt.BRAX_CONFIG).write_text("{}")
    (path / "_METADATA").write_text("{}")
    return path


def test_policy_directory_errors(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        find_checkpoint(tmp_path / "missing")
    with pytest.raises(CheckpointError, match="neither a checkpoint"):
        find_checkpoint(tmp_path)
    run = tmp_path / "run"
    run.mkdir()
    (run / "manifest.json").write_text(json.dumps({"checkpoints": []}))
    with pytest.raises(CheckpointError, match="no finished checkpoint"):
        find_checkpoint(run)
    chunk = _fake_checkpoint(run / "checkpoints" / "000000000064", "mano")
    (run / "manifest.json").write_text(json.dumps({"checkpoints": [chunk.name]}))
    assert find_checkpoint(run) == chunk
    with pytest.raises(HandError, match="trained for hand 'mano', not 'shadow'"):
        load_policy(run, hand="shadow")
    with pytest.raises(CheckpointError, match="observation/action sizes"):
        load_policy(run)


def test_data_root_moves_shared_sources_only(tmp_path):
    shared = data.DEFAULT_DATA_ROOT / "objects" / "gso" / "A" / "model.obj"
    listed = tmp_path / "l.txt"
    listed.write_text(f"procedural:mug-0001\n{shared}\n{tmp_path / 'own.obj'}\n")
    out = data.resolve_sources([str(listed)], tmp_path / "data")
    assert out[0] == "procedural:mug-0001"
    assert out[1] == str(tmp_path / "data" / "objects" / "gso" / "A" / "model.obj")
    assert out[2] == str(tmp_path / "own.obj")
    assert data.resolve_sources([str(listed)])[1] == str(shared)


def test_data_root_lists_a_shared_folder_where_the_data_is(tmp_path):
    # A folder named under ../shared is listed under the data root, where it exists.
    moved = tmp_path / "data" / "objects" / "absent_here"
    for name in ("a", "b"):
        (moved / name).mkdir(parents=True)
        (moved / name / f"{name}.obj").write_text("v 0 0 0\n")
    folder = data.DEFAULT_DATA_ROOT / "objects" / "absent_here"
    out = data.resolve_sources([str(folder)], tmp_path / "data")
    assert out == [str(moved / "a" / "a.obj"), str(moved / "b" / "b.obj")]


def _list(name: str) -> list[str]:
    lines = (ROOT / "objects" / name).read_text().splitlines()
    return [ln.split("#")[0].strip() for ln in lines if ln.split("#")[0].strip()]


def test_training_and_validation_lists():
    train, val = _list("train.txt"), _list("validation.txt")
    assert len(train) >= 58 and len(val) >= 25
    assert len(set(train)) == len(train) and len(set(val)) == len(val)
    assert not set(train) & set(val)
    for names, split in ((train, "train"), (val, "validation")):
        procedural = [n for n in names if n.startswith("procedural:")]
        assert procedural and set(procedural) <= set(split_names(split, FAMILIES))
        others = [n for n in names if not n.startswith("procedural:")]
        assert any("pybullet_random_urdfs" in n for n in others)
        assert any("/gso/" in n for n in others)
    sources = data.resolve_sources([str(ROOT / "objects" / "train.txt")])
    assert len(sources) == len(train)


@pytest.mark.skipif(
    not data.DEFAULT_DATA_ROOT.is_dir(),
    reason=f"no object data beside the repo ({data.DEFAULT_DATA_ROOT})",
)
@pytest.mark.parametrize("split", ["train.txt", "validation.txt"])
def test_listed_meshes_exist_beside_the_repo(split):
    """Every non-procedural source of the training and validation lists resolves to a file
    under ../shared (skipped, not passed, where that data is absent)."""
    sources = data.resolve_sources([str(ROOT / "objects" / split)])
    meshes = [s for s in sources if not s.startswith("procedural:")]
    missing = [s for s in meshes if not os.path.exists(s)]
    assert meshes and not missing, missing[:5]


def test_load_policy_restores_params_and_acts(tmp_path):
    import types

    import jax
    from flax.training import orbax_utils
    from orbax import checkpoint as ocp

    from graspxl_jax.config import apply_overrides, train_config
    from graspxl_jax.control import policy_controller
    from graspxl_jax.train import checkpoint as ckpt

    cfg = apply_overrides(train_config("mano"), ["network.policy_hidden_layer_sizes=(8,)"])
    params = ckpt.params_template(cfg.network, 5, 3)
    params = jax.tree.map(lambda x: x + 0.5, params)  # not the template's values
    chunk = tmp_path / "checkpoints" / "000000000064"
    save_args = orbax_utils.save_args_from_target(params)
    ocp.PyTreeCheckpointer().save(chunk.resolve(), params, force=True, save_args=save_args)
    manifest = dict(
        identity=dict(config=json.loads(json.dumps(cfg.to_dict()))),
        observation_size=5,
        action_size=3,
        steps_done=64,
    )
    (chunk / ckpt.CHUNK_MANIFEST).write_text(json.dumps(manifest))
    (chunk / ckpt.BRAX_CONFIG).write_text("{}")
    policy = load_policy(chunk, hand="mano")
    assert policy.hand == "mano" and policy.observation_size == 5
    for got, want in zip(jax.tree.leaves(policy.params), jax.tree.leaves(params), strict=True):
        np.testing.assert_allclose(got, want)
    cfg = policy.env_config(50)
    assert cfg.phase == "free" and cfg.episode.lift_steps == 50
    act = policy_controller(policy)(types.SimpleNamespace(obs=np.ones((2, 5), np.float32)))
    assert act.shape == (2, 3) and np.all(np.abs(act) <= 1.0)


def test_pd_controller_closes_near_the_target_or_late():
    import types

    from graspxl_jax.control import pd_controller, pd_env_config
    from graspxl_jax.env import default_config
    from graspxl_jax.env.worlds import world_scene
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.scene.build import SceneConfig

    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    cfg = default_config("free")
    baseline = PDBaseline(press=0.002, close_distance=0.03, close_latest=0.8)
    with pytest.raises(ValueError, match="guidance.fingers"):
        pd_controller(scene, cfg, baseline)  # the env's own closing is on by default
    cfg.guidance.fingers = False
    with pytest.raises(ValueError, match="guidance.press"):
        pd_controller(scene, cfg, baseline)  # and so is its press
    controller = pd_controller(scene, pd_env_config(cfg), baseline)
    fingers = list(scene.index.finger_actuator_ids)
    closed = -0.2 + 0.8 * 1.8  # the tiny hand's range is [-0.2, 1.6]
    targets = np.zeros((4, scene.mj_model.nu), np.float32)
    targets[3, fingers] = closed - 0.3 * cfg.action.finger_std  # almost closed
    heading = np.array([[1, 0, 0], [0.6, 0.8, 0], [0, 0, -1], [0, 0, -1]], np.float32)
    state = types.SimpleNamespace(
        info={
            "t": np.array([10, 10, 80, 10]),
            "targets": targets,
            "objective": types.SimpleNamespace(heading=heading),
        },
        metrics={"midpoint_error_cm": np.array([10.0, 2.0, 10.0, 1.0], np.float32)},
    )
    action = np.asarray(controller(state))
    np.testing.assert_allclose(action[:, fingers], [[0, 0], [1, 1], [1, 1], [0.3, 0.3]], atol=1e-4)
    slides = list(scene.index.wrist_actuator_ids[:3])
    # 2 mm along the palm normal (the hand frame's x), as a fraction of the 5 mm a full action
    # offsets the target; with world-frame wrist residuals, along the target heading.
    np.testing.assert_allclose(action[:, slides], [[0.4, 0, 0]] * 4, atol=1e-4)
    cfg.action.wrist_frame = "world"
    action = np.asarray(pd_controller(scene, cfg, baseline)(state))
    np.testing.assert_allclose(action[:, slides], 0.4 * heading, atol=1e-4)
    hinges = list(scene.index.wrist_actuator_ids[3:])
    assert np.all(action[:, hinges] == 0)


def test_evaluate_policy_shipped_and_pd_are_what_they_say(capsys, monkeypatch, tmp_path):
    """``--policy shipped`` is the hand's shipped policy or an error, never the PD fallback the
    rollout CLIs take; ``--policy pd`` points to ``--baseline pd``. Both fail before any object
    is prepared."""
    from graspxl_jax.control import choice
    from graspxl_jax.evaluate.__main__ import main

    monkeypatch.setattr(choice, "POLICIES_DIR", tmp_path)
    argv = ["--objects", "procedural:mug-0000", "--no-progress"]
    assert main(["--policy", "shipped", "--hand", "leap", *argv]) == 2
    err = capsys.readouterr().err
    assert f"error: no shipped policy for 'leap' (looked in {tmp_path / 'leap'})" in err, err
    assert main(["--policy", "pd", *argv]) == 2
    assert "error: --policy pd: for the PD baseline use --baseline pd" in capsys.readouterr().err


def test_a_selector_is_prepared_with_the_settings_of_its_asset(tmp_path):
    """A graspable selector re-prepares its object with the settings the asset was made with
    (`evaluate --no-filter` keeps a 40 cm knife, so must its selector's asset)."""
    import dataclasses

    import trimesh

    from graspxl_jax.evaluate.protocol import _asset_config, graspable_mask
    from graspxl_jax.objects import ObjectConfig, prepare

    long_box = tmp_path / "long.obj"
    trimesh.creation.box((0.4, 0.03, 0.02)).export(long_box)
    config = ObjectConfig(apply_filter=False, max_pieces=2)
    asset = prepare(str(long_box), config, cache_dir=tmp_path / "cache")
    assert _asset_config(asset) == config
    half = {"halfspace": {"normal": [1, 0, 0], "offset": 0.0}}
    mask = graspable_mask(str(long_box), asset, half, tmp_path / "cache")
    assert 0.3 < mask.mean() < 0.7  # the +x half of the box
    # An asset made before the settings were recorded: the defaults.
    bare = dataclasses.replace(asset, meta={k: v for k, v in asset.meta.items() if k != "config"})
    assert _asset_config(bare) == ObjectConfig()
