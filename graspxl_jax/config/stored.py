"""The one reader of stored configs, with versioned migrations.

A stored config is plain JSON data: a run's config (``manifest.json`` ``identity.config``, the
`graspxl_jax.config.schema.train_config` layout), an env config (a motion's metadata, a
dataset's ``dataset.json``: `graspxl_jax.env.default_config`'s layout, written by `env_record`)
or scene settings (a motion's ``scene``, `read_scene`).
Each carries ``version`` (`VERSION`); one written before versions is version 0. `read_config`
and `read_env_config` apply `MIGRATIONS` (version v to v + 1, in order) and then fill in this
version's defaults for keys the data lacks.

The rule that keeps old runs reproducible: within a version, a key added with a default must
keep the old behaviour at that default; a default that changes behaviour comes with a new
version whose migration sets the old value for the configs stored before it.
"""

from __future__ import annotations

import json

from ml_collections import config_dict

from graspxl_jax.config.schema import VERSION, scene_settings, train_config
from graspxl_jax.env.config import default_config
from graspxl_jax.errors import CheckpointError
from graspxl_jax.scene.build import SceneConfig

# Version 0's flat env layout (runs and checkpoints made before the groups store it) and where
# each key lives now; ``objective`` and ``reward.scales`` kept their places.
FLAT_KEYS = {
    "ctrl_dt": "episode.ctrl_dt",
    "grasp_steps": "episode.grasp_steps",
    "hold_steps": "episode.hold_steps",
    "lift_steps": "episode.lift_steps",
    "lift_height": "episode.lift_height",
    "start_distance": "episode.start_distance",
    "displacement_limit": "episode.displacement_limit",
    "impratio": "physics.impratio",
    "max_velocity": "physics.max_velocity",
    "action_std_wrist": "action.wrist_std",
    "action_std_finger": "action.finger_std",
    "wrist_action_frame": "action.wrist_frame",
    "guidance": "guidance.wrist",
    "guidance_pos_step": "guidance.pos_step",
    "guidance_rot_step": "guidance.rot_step",
    "guidance_press": "guidance.press",
    "finger_guidance": "guidance.fingers",
    "finger_guidance_step": "guidance.finger_step",
    "closure": "guidance.closure",
    "close_distance": "guidance.close_distance",
    "close_latest": "guidance.close_latest",
    "distance_features": "observation.distance_features",
    "force_cap": "reward.force_cap",
    "fingertip_weight": "reward.fingertip_weight",
    "distance_clip": "reward.distance_clip",
    "object_speed_cap": "reward.object_speed_cap",
    "object_spin_cap": "reward.object_spin_cap",
    "success_lift": "success.lift",
    "success_midpoint": "success.midpoint",
}

# Version 0's env keys added with a default that changed behaviour, at the value that keeps it
# for configs stored before them: MuJoCo's default contact impratio of 1, no finger guidance,
# world-frame wrist residuals and no guidance press.
_V0_ENV_VALUES = {
    "physics.impratio": 1.0,
    "guidance.fingers": False,
    "action.wrist_frame": "world",
    "guidance.press": 0.0,
}

# Version 0's network keys of that kind: no observation clip, Brax's policy init.
_V0_NETWORK_VALUES = {"obs_clip": 0.0, "policy_output_scale": 1.0}

# Version 1's scene physics (issue 46's A/B, docs/physics_ab.md): the settings that version 2
# added, at their version-1 value, for configs and scene settings stored before it (a key they
# hold stays as stored). Shadow's run config now sets ``finger_gain`` 2 (`HAND_OVERRIDES`): a
# Shadow run stored before keeps the 1 it trained with.
V1_SCENE_VALUES = {
    "object_condim": 3,
    "object_torsional": 0.005,
    "hand_solref": (),
    "hand_solimp": (),
    "finger_gain": 1.0,
}

# Version 1's env keys whose default version 2 changed, at their version-1 value (none: the
# A/B's squeeze, ``guidance.closure`` 1.0, lost).
V1_ENV_VALUES: dict[str, object] = {}

# Version 2's scene settings that version 3 added with a hand's default that changes behaviour,
# at their version-2 value, for configs stored before them: Allegro's run config now turns its
# finger boxes into capsules (`HAND_OVERRIDES`, MJX's parity, issue 47); an Allegro run stored
# before keeps the boxes it trained with.
V2_SCENE_VALUES = {"hand_box_capsules": False}


def _grouped(env: dict) -> dict:
    """``env`` with each key of the flat layout (`FLAT_KEYS`) moved to its group, every other
    key where it is (so a grouped config comes back equal and an unknown key stays for the
    reader to report). ``guidance`` is the flat layout's bool where it is not a dict."""
    out: dict = {}
    for key, value in env.items():
        flat = key in FLAT_KEYS and not (key == "guidance" and isinstance(value, dict))
        if not flat:
            if isinstance(value, dict) and isinstance(out.get(key), dict):
                out[key] = {**value, **out[key]}
            else:
                out[key] = value
            continue
        group, leaf = FLAT_KEYS[key].split(".")
        out.setdefault(group, {})
        if not isinstance(out[group], dict):
            raise CheckpointError(f"stored env config: {group!r} is both a value and a group")
        out[group][leaf] = value
    return out


def _spin_of_velocity(scales: dict) -> None:
    """The spin penalty that ``object_velocity`` included before ``object_spin`` split off
    (their episodes had no lift, so its linear part is unchanged)."""
    if "object_velocity" in scales:
        scales.setdefault("object_spin", scales["object_velocity"])


def _env_v0(env: dict) -> dict:
    """Version 0 -> 1 of an env section: the flat layout grouped, `_V0_ENV_VALUES` where
    missing, and a stored ``reward.scales`` given its spin weight."""
    env = _grouped(env)
    for key, value in _V0_ENV_VALUES.items():
        group, leaf = key.split(".")
        env.setdefault(group, {}).setdefault(leaf, value)
    scales = env.get("reward", {}).get("scales")
    if isinstance(scales, dict):
        _spin_of_velocity(scales)
    return env


def _run_v0(data: dict) -> dict:
    """Version 0 -> 1 of a run config: its env section as `_env_v0`, `_V0_NETWORK_VALUES`
    where missing, and each phase's weights given their spin weight."""
    if "network" in data:
        for key, value in _V0_NETWORK_VALUES.items():
            data["network"].setdefault(key, value)
    if "env" in data:
        data["env"] = _env_v0(data["env"])
    for scales in data.get("reward", {}).values():
        _spin_of_velocity(scales)
    return data


def _env_v1(env: dict) -> dict:
    """Version 1 -> 2 of an env section: `V1_ENV_VALUES` where missing."""
    for key, value in V1_ENV_VALUES.items():
        group, leaf = key.split(".")
        env.setdefault(group, {}).setdefault(leaf, value)
    return env


def _scene_v1(scene: dict) -> dict:
    """Version 1 -> 2 of scene settings: `V1_SCENE_VALUES` where missing."""
    for key, value in V1_SCENE_VALUES.items():
        scene.setdefault(key, value)
    return scene


def _run_v1(data: dict) -> dict:
    """Version 1 -> 2 of a run config: its env section as `_env_v1`, its scene section (made
    where it has none: a run stored before the scene was a section ran the version-1
    defaults) as `_scene_v1`."""
    data["env"] = _env_v1(data.get("env", {}))
    data["scene"] = _scene_v1(data.get("scene", {}))
    return data


def _run_v2(data: dict) -> dict:
    """Version 2 -> 3 of a run config: `V2_SCENE_VALUES` where its scene lacks them."""
    for key, value in V2_SCENE_VALUES.items():
        data.setdefault("scene", {}).setdefault(key, value)
    return data


def _env_v2(env: dict) -> dict:
    """Version 2 -> 3 of an env section: unchanged (version 3 changed scene settings only)."""
    return env


MIGRATIONS = ((_run_v0, _env_v0), (_run_v1, _env_v1), (_run_v2, _env_v2))
"""``MIGRATIONS[v]``: ``(run, env)``, the functions that take a stored run config and a stored
env config of version v to v + 1 (plain dicts, changed in place or returned)."""

assert len(MIGRATIONS) == VERSION


def _migrated(data: dict, which: int, what: str) -> dict:
    """A copy of ``data`` brought up to `VERSION` (``which``: 0 run, 1 env), lists as
    tuples, ``version`` removed."""
    data = _tuples(data)  # new dicts all through: the caller's data stays as it was
    version = data.pop("version", 0)
    if not isinstance(version, int) or not 0 <= version <= VERSION:
        raise CheckpointError(
            f"the stored {what} has version {version!r}; this version of graspxl_jax reads "
            f"versions 0 to {VERSION}"
        )
    for step in MIGRATIONS[version:]:
        data = step[which](data)
    return data


def read_config(data: dict) -> config_dict.ConfigDict:
    """A run's stored config (``manifest.json`` ``identity.config``) as a locked run config of
    this version: migrated, then this version's defaults for the keys it lacks.

    Raises:
      CheckpointError: no config, a version this package does not know, keys this version
        lacks, or values that do not fit.
    """
    if not isinstance(data, dict) or not data.get("hand"):
        raise CheckpointError("the run manifest holds no config")
    stored = _migrated(data, 0, "run config")
    cfg = train_config(stored["hand"])
    _update(cfg, stored, "the run's config")
    return cfg


def read_env_config(data: dict) -> config_dict.ConfigDict:
    """A stored env config (a motion's ``env_config``, a dataset's) as a locked env config of
    this version: migrated, then `graspxl_jax.env.default_config` of its phase for the keys
    it lacks.

    Raises:
      CheckpointError: not a config, a version this package does not know, keys this version
        lacks, or values that do not fit.
    """
    if not isinstance(data, dict):
        raise CheckpointError(f"a stored env config is a JSON object, got {type(data).__name__}")
    stored = _migrated(data, 1, "env config")
    try:
        cfg = default_config(stored.get("phase", "free"))
    except ValueError as e:
        raise CheckpointError(f"the stored env config: {e}") from None
    _update(cfg, stored, "the stored env config")
    return cfg


def read_scene(data: dict, n_pieces: int = SceneConfig.n_pieces) -> SceneConfig:
    """Stored scene settings (`scene_record`: a motion's ``scene``, a dataset's) as a
    `SceneConfig` with ``n_pieces`` P piece slots; a key the data lacks at its default.

    Raises:
      CheckpointError: not an object, or keys `SceneConfig` lacks.
      SceneError: a value `SceneConfig` rejects.
    """
    if not isinstance(data, dict):
        raise CheckpointError(f"stored scene settings are a JSON object, got {type(data).__name__}")
    data = _tuples(data)
    version = data.pop("version", 0)  # version 0 is version 1's layout
    if not isinstance(version, int) or not 0 <= version <= VERSION:
        raise CheckpointError(f"the stored scene settings have version {version!r}")
    if version < 2:
        data = _scene_v1(data)
    unknown = sorted(set(data) - set(scene_settings(SceneConfig())))
    if unknown:
        raise CheckpointError(f"the stored scene settings have keys this version lacks: {unknown}")
    return SceneConfig(n_pieces=n_pieces, **data)


def scene_record(scene: SceneConfig) -> dict:
    """Scene settings as stored data (JSON types, less ``n_pieces``) with their ``version``:
    what `read_scene` reads back."""
    return {"version": VERSION, **json.loads(json.dumps(scene_settings(scene)))}


def env_record(cfg: config_dict.ConfigDict) -> dict:
    """An env config as stored data (JSON types) with its ``version``: what `read_env_config`
    reads back to ``cfg``."""
    return {"version": VERSION, **json.loads(cfg.to_json())}


def _update(cfg: config_dict.ConfigDict, stored: dict, what: str) -> None:
    unknown = _unknown_keys(stored, cfg.to_dict())
    if unknown:
        raise CheckpointError(f"{what} has keys this version lacks: {unknown[:5]}")
    try:
        cfg.update(stored)
    except (TypeError, KeyError, ValueError) as e:
        raise CheckpointError(f"{what} does not fit this version: {e}") from None


def _unknown_keys(stored: dict, known: dict, prefix: str = "") -> list[str]:
    """Dotted keys of ``stored`` that ``known`` lacks."""
    out = []
    for k, v in stored.items():
        if k not in known:
            out.append(prefix + k)
        elif isinstance(v, dict) and isinstance(known[k], dict):
            out += _unknown_keys(v, known[k], f"{prefix}{k}.")
    return out


def _tuples(x):
    if isinstance(x, dict):
        return {k: _tuples(v) for k, v in x.items()}
    return tuple(_tuples(v) for v in x) if isinstance(x, list) else x
