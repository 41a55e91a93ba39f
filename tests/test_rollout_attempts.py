"""A rollout's later attempts (`graspxl_jax.rollout.run.retry`, ``--attempts``): the failed
worlds are rerun with the plan drawn from the policy, each world keeps its first successful
attempt's frames (its actions with them, so the saved motion replays to it), and the keys are
the evaluation's (`retry_keys` of world k's trial k).

A stand-in simulator: no physics, frames whose last step says which worlds succeed, chosen per
attempt by the keys the drawing controller was made with.
"""

from __future__ import annotations

import types

import numpy as np

from graspxl_jax.env.config import default_config
from graspxl_jax.evaluate.metrics import RECORD_KEYS
from graspxl_jax.evaluate.objectives import retry_keys
from graspxl_jax.rollout import run as rollout_run

N, T = 4, 6
WINS = {0: {1}, 1: {0}, 2: {0, 2}}  # attempt -> worlds that succeed at it
ASSET_ID = "asset-id"


def _frames(attempt: int) -> dict:
    win = np.array([w in WINS.get(attempt, set()) for w in range(N)], np.float32)
    f = {k: np.zeros((T + 1, N), np.float32) for k in RECORD_KEYS}
    f["success"][-1] = win
    f["lift"][-1] = 0.2 * win
    f["n_contacts"][:] = 3 * win
    f["action"] = np.full((T + 1, N, 2), float(attempt), np.float32)  # whose actions
    return f


def test_failed_worlds_take_their_first_successful_attempt(monkeypatch):
    cfg = default_config()
    cfg.episode.grasp_steps, cfg.episode.hold_steps, cfg.episode.lift_steps = 2, 2, 2
    made = []

    def make(env, explore=None):
        attempt = next(
            a
            for a in range(1, 5)
            if np.array_equal(explore, retry_keys(5, [ASSET_ID] * N, list(range(N)), a))
        )
        made.append(attempt)
        return attempt

    def make_simulator(env, controller, n_steps):
        return types.SimpleNamespace(
            run=lambda objective, seed, progress=False: _frames(controller)
        )

    monkeypatch.setattr(rollout_run, "make_simulator", make_simulator)
    inputs = types.SimpleNamespace(
        attempts=4, seed=5, config=cfg, choice=types.SimpleNamespace(make=make)
    )
    sim = types.SimpleNamespace(env=types.SimpleNamespace(n_worlds=N), n_steps=T)
    frames = _frames(0)
    notes = []
    used = rollout_run.retry(
        inputs, sim, types.SimpleNamespace(id=ASSET_ID), None, frames, False, notes.append
    )
    # World 1 won at once, 0 at attempt 1, 2 at attempt 2 (0 again there: its attempt 1 kept);
    # world 3 never: it keeps attempt 0's frames. Attempt 3 still ran for world 3.
    assert used == [1, 0, 2, 0]
    assert made == [1, 2, 3]
    np.testing.assert_array_equal(frames["success"][-1], [1, 1, 1, 0])
    np.testing.assert_array_equal(frames["action"][0, :, 0], [1, 0, 2, 0])
    assert notes == [
        "attempt 2 of 4: rerunning 3 of 4",
        "attempt 3 of 4: rerunning 2 of 4",
        "attempt 4 of 4: rerunning 1 of 4",
    ]

    # One attempt: nothing rerun.
    one = _frames(0)
    inputs.attempts = 1
    assert rollout_run.retry(inputs, sim, None, None, one, False, notes.append) == [0] * N
    assert made == [1, 2, 3]
