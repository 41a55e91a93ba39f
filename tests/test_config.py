"""The run config (`graspxl_jax.config`): its schema, the one override syntax and its
refusals, and the one reader of stored configs with its versioned migrations."""

import copy
import json
import pathlib
import subprocess

import pytest

from graspxl_jax.config import (
    VERSION,
    apply_overrides,
    check_overrides,
    env_config,
    env_record,
    read_config,
    read_env_config,
    read_scene,
    scene_config,
    scene_record,
    train_config,
)
from graspxl_jax.config.stored import (
    FLAT_KEYS,
    MIGRATIONS,
    V1_ENV_VALUES,
    V1_SCENE_VALUES,
    V2_SCENE_VALUES,
)
from graspxl_jax.env import REWARD_SCALES, default_config
from graspxl_jax.errors import CheckpointError, GraspXLError
from graspxl_jax.scene.build import SceneConfig

REPO = pathlib.Path(__file__).resolve().parents[1]


# ``identity.config.env`` of experiments/runs/mano-cpu-cap/manifest.json (flat layout; its
# speed and spin caps are the run's overrides).
STORED_ENV = {
    "action_std_finger": 0.015,
    "action_std_wrist": 0.005,
    "close_distance": 0.03,
    "close_latest": 0.8,
    "closure": 0.8,
    "ctrl_dt": 0.01,
    "displacement_limit": 0.32,
    "distance_clip": 0.1,
    "distance_features": True,
    "finger_guidance": True,
    "finger_guidance_step": 0.03,
    "fingertip_weight": 4.0,
    "force_cap": 5.0,
    "grasp_steps": 100,
    "guidance": True,
    "guidance_pos_step": 0.05,
    "guidance_press": 0.015,
    "guidance_rot_step": 0.1,
    "hold_steps": 30,
    "impratio": 10.0,
    "lift_height": 0.2,
    "lift_steps": 50,
    "max_velocity": 100.0,
    "object_speed_cap": 1.0,
    "object_spin_cap": 10.0,
    "objective": {
        "candidates": 64,
        "max_width": 0.12,
        "min_clearance": 0.005,
        "toward_centroid": 0.01,
    },
    "start_distance": 0.3,
    "success_lift": 0.1,
    "success_midpoint": 0.1,
    "wrist_action_frame": "hand",
}


def _flat(grouped: dict) -> dict:
    """``grouped`` in the flat layout (`FLAT_KEYS` reversed)."""
    out, flat = copy.deepcopy(grouped), {}
    for old, new in FLAT_KEYS.items():
        group, leaf = new.split(".")
        if group in out and leaf in out[group]:
            flat[old] = out[group].pop(leaf)
    return {**{k: v for k, v in out.items() if v != {}}, **flat}


def _json(x):
    return json.loads(json.dumps(x))


# ---- the schema


def test_the_run_config_holds_the_env_config_less_phase_and_weights():
    """``env`` is `default_config`'s groups (no phase, no ``reward.scales``; the lift of
    evaluation), ``reward.<phase>`` its weights, ``scene`` `SceneConfig` less ``n_pieces``."""
    cfg = train_config("mano")
    assert cfg.version == VERSION == len(MIGRATIONS)
    env = default_config("fixed").to_dict()
    del env["phase"], env["reward"]["scales"]
    env["episode"]["lift_steps"] = 50
    assert cfg.env.to_dict() == env
    assert cfg.reward.to_dict() == REWARD_SCALES
    assert scene_config(cfg) == SceneConfig()
    for phase in ("fixed", "free"):
        want = default_config(phase)
        want.episode.lift_steps = 50
        got = env_config(cfg, phase)
        assert got.to_dict() == want.to_dict() and got.is_locked
    assert train_config("faive").ppo.num_envs == 2048
    assert train_config("mano", plan=True).env.plan.enabled


# ---- overrides


def test_overrides_parse_python_literals_and_bare_strings():
    cfg = apply_overrides(
        train_config("mano"),
        [
            "network.policy_hidden_layer_sizes=(64, 64)",
            "network.value_hidden_layer_sizes=[32]",
            "network.policy_init_std=1",
            "env.guidance.fingers=false",
            "scene.cone=elliptic",
            "scene.iterations=8",
            "scene.object_friction=None",
            "env.episode.grasp_steps=60",
            "env.episode.grasp_steps=70",  # in order: the last one wins
        ],
    )
    assert cfg.network.policy_hidden_layer_sizes == (64, 64)
    assert cfg.network.value_hidden_layer_sizes == (32,)
    assert cfg.network.policy_init_std == 1.0 and cfg.env.guidance.fingers is False
    assert (cfg.scene.cone, cfg.scene.iterations, cfg.scene.object_friction) == (
        "elliptic",
        8,
        None,
    )
    assert cfg.env.episode.grasp_steps == 70


@pytest.mark.parametrize(
    ("item", "new"),
    [
        ("episode.grasp_steps=60", "env.episode.grasp_steps"),  # the env config's own spelling
        ("plan.rot_scale=0.6", "env.plan.rot_scale"),
        ("guidance.press=0.01", "env.guidance.press"),
        ("reward.force_cap=1.0", "env.reward.force_cap"),
        ("reward.scales.midpoint=-3", "reward.free.midpoint"),  # evaluate/rollout's weights
        ("cone=elliptic", "scene.cone"),  # bench env --scene's
        ("grasp_steps=50", "env.episode.grasp_steps"),  # the flat env layout's
        ("guidance=False", "env.guidance.wrist"),
        ("env.guidance_press=0.01", "env.guidance.press"),
        ("env.object_spin_cap=10.0", "env.reward.object_spin_cap"),
    ],
)
def test_an_old_spelling_is_refused_with_the_new_name(item, new):
    with pytest.raises(GraspXLError, match=f"unknown key .*'{new}'"):
        apply_overrides(train_config("mano"), [item], phase="free")
    with pytest.raises(GraspXLError, match=f"'{new}'"):
        apply_overrides(train_config("mano"), [item])


def test_a_key_of_two_phases_names_both_in_training():
    with pytest.raises(GraspXLError, match="'reward.fixed.midpoint' or 'reward.free.midpoint'"):
        apply_overrides(train_config("mano"), ["reward.scales.midpoint=-3"])


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("ppo.num_envs=8", "training setting"),
        ("network.obs_clip=1.0", "training setting"),
        ("curriculum.chunk_steps=8", "training setting"),
        ("total_steps=8", "training setting"),
        ("seed=1", "training setting"),
        ("reward.fixed.midpoint=-3", "run phase free"),
    ],
)
def test_a_command_that_does_not_train_refuses_training_keys(item, match):
    with pytest.raises(GraspXLError, match=match):
        check_overrides([item], phase="free")
    check_overrides([item])  # a training run takes them


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("env.episode.grasp_steps", "key=value"),
        ("=3", "key=value"),
        ("env.episode.nonsense=1", "unknown key 'env.episode.nonsense'$"),
        ("env.episode=3", "group of settings"),
        ("env.episode.grasp_steps=2.5", "grasp_steps"),
        ("env.episode.grasp_steps.x=1", "unknown key"),
        ("scene.iterations=two", "scene.iterations takes an int or None"),
        ("network.policy_init_std='big'", "takes a float or None"),
        ("version=2", "not a setting"),
    ],
)
def test_bad_overrides_are_refused(item, match):
    with pytest.raises(GraspXLError, match=match):
        check_overrides([item])


def test_the_app_page_keys_are_run_config_keys():
    """The app's page may set only run config keys, as the rollout's ``--set`` takes them."""
    from graspxl_jax.app.limits import PAGE_OVERRIDES

    for key, (kind, lo, _) in PAGE_OVERRIDES.items():
        check_overrides([f"{key}={kind(lo)!r}"], phase="free")


def test_every_leaf_of_the_env_config_is_an_env_key_of_the_run_config():
    """What the env config calls ``<group>.<key>`` every command sets as ``env.<group>.<key>``
    (the weights: ``reward.<phase>.<key>``)."""
    env = default_config("free")
    items = []
    for group, values in env.items():
        if group == "phase":
            continue
        for key, value in values.items():
            if group == "reward" and key == "scales":
                items += [f"reward.free.{k}={v!r}" for k, v in value.items()]
            else:
                items.append(f"env.{group}.{key}={value!r}")
    cfg = apply_overrides(train_config("mano"), items, phase="free")
    assert env_config(cfg, "free").to_dict() == env.to_dict()


# ---- the stored config and its migrations


def test_a_config_reads_back_as_it_was_stored():
    cfg = apply_overrides(
        train_config("shadow", plan=True),
        [
            "network.policy_hidden_layer_sizes=(8,)",
            "scene.cone=elliptic",
            "reward.free.heading=-2.0",
        ],
    )
    back = read_config(_json(cfg.to_dict()))
    assert back.to_dict() == cfg.to_dict() and back.is_locked
    env = env_config(cfg, "free")
    assert read_env_config(_json(env_record(env))).to_dict() == env.to_dict()
    assert env_record(env)["version"] == VERSION
    scene = scene_config(cfg, n_pieces=3)
    assert read_scene(_json(scene_record(scene)), 3) == scene


def test_a_stored_flat_env_config_migrates_to_the_grouped_default():
    """Version 0's flat env layout (a run's ``env``) reads back grouped, every value kept;
    a group added since (``plan``) at its defaults."""
    stored = _json(train_config("mano").to_dict())
    del stored["version"]
    stored["env"] = copy.deepcopy(STORED_ENV)
    cfg = read_config(stored)
    want = train_config("mano").env.to_dict()
    want["reward"].update(object_speed_cap=1.0, object_spin_cap=10.0)
    assert cfg.env.to_dict() == want
    assert not cfg.env.plan.enabled  # a run made before the plan existed: no plan


@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_the_whole_flat_env_config_migrates(phase):
    """A full env config of the flat layout (phase, ``reward.scales`` with the caps beside
    them, ``guidance`` a bool: a version-0 motion or dataset) reads back as `default_config`'s,
    every key covered."""
    grouped = default_config(phase).to_dict()
    flat = _flat(grouped)
    assert set(flat) == set(FLAT_KEYS) | {"phase", "reward", "objective", "plan", "randomize"}
    assert flat["guidance"] is True and set(flat["reward"]) == {"scales"}
    assert read_env_config(flat).to_dict() == grouped


def test_version_0_keys_whose_default_changed_read_at_their_old_value():
    """Keys added with a default that changed behaviour (impratio, finger guidance, the wrist
    frame, the press, the observation clip, the policy init, the spin weight) read back, in a
    version-0 config that lacks them, at the value that kept the old behaviour; in a config of
    this version at the default."""
    stored = _json(train_config("mano").to_dict())
    for key in ("physics.impratio", "guidance.fingers", "action.wrist_frame", "guidance.press"):
        group, leaf = key.split(".")
        del stored["env"][group][leaf]
    del stored["network"]["obs_clip"], stored["network"]["policy_output_scale"]
    for scales in stored["reward"].values():
        del scales["object_spin"]
    now = read_config(stored)  # version 1: the defaults
    assert now.to_dict() == train_config("mano").to_dict()
    del stored["version"]
    old = read_config(stored)
    assert old.env.physics.impratio == 1.0 and not old.env.guidance.fingers
    assert old.env.action.wrist_frame == "world" and old.env.guidance.press == 0.0
    assert old.network.obs_clip == 0.0 and old.network.policy_output_scale == 1.0
    assert old.reward.free.object_spin == old.reward.free.object_velocity == -1.5
    env = _json(default_config("free").to_dict())
    del env["physics"]["impratio"], env["reward"]["scales"]["object_spin"]
    old_env = read_env_config(env)
    assert old_env.physics.impratio == 1.0 and old_env.reward.scales.object_spin == -1.5


def test_the_reader_leaves_its_input_alone():
    """A stored env config holding one group and flat keys of the same group (half-migrated
    by hand): the result has both, and the caller's dicts are not written into."""
    stored = {"guidance": {"press": 0.01}, "closure": 0.7}
    before = copy.deepcopy(stored)
    out = read_env_config(stored)
    assert (out.guidance.press, out.guidance.closure) == (0.01, 0.7)
    assert stored == before


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(version=VERSION + 1), "version"),
        (lambda d: d.update(version="1"), "version"),
        (lambda d: d.update(from_the_future=1), "from_the_future"),
        (lambda d: d["env"]["episode"].update(grasp_steps="many"), "does not fit"),
        (lambda d: d.clear(), "no config"),
    ],
)
def test_the_reader_refuses_what_it_cannot_read(change, match):
    stored = _json(train_config("mano").to_dict())
    change(stored)
    with pytest.raises(CheckpointError, match=match):
        read_config(stored)


def test_every_tracked_manifest_reads_through_the_migrations():
    """Every stored run config in the repository (run and checkpoint manifests, the shipped
    policies) reads; where a checkpoint also stored its phase's resolved env config (written
    before this version), the reader derives the same one from the run config."""
    names = subprocess.run(
        ["git", "ls-files", "*manifest.json"], cwd=REPO, capture_output=True, text=True
    ).stdout.split()
    read = 0
    for name in names:
        manifest = json.loads((REPO / name).read_text())
        stored = manifest.get("identity", {}).get("config")
        if not stored:
            continue
        cfg = read_config(stored)
        read += 1
        if "env_config" in manifest:
            got = env_config(cfg, manifest["phase"]).to_dict()
            assert got == read_env_config(manifest["env_config"]).to_dict(), name
    assert read > 0


def test_version_1_configs_read_back_version_1_physics():
    """A run config, env config or scene settings stored before version 2 (the shipped
    policies', every run before issue 46's A/B) reads back at version 1's physics where it
    lacks a key version 2 added or whose default it changed (`V1_SCENE_VALUES`,
    `V1_ENV_VALUES`); one of this version at this version's defaults."""
    stored = _json(train_config("mano").to_dict())
    stored["version"] = 1
    for key in V1_SCENE_VALUES:
        del stored["scene"][key]
    for key in V1_ENV_VALUES:
        group, leaf = key.split(".")
        del stored["env"][group][leaf]
    old = read_config(stored)
    assert {k: old.scene[k] for k in V1_SCENE_VALUES} == V1_SCENE_VALUES
    assert {k: old.env[k.split(".")[0]][k.split(".")[1]] for k in V1_ENV_VALUES} == V1_ENV_VALUES
    scene = scene_record(SceneConfig())
    assert read_scene(scene) == SceneConfig()
    scene["version"] = 1
    for key in V1_SCENE_VALUES:
        del scene[key]
    got = read_scene(scene)
    assert {k: getattr(got, k) for k in V1_SCENE_VALUES} == V1_SCENE_VALUES
    env = env_record(default_config("free"))
    env["version"] = 1
    for key in V1_ENV_VALUES:
        group, leaf = key.split(".")
        del env[group][leaf]
    old_env = read_env_config(env)
    assert {k: old_env[k.split(".")[0]][k.split(".")[1]] for k in V1_ENV_VALUES} == V1_ENV_VALUES


@pytest.mark.parametrize("hand", ["mano", "shadow", "faive", "allegro", "leap"])
def test_shipped_policies_keep_the_physics_they_trained_in(hand):
    """A shipped policy's stored config reads back at the physics it trained in, so evaluating
    it without ``--set scene.*`` never runs this version's defaults instead
    (docs/physics_ab.md): one stored before version 2 at version 1's physics (none shipped
    now), a newer one (Shadow's at its doubled finger gains) as stored."""
    manifest = REPO / "graspxl_jax" / "policies" / hand / "graspxl_manifest.json"
    stored = json.loads(manifest.read_text())["identity"]["config"]
    cfg = read_config(stored)
    got = scene_config(cfg)
    if stored.get("version", 0) < 2:
        assert {k: getattr(got, k) for k in V1_SCENE_VALUES} == V1_SCENE_VALUES
        env = {k: cfg.env[k.split(".")[0]][k.split(".")[1]] for k in V1_ENV_VALUES}
        assert env == V1_ENV_VALUES
    else:
        want = {k: tuple(v) if isinstance(v, list) else v for k, v in stored["scene"].items()}
        assert {k: getattr(got, k) for k in want} == want
        assert hand != "shadow" or got.finger_gain == 2.0


def test_the_physics_defaults_are_issue_46s_winner():
    """The scene's physics after issue 46's A/B on the validation split (docs/physics_ab.md):
    pyramidal cone, condim 3, the hands' own solref / solimp, object friction 3.0, impratio
    10, closure 0.8, and Shadow's finger actuators at twice Menagerie's kp and force limits
    (the only change that won: `HAND_OVERRIDES`); MANO and the other hands at their own. LEAP's
    geoms at MuJoCo's default solref / solimp (MJX's parity, issue 47); a LEAP run stored with
    Menagerie's stiff ones keeps them. Allegro's finger boxes as capsules and its finger
    actuators at twice their kp (MJX's parity, issue 47)."""
    scene = SceneConfig()
    got = {k: getattr(scene, k) for k in ("cone", "object_friction", "table_friction")}
    assert got == {"cone": "pyramidal", "object_friction": 3.0, "table_friction": 1.0}
    assert (scene.object_condim, scene.object_torsional) == (3, 0.005)
    assert (scene.hand_solref, scene.hand_solimp, scene.finger_gain) == ((), (), 1.0)
    env = default_config("free")
    assert (env.physics.impratio, env.guidance.closure) == (10.0, 0.8)
    hands = ("mano", "shadow", "faive", "allegro", "leap")
    gains = {h: train_config(h).scene.finger_gain for h in hands}
    assert gains == {"mano": 1.0, "shadow": 2.0, "faive": 1.0, "allegro": 2.0, "leap": 1.0}
    capsules = {h for h in hands if train_config(h).scene.hand_box_capsules}
    assert capsules == {"allegro"} and not scene.hand_box_capsules
    assert scene_config(train_config("shadow")).finger_gain == 2.0
    contacts = {h: train_config(h).scene.hand_solref for h in ("mano", "shadow", "allegro")}
    assert contacts == {"mano": (), "shadow": (), "allegro": ()}
    leap = scene_config(train_config("leap"))
    assert (leap.hand_solref, leap.hand_solimp) == ((0.02, 1.0), (0.9, 0.95, 0.001, 0.5, 2.0))
    stiff = train_config("leap").to_dict()
    stiff["scene"].update(hand_solref=[], hand_solimp=[])
    stiff["version"] = VERSION
    assert scene_config(read_config(stiff)).hand_solref == ()


def test_version_2_configs_read_back_version_2_physics():
    """An Allegro run stored before version 3 (`allegro-grid3`'s, without
    ``hand_box_capsules``) reads back with the boxes it trained with, not the capsules Allegro's
    run config has now (`V2_SCENE_VALUES`); one that stored the key, as stored."""
    stored = _json(train_config("allegro").to_dict())
    stored["version"] = 2
    del stored["scene"]["hand_box_capsules"]
    stored["scene"]["finger_gain"] = 1.0
    old = scene_config(read_config(stored))
    assert {k: getattr(old, k) for k in V2_SCENE_VALUES} == V2_SCENE_VALUES
    assert old.finger_gain == 1.0  # a version-2 key: as stored
    stored["scene"]["hand_box_capsules"] = True
    assert scene_config(read_config(stored)).hand_box_capsules
    assert scene_config(read_config(_json(train_config("allegro").to_dict()))).hand_box_capsules
