"""``python -m graspxl_jax.train --plan`` end to end on a tiny config: the CLI trains a
grasp-plan policy (`graspxl_jax.env.plan_env.PlanEnv`: one episode per step) in phase free
and writes a run that loads as a plan policy and acts.

Slow (`make test-slow`): one subprocess, the tiny hand over one box, 8 worlds, 8-step episodes
(grasp 4 + hold 2 + lift 2), one chunk of 16 episodes (one PPO update: 2 minibatches of 8).
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from test_train_resume import _cli

from graspxl_jax.control.policy import RETRY_STD_SCALE, load_policy, policy_controller
from graspxl_jax.env.plan import plan_observation_size, plan_size
from graspxl_jax.evaluate.__main__ import main as evaluate_main
from graspxl_jax.train import checkpoint as ckpt

pytestmark = [pytest.mark.xdist_group("train-plan"), pytest.mark.slow]

PLAN_TINY = [
    "total_steps=16",
    "curriculum.chunk_steps=16",
    "ppo.num_envs=8",
    "ppo.batch_size=8",
    "ppo.num_minibatches=2",
    "ppo.num_updates_per_batch=1",
    "network.policy_hidden_layer_sizes=(16,)",
    "network.value_hidden_layer_sizes=(16,)",
    "env.episode.grasp_steps=4",
    "env.episode.hold_steps=2",
    "env.episode.lift_steps=2",
]


def test_train_plan_writes_a_plan_policy(tmp_path):
    box = tmp_path / "box.obj"
    trimesh.creation.box(extents=(0.05, 0.06, 0.09)).export(box)
    run = tmp_path / "run"
    proc = _cli(
        tmp_path,
        "--hand",
        "test_train_learning:TINY_HAND",
        "--plan",
        "--objects",
        str(box),
        "--out",
        str(run),
        "--set",
        *PLAN_TINY,
    )
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out

    manifest = json.loads((run / ckpt.RUN_MANIFEST).read_text())
    assert manifest["steps_done"] == manifest["total_steps"] == 16
    assert manifest["phases"] == {"fixed": 0, "free": 16}
    assert manifest["checkpoints"] == [f"{16:012d}"]
    config = manifest["identity"]["config"]
    assert config["env"]["plan"]["enabled"] and config["ppo"]["unroll_length"] == 1

    chunk = ckpt.check_chunk(run / ckpt.CHECKPOINTS / manifest["checkpoints"][-1])
    assert chunk["phase"] == "free" and "env_config" not in chunk  # the run config has it
    policy = load_policy(run)
    assert policy.plans
    n_fingers = 2
    assert chunk["action_size"] == policy.action_size == plan_size(n_fingers) == 9
    size = plan_observation_size(policy.train_config.env)
    assert chunk["observation_size"] == policy.observation_size == size
    assert math.isfinite(chunk["metrics"]["eval/episode_reward"])
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if "eval/episode_reward" in r] == [16]

    # The policy chooses a plan from a plan observation, and fills the residual with zeros.
    residual = 8  # the tiny hand's actuators: 6 wrist + 2 fingers
    controller = policy_controller(policy, residual + policy.action_size)
    info = {"plan_obs": jnp.zeros((3, size)), "plan": jnp.zeros((3, 9)), "t": jnp.zeros(3, int)}
    state = type("S", (), {"info": info})()
    actions = np.asarray(controller(state))
    assert actions.shape == (3, residual + 9) and np.all(actions[:, :residual] == 0)
    assert np.all(np.abs(actions[:, residual:]) <= 1) and np.isfinite(actions).all()
    rows = [r for r in rows if "eval/episode_reward" in r]
    assert rows[-1]["episode_length"] == 1  # the env's: one episode per step (the plot's axis)

    # Later attempts draw plans from its distribution: the same keys the same plans, a world's
    # from its own key alone, std 0 its mode; the residual stays zero.
    keys = jax.random.split(jax.random.PRNGKey(3), 3)
    drawn = np.asarray(policy_controller(policy, residual + 9, explore=keys)(state))
    again = np.asarray(policy_controller(policy, residual + 9, explore=keys)(state))
    np.testing.assert_array_equal(drawn, again)
    assert np.all(drawn[:, :residual] == 0) and np.all(np.abs(drawn) < 1)
    assert not np.allclose(drawn[:, residual:], actions[:, residual:], atol=1e-3)
    two = {"plan_obs": info["plan_obs"][:2], "plan": info["plan"][:2], "t": info["t"][:2]}
    alone = policy_controller(policy, residual + 9, explore=keys[:2])(
        type("S", (), {"info": two})()
    )
    np.testing.assert_allclose(np.asarray(alone), drawn[:2], atol=1e-6)
    mode = policy_controller(policy, residual + 9, explore=keys, std_scale=0.0)(state)
    np.testing.assert_allclose(np.asarray(mode), actions, atol=1e-6)

    # `evaluate --attempts 2` on it: every trial fails in 8 steps, so each is tried twice and
    # keeps its first attempt's record.
    result = tmp_path / "attempts.json"
    argv = ["--policy", str(run), "--objects", str(box), "--per-object", "2", "--attempts", "2"]
    argv += ["--object-cache", str(tmp_path / "cache"), "--backend", "native", "--threads", "1"]
    assert evaluate_main([*argv, "--no-progress", "--json", str(result)]) == 0
    evaluated = json.loads(result.read_text())
    assert evaluated["protocol"]["attempts"] == 2
    assert evaluated["protocol"]["retry_std_scale"] == RETRY_STD_SCALE
    assert evaluated["attempts"] == dict(max=2, episodes=4, succeeded_at=[0, 0])
    assert [t["attempt"] for t in evaluated["trials"]] == [0, 0]

    # The closed loop on top of it: a per-step residual run (`train --closed-loop`) whose
    # checkpoint carries the plan policy and acts with both.
    closed = tmp_path / "closed"
    proc = _cli(
        tmp_path,
        "--hand",
        "test_train_learning:TINY_HAND",
        "--closed-loop",
        str(run),
        "--objects",
        str(box),
        "--out",
        str(closed),
        "--set",
        "total_steps=128",
        "curriculum.chunk_steps=128",
        "ppo.num_envs=8",
        "ppo.batch_size=8",
        "ppo.num_minibatches=2",
        "ppo.unroll_length=8",
        "ppo.num_updates_per_batch=1",
        "network.policy_hidden_layer_sizes=(16,)",
        "network.value_hidden_layer_sizes=(16,)",
    )
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out
    manifest = json.loads((closed / ckpt.RUN_MANIFEST).read_text())
    identity = manifest["identity"]
    assert identity["config"]["closed_loop"]["plan_policy"] == str(run)
    assert identity["plan_policy_digest"] == policy.digest
    assert identity["config"]["env"] == config["env"]  # the plan run's env, phase free only
    assert manifest["phases"] == {"fixed": 0, "free": 128}
    loop = load_policy(closed)
    assert loop.closed_loop and not loop.plans
    assert loop.plan_policy.digest == policy.digest and (loop.path / ckpt.PLAN_DIR).is_dir()
    assert loop.action_size == residual and loop.observation_size != size
    act = policy_controller(loop, residual + 9)
    info = dict(info, plan_obs=jnp.ones((3, size)))
    state = type("S", (), {"info": info, "obs": jnp.zeros((3, loop.observation_size))})()
    both = np.asarray(act(state))
    plan_only = np.asarray(controller(type("S", (), {"info": info})()))
    np.testing.assert_array_equal(both[:, residual:], plan_only[:, residual:])
    assert both.shape == (3, residual + 9) and np.isfinite(both).all()
