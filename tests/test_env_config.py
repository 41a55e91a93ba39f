"""The grouped env config: its episode length, the migration of stored flat configs (runs and
checkpoints made before the groups) and the error an old flat override key gets."""

import copy

import pytest

from graspxl_jax.env import default_config, episode_steps, migrate
from graspxl_jax.env.config import FLAT_KEYS, renamed_key
from graspxl_jax.errors import GraspXLError
from graspxl_jax.train.config import apply_overrides, config_from_dict, train_config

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


def test_a_stored_flat_env_config_migrates_to_the_grouped_default():
    want = train_config("mano").env.to_dict()
    want["reward"].update(object_speed_cap=1.0, object_spin_cap=10.0)
    del want["plan"]  # a group added after the flat layout: the caller fills its defaults
    assert migrate(STORED_ENV) == want
    assert migrate(want) == want  # a grouped config comes back as it is


@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_the_whole_flat_env_config_migrates(phase):
    """A full env config of the flat layout (phase, ``reward.scales`` with the caps beside
    them, ``guidance`` a bool) migrates to `default_config`'s, every key covered."""
    grouped = default_config(phase).to_dict()
    flat = _flat(grouped)
    assert set(flat) == set(FLAT_KEYS) | {"phase", "reward", "objective", "plan"}
    assert flat["guidance"] is True and set(flat["reward"]) == {"scales"}
    assert migrate(flat) == grouped


def test_a_stored_flat_run_config_reads_back_grouped():
    """`config_from_dict` (resume identity, policy loading) migrates the stored env config:
    the same values in the grouped keys, and an old run's missing keys at their legacy
    values."""
    stored = train_config("mano").to_dict()
    stored["env"] = copy.deepcopy(STORED_ENV)
    cfg = config_from_dict(stored)
    assert cfg.env.reward.object_spin_cap == 10.0 and cfg.env.reward.object_speed_cap == 1.0
    assert cfg.env.guidance.press == 0.015 and cfg.env.episode.lift_steps == 50
    assert cfg.env.to_dict() == {**migrate(STORED_ENV), "plan": default_config().plan.to_dict()}
    assert not cfg.env.plan.enabled  # a run made before the plan existed: no plan
    for key in ("impratio", "finger_guidance", "wrist_action_frame", "guidance_press"):
        del stored["env"][key]
    old = config_from_dict(stored).env
    assert old.physics.impratio == 1.0 and not old.guidance.fingers
    assert old.action.wrist_frame == "world" and old.guidance.press == 0.0


def test_episode_steps():
    fixed, free = default_config("fixed"), default_config("free")
    free.episode.lift_steps = 50
    assert episode_steps(fixed) == 130  # no lift in phase fixed
    assert episode_steps(fixed, with_lift=True) == 130  # its lift_steps are 0
    assert episode_steps(free) == episode_steps(free, with_lift=True) == 180
    assert episode_steps(free, with_lift=False) == 130


@pytest.mark.parametrize(
    ("make", "item", "new"),
    [
        (default_config, "grasp_steps=50", "episode.grasp_steps"),
        (default_config, "guidance=False", "guidance.wrist"),
        (lambda: train_config("mano"), "env.guidance_press=0.01", "env.guidance.press"),
        (lambda: train_config("mano"), "env.object_spin_cap=10.0", "env.reward.object_spin_cap"),
        (lambda: train_config("mano"), "lift_steps=2", "env.episode.lift_steps"),
    ],
)
def test_an_old_flat_override_names_the_new_key(make, item, new):
    with pytest.raises(GraspXLError, match=f"use '{new}'"):
        apply_overrides(make(), [item])


def test_renamed_key_only_for_flat_env_keys():
    assert renamed_key("success_lift") == "success.lift"
    assert renamed_key("env.finger_guidance") == "env.guidance.fingers"
    assert renamed_key("ppo.num_envs") is None and renamed_key("reward.free.grasp_steps") is None
    with pytest.raises(GraspXLError, match="unknown key") as e:
        apply_overrides(default_config(), ["episode.nonsense=1"])
    assert "grouped" not in str(e.value)


def test_migrate_leaves_its_input_alone():
    """A stored config holding one group and flat keys of the same group (half-migrated by
    hand): the result has both, and the caller's dicts are not written into."""
    stored = {"guidance": {"press": 0.01}, "closure": 0.7}
    before = copy.deepcopy(stored)
    out = migrate(stored)
    assert out["guidance"] == {"press": 0.01, "closure": 0.7}
    assert stored == before
