"""Broken checkpoints end in one clear `CheckpointError`, never a TensorStore or flax traceback.

Each test writes a small real checkpoint (orbax params of a 5-observation, 3-action network
with 8-unit hidden layers, and the manifest `load_policy` reads), checks it loads, then breaks
it one way: a truncated parameter file, a manifest whose network or observation size is not
the saved one's, a policy given an env of another observation size. The rollout CLI turns the
error into one ``error:`` line and exit status 2. Nothing is compiled.
"""

from __future__ import annotations

import importlib
import json
import pathlib

import jax
import numpy as np
import pytest
from flax.training import orbax_utils
from helpers import box_asset
from orbax import checkpoint as ocp

from graspxl_jax import control
from graspxl_jax.config import apply_overrides, train_config
from graspxl_jax.control import load_policy
from graspxl_jax.errors import CheckpointError, GraspXLError
from graspxl_jax.rollout.__main__ import main
from graspxl_jax.train import checkpoint as ckpt

OBS, ACT = 5, 3
HIDDEN = ["network.policy_hidden_layer_sizes=(8,)", "network.value_hidden_layer_sizes=(8,)"]


def _checkpoint(path: pathlib.Path, manifest_overrides=(), observation_size=OBS) -> pathlib.Path:
    """A checkpoint of the `HIDDEN` network for (`OBS`, `ACT`), whose manifest may claim other
    settings (``manifest_overrides``: dotted config overrides; ``observation_size``)."""
    cfg = apply_overrides(train_config("mano"), HIDDEN)
    params = jax.tree.map(lambda x: x + 0.5, ckpt.params_template(cfg.network, OBS, ACT))
    save_args = orbax_utils.save_args_from_target(params)
    ocp.PyTreeCheckpointer().save(path.resolve(), params, force=True, save_args=save_args)
    claimed = apply_overrides(cfg, list(manifest_overrides))
    manifest = dict(
        identity=dict(config=json.loads(json.dumps(claimed.to_dict()))),
        observation_size=observation_size,
        action_size=ACT,
        steps_done=64,
    )
    (path / ckpt.CHUNK_MANIFEST).write_text(json.dumps(manifest))
    (path / ckpt.BRAX_CONFIG).write_text("{}")
    return path


def _no_build(monkeypatch):
    generate = importlib.import_module("graspxl_jax.rollout.run")
    monkeypatch.setattr(generate, "build", lambda *a, **k: pytest.fail("reached the build"))


def _cli_error(argv, capsys) -> str:
    """The one ``error:`` line of a CLI call, after any ``warning:`` lines (these checkpoints
    list no file digests: a load of one before it was broken said it is unverified)."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    rest = "".join(x for x in err.splitlines(True) if not x.startswith("warning: "))
    assert rest.startswith("error: ") and "Traceback" not in err, err
    return err


def test_a_truncated_parameter_file_is_a_checkpoint_error(tmp_path, capsys, monkeypatch):
    """The parameter (array data) files cut to half their bytes (a copy stopped short):
    `load_policy` and the rollout CLI both name the checkpoint and say its params cannot be
    read. (Before the cut the same checkpoint loads, so the cut is what fails.)"""
    chunk = _checkpoint(tmp_path / "policy")
    assert load_policy(chunk).observation_size == OBS
    # Orbax (OCDBT) keeps the arrays in the files of its ``d/`` folders, metadata elsewhere.
    # Which of them a restore reads depends on the arrays' sizes (measured: with these small
    # layers the per-process copies under ocdbt.process_0/d/ are not read at all, and cutting
    # one of them alone still loads the right params), so every data file is cut.
    data = [p for p in chunk.rglob("*") if p.is_file() and p.parent.name == "d"]
    assert data
    for p in data:
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    with pytest.raises(CheckpointError, match=f"cannot read the params of checkpoint {chunk}"):
        load_policy(chunk)
    _no_build(monkeypatch)
    err = _cli_error(["--policy", str(chunk)], capsys)
    assert f"cannot read the params of checkpoint {chunk}" in err


@pytest.mark.parametrize(
    "overrides, observation_size",
    [
        (["network.policy_hidden_layer_sizes=(16,)"], OBS),  # another network size
        ([], OBS + 1),  # another observation size (another hand or env version)
    ],
    ids=["hidden_size", "observation_size"],
)
def test_a_checkpoint_that_does_not_fit_the_network(
    tmp_path, capsys, monkeypatch, overrides, observation_size
):
    """The manifest describes a network the saved params do not fit: the error names the
    checkpoint, the parameter shapes, and the likely causes."""
    chunk = _checkpoint(tmp_path / "policy", overrides, observation_size)
    with pytest.raises(CheckpointError, match=f"checkpoint {chunk} has a parameter of shape"):
        load_policy(chunk)
    _no_build(monkeypatch)
    err = _cli_error(["--policy", str(chunk)], capsys)
    assert "other hand, observation or network size?" in err


def test_a_policy_for_another_observation_size_is_refused_by_the_env(tmp_path):
    """A sound checkpoint whose network takes 5 observations, given a real env (the tiny test
    hand's, whose observations are many more): refused before any action is computed."""
    from graspxl_jax.env import build_worlds, default_config, world_scene
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.scene.build import SceneConfig

    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    env = build_worlds(
        scene.hand, [box_asset()], 1, default_config("free"), scene=scene, backend="native"
    )
    assert env.observation_size != OBS
    choice = control.build(policy=str(_checkpoint(tmp_path / "policy")))
    with pytest.raises(
        CheckpointError, match=f"takes {OBS} observations; this env gives {env.observation_size}"
    ):
        choice.make(env)
    assert issubclass(CheckpointError, GraspXLError)
    np.testing.assert_equal(choice.policy.observation_size, OBS)


def test_a_policy_restores_the_scene_it_trained_in(tmp_path):
    """A run's stored scene config comes back with its policy (evaluation, rollouts); a run
    made before the config was stored counts at the default; other physics only when named."""
    from graspxl_jax.scene.build import SceneConfig

    stored = ["scene.object_friction=2.0", "scene.cone=elliptic"]
    choice = control.build(policy=str(_checkpoint(tmp_path / "new", stored)))
    scene = choice.scene_config(n_pieces=3)
    assert (scene.object_friction, scene.cone, scene.n_pieces) == (2.0, "elliptic", 3)
    assert choice.scene_config(object_friction=None).object_friction is None
    old = _checkpoint(tmp_path / "old")
    manifest = json.loads((old / ckpt.CHUNK_MANIFEST).read_text())
    del manifest["identity"]["config"]["scene"]
    (old / ckpt.CHUNK_MANIFEST).write_text(json.dumps(manifest))
    assert load_policy(old).scene_config == SceneConfig()


@pytest.mark.parametrize("run", ["mano-cpu-cap"])
def test_a_run_made_before_the_scene_was_stored_still_loads(run):
    """A committed run whose manifest holds no scene config loads, at the default scene."""
    from graspxl_jax.scene.build import SceneConfig

    path = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "runs" / run
    if not (path / ckpt.RUN_MANIFEST).is_file():
        pytest.skip(f"{path} is not in this checkout")
    policy = load_policy(path, hand="mano")
    if "scene" not in ckpt.read_json(path / ckpt.RUN_MANIFEST)["identity"]["config"]:
        assert policy.scene_config == SceneConfig()
    assert control.build(policy=str(path)).env_config().phase == "free"
