"""Smoke, determinism and blow-up tests of the batched env over every hand (CPU, 2 worlds).

Each hand compiles exactly one function (`helpers.make_rollout`: reset + 3 steps under one
``jit``, the step compiled once inside a ``lax.scan``); all tests of a hand share it through
`helpers.rollout` and run in one xdist group. MANO runs on MJX (its run is the MJX feature
oracle's), the other hands on the native backend: both backends get every check.
"""

import jax
import numpy as np
import pytest
from helpers import N_STEPS, POISON_STEP, rollout

from graspxl_jax.hands import HANDS


def _per_hand(names):
    return [pytest.param(n, marks=pytest.mark.xdist_group(f"env-{n}")) for n in names]


@pytest.mark.parametrize("hand", _per_hand(HANDS))
def test_reset_and_step_smoke(hand):
    r = rollout(hand)
    env, out = r.env, r.out
    n = env.n_worlds
    assert env.action_size == r.scene.mj_model.nu
    assert r.actions.shape == (N_STEPS, n, env.action_size)
    assert out["reset_obs"].shape == (n, env.observation_size)
    assert out["steps"]["obs"].shape == (N_STEPS, n, env.observation_size)
    assert np.isfinite(out["reset_obs"]).all()
    assert np.isfinite(out["reset_reward"]).all()
    np.testing.assert_array_equal(out["reset_done"], 0.0)
    # The two un-poisoned steps: finite everything, nothing terminated, the state moved.
    for t in range(POISON_STEP):
        for k in ("obs", "reward", "qpos", "qvel", "ctrl"):
            assert np.isfinite(out["steps"][k][t]).all(), (hand, k, t)
        np.testing.assert_array_equal(out["steps"]["done"][t], 0.0)
        np.testing.assert_array_equal(out["steps"]["unstable"][t], 0.0)
    assert not np.allclose(out["steps"]["qpos"][0], out["steps"]["qpos"][1])
    # Sampled objectives: unit headings, finite midpoints.
    np.testing.assert_allclose(np.linalg.norm(out["objective"].heading, axis=-1), 1.0, atol=1e-5)
    assert np.isfinite(out["objective"].midpoint).all()


@pytest.mark.parametrize("hand", _per_hand(HANDS))
def test_nan_velocity_ends_episode_without_nan(hand):
    """World 0 enters the last step with a NaN qvel: done=1, obs finite (zeros), reward 0;
    world 1, untouched, goes on."""
    step = {k: v[POISON_STEP] for k, v in rollout(hand).out["steps"].items()}
    assert step["done"][0] == 1.0
    assert step["unstable"][0] == 1.0
    assert step["reward"][0] == 0.0
    assert np.isfinite(step["obs"][0]).all()
    np.testing.assert_array_equal(step["obs"][0], 0.0)
    assert step["done"][1] == 0.0
    assert np.isfinite(step["obs"][1]).all() and np.isfinite(step["reward"][1])
    assert step["reward"][1] != 0.0


@pytest.mark.parametrize("hand", _per_hand(["mano"]))
def test_same_seed_same_result(hand):
    """Same key and actions -> bit-identical reset and step outputs on CPU; another key ->
    another objective."""
    r = rollout(hand)
    again = r.call(r.key)
    flat_a, tree_a = jax.tree.flatten(r.out)
    flat_b, tree_b = jax.tree.flatten(again)
    assert tree_a == tree_b
    for a, b in zip(flat_a, flat_b, strict=True):
        np.testing.assert_array_equal(a, b)
    other = r.call(jax.random.PRNGKey(1))
    assert not np.array_equal(other["objective"].heading, r.out["objective"].heading)
    assert not np.array_equal(other["reset_obs"], r.out["reset_obs"])
