"""An evaluation's later attempts (``evaluate(..., attempts=A)``, ``--attempts``): each
failed trial is rerun on its own objective with the retry controller, and keeps the record of
its first successful attempt.

The physics is real (`TINY_HAND`, a box, 8-step episodes, native, one world per batch) but
the rollout is a stand-in that makes a world succeed where its controller says so: the
protocol only reads the recorded metrics, and a tiny hand lifts nothing in 8 steps. Each
retry controller succeeds on the worlds whose trial is in its ``wins`` set for that attempt,
so the test knows which attempt each trial must keep. The CLI refuses ``--attempts`` for a
controller that draws no plan before any work.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import box_asset

from graspxl_jax import control
from graspxl_jax.errors import GraspXLError
from graspxl_jax.evaluate import metrics, protocol
from graspxl_jax.evaluate.__main__ import main
from graspxl_jax.evaluate.objectives import retry_keys

pytestmark = pytest.mark.xdist_group("evaluate")

HAND = "test_train_learning:TINY_HAND"
# attempt -> the trials (object, index) that succeed at it; attempt 0 is the controller's.
WINS = {0: {(0, 1)}, 1: {(0, 0), (1, 2)}, 2: {(1, 0), (0, 0)}}
TRIALS = [(o, j) for o in range(2) for j in range(3)]


class _Marked:
    """A controller that says which of its worlds succeed (`_rollout` reads it)."""

    def __init__(self, winners, keys=None):
        self.winners, self.keys = winners, keys

    def __call__(self, state):  # never stepped: `_rollout` stands in for the rollout
        raise AssertionError("the stand-in rollout does not step")


def _rollout(env, controller, objective, n_steps, seed=0, bar=None):
    """Recorded metrics ``(T, N)``: world i succeeds (held, lifted 0.2 m) where
    ``controller.winners[i]``, else is never held; its midpoint error tags the world's
    attempt (so the test can tell whose record a trial kept)."""
    n = len(controller.winners)
    win = np.asarray(controller.winners, np.float32)
    tag = -1.0 if controller.keys is None else float(controller.attempt)
    rec = {k: np.zeros((n_steps, n), np.float32) for k in metrics.RECORD_KEYS}
    rec["success"][-1] = win
    rec["lift"][-1] = 0.2 * win
    rec["n_contacts"][:] = 3 * win
    rec["midpoint_error_cm"][-1] = tag
    if bar is not None:
        bar.update(n_steps)
    return rec


def _evaluate(monkeypatch, attempts, max_worlds=2, calls=None, resume_dir=None):
    choice = control.build("guidance", HAND)
    cfg = choice.env_config(2)
    cfg.episode.grasp_steps, cfg.episode.hold_steps = 4, 2
    objects = [("a", box_asset("a")), ("b", box_asset("b", half=(0.02, 0.03, 0.04)))]
    monkeypatch.setattr(protocol, "rollout", _rollout)
    trial_of = {}  # id(env) -> its trials, in world order

    real_build = protocol.build_objectives

    def build_objectives(env, batch, *a, **k):
        trial_of[id(env)] = [(t.object, t.index) for t in batch]
        return real_build(env, batch, *a, **k)

    monkeypatch.setattr(protocol, "build_objectives", build_objectives)

    def first(env):
        return _Marked([t in WINS[0] for t in trial_of[id(env)]])

    def retry(env, keys):
        trials = trial_of[id(env)]
        ids, index = [objects[o][1].id for o, _ in trials], [j for _, j in trials]
        # The attempt whose keys these are (each world's: its trial's and attempt's alone).
        attempt = next(a for a in (1, 2, 3) if np.array_equal(keys, retry_keys(0, ids, index, a)))
        if calls is not None:
            calls.append((attempt, trials))
        c = _Marked([t in WINS.get(attempt, set()) for t in trials], keys)
        c.attempt = attempt
        return c

    return protocol.evaluate(
        choice.spec,
        objects,
        cfg,
        first,
        per_object=3,
        max_worlds=max_worlds,
        progress=False,
        backend="native",
        threads=1,
        attempts=attempts,
        make_retry=retry,
        retry_key="stand-in",
        resume_dir=resume_dir,
    )


def test_failed_trials_are_retried_and_keep_their_first_success(monkeypatch, tmp_path):
    calls = []
    out = _evaluate(monkeypatch, 3, calls=calls, resume_dir=tmp_path / "kept")
    by_trial = {(0 if t["object"] == "a" else 1, t["trial"]): t for t in out["trials"]}
    # Attempt 0 wins (0, 1); attempt 1 (0, 0) and (1, 2); attempt 2 (1, 0) (not (0, 0) again).
    expect = {(0, 1): 0, (0, 0): 1, (1, 2): 1, (1, 0): 2}
    for trial, row in by_trial.items():
        assert row["attempt"] == expect.get(trial, 0), trial
        assert row["success"] == (trial in expect), trial
        # A success keeps its own attempt's record; a trial no attempt won keeps attempt 0's.
        kept = expect.get(trial, 0)
        assert row["midpoint_error_cm"] == (float(kept) if kept else -1.0), trial
    assert out["overall"]["n_success"] == 4
    outcomes = {**dict.fromkeys(metrics.OUTCOMES, 0), "success": 4, "not_held": 2}
    assert out["overall"]["outcomes"] == outcomes
    # Only the trials still failing are rerun: 6, then 5, then 3 of them.
    retried = {a: sorted(t for c in calls if c[0] == a for t in c[1]) for a in (1, 2)}
    assert retried[1] == sorted(set(TRIALS) - {(0, 1)})
    assert retried[2] == sorted(set(TRIALS) - {(0, 1), (0, 0), (1, 2)})
    assert out["attempts"] == dict(max=3, episodes=6 + 5 + 3, succeeded_at=[1, 2, 1])
    # Each world's keys are its trial's and attempt's alone (`retry` finds its attempt by
    # them, whatever else is in its batch), and differ between attempts.
    key = box_asset("a").id
    assert not np.array_equal(retry_keys(0, [key], [0], 1), retry_keys(0, [key], [0], 2))
    # The attempts' batches are kept apart from attempt 0's, and a rerun takes them all.
    names = sorted(p.name for p in (tmp_path / "kept").iterdir())
    assert names == [
        "attempt-1-0000.npz",
        "attempt-1-0001.npz",
        "attempt-1-0002.npz",
        "attempt-2-0000.npz",
        "attempt-2-0001.npz",
        "batch-0000.npz",
        "batch-0001.npz",
        "batch-0002.npz",
    ]
    again = _evaluate(monkeypatch, 3, resume_dir=tmp_path / "kept")
    assert again["resumed_batches"] == len(names)
    assert again["trials"] == out["trials"] and again["attempts"] == out["attempts"]


def test_one_attempt_is_the_protocol_unchanged(monkeypatch):
    once = _evaluate(monkeypatch, 1)
    assert "attempts" not in once and all("attempt" not in t for t in once["trials"])
    assert once["overall"]["n_success"] == 1
    with pytest.raises(GraspXLError, match="attempts"):
        _evaluate(monkeypatch, 0)


def test_the_cli_refuses_attempts_for_a_controller_that_draws_no_plan(capsys):
    argv = ["--baseline", "pd", "--hand", HAND, "--objects", "procedural:box-0"]
    assert main([*argv, "--attempts", "2"]) == 2
    err = capsys.readouterr().err
    assert "--attempts 2" in err and "the pd baseline acts the same every time" in err
    assert "Traceback" not in err
    assert main([*argv, "--attempts", "0"]) == 2
    assert "--attempts >= 1" in capsys.readouterr().err


def test_keep_first_successes_takes_each_worlds_first_win_and_never_a_pad():
    """The retry loop rollout and generate share: 3 real worlds and a padding world (always
    "winning"); world 1 wins at attempt 0, world 0 at 1 and again at 2 (keeps 1), world 2 at
    2. The padding world's frames are never taken, and the loop stops once all have won."""
    from graspxl_jax.evaluate.attempts import keep_first_successes

    wins = {1: [True, False, False, True], 2: [True, True, True, True]}
    frames = {"x": np.zeros((2, 4)), "y": np.zeros((2, 4, 3))}
    reran, lost_seen = [], []

    def rerun(a):
        reran.append(a)
        return {"x": np.full((2, 4), float(a)), "y": np.full((2, 4, 3), float(a))}

    used = keep_first_successes(
        frames,
        np.array([False, True, False]),
        4,
        rerun,
        lambda f: np.array(wins[int(f["x"][0, 0])][:3]),
        before=lambda a, lost: lost_seen.append(lost.tolist()),
    )
    assert used.tolist() == [1, 0, 2]
    assert reran == [1, 2]  # attempt 3 is never run: every world has won
    assert lost_seen == [[True, False, True], [False, False, True]]
    np.testing.assert_array_equal(frames["x"], [[1.0, 0.0, 2.0, 0.0]] * 2)
    np.testing.assert_array_equal(frames["y"][:, 2], np.full((2, 3), 2.0))

    done = {"x": np.zeros((2, 2))}
    assert keep_first_successes(done, np.array([True, True]), 4, rerun, None).tolist() == [0, 0]
    assert reran == [1, 2]  # nothing rerun
