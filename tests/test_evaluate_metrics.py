"""Evaluation metrics against a NumPy reference on a recorded trajectory built by hand.

The recorded arrays are shaped like the env's per-step metrics after a rollout: ``(T, N)`` for
T control steps of N trials (three objects with different trial counts). The reference is
written with plain loops over trials.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspxl_jax.evaluate import metrics

T = 6
# Trial -> object: 3 trials of object 0, 2 of object 1, 2 of object 2.
TRIAL_OBJECT = np.array([0, 0, 0, 1, 1, 2, 2])
NAMES = ["procedural:mug-0100", "a/b.urdf", "gso/x/model.obj"]


def recorded() -> dict[str, np.ndarray]:
    """Per-step metrics ``(T, N)`` with the cases the reduction must get right."""
    rng = np.random.default_rng(3)
    n = len(TRIAL_OBJECT)
    steps = {k: rng.uniform(0.0, 1.0, (T, n)) for k in metrics.ERROR_KEYS}
    steps["midpoint_error_cm"] *= 20.0
    steps["heading_error_rad"] *= 3.0
    steps["heading_chord"] = 2 * np.sin(steps["heading_error_rad"] / 2)
    steps["lift"] = rng.uniform(0.0, 0.2, (T, n))
    success = np.zeros((T, n))
    success[-1, [0, 2, 3]] = 1.0  # successes at the last step
    success[:-1, 1] = 1.0  # trial 1 succeeded early but not at the last step: a failure
    success[-1, 5] = 1.0  # trial 5 succeeds at the end but was unstable once: a failure
    steps["success"] = success
    steps["unstable"] = np.zeros((T, n))
    steps["unstable"][2, 5] = 1.0
    steps["midpoint_error_cm"][-1, 5] = np.nan  # what a blown-up world reports
    steps["contact_ratio"][-1, 4] = 0.0  # no contact at the end
    return steps


def reference(steps):
    """Per-object and overall stats by loops: ``{name: (n, success_rate, all, successful)}``."""
    n = steps["success"].shape[1]
    trials = []
    for i in range(n):
        unstable = any(steps["unstable"][t, i] > 0 for t in range(T))
        ok = steps["success"][T - 1, i] > 0 and not unstable
        errors = {k: (math.nan if unstable else steps[k][T - 1, i]) for k in metrics.ERROR_KEYS}
        trials.append((ok, errors))

    def stats(rows):
        def mean(values):
            values = [v for v in values if not math.isnan(v)]
            return sum(values) / len(values) if values else None

        keys = metrics.ERROR_KEYS
        all_ = {k: mean([e[k] for _, e in rows]) for k in keys}
        succ = {k: mean([e[k] for ok, e in rows if ok]) for k in keys}
        return len(rows), sum(ok for ok, _ in rows) / len(rows), all_, succ

    out = {
        name: stats([trials[i] for i in range(n) if TRIAL_OBJECT[i] == k])
        for k, name in enumerate(NAMES)
    }
    out["overall"] = stats(trials)
    return out


def _close(got, want):
    if want is None:
        return got is None
    return got is not None and abs(got - want) < 1e-9


def test_final_metrics_last_step_success_and_unstable_trials():
    final = metrics.final_metrics(recorded())
    np.testing.assert_array_equal(final["success"], [1, 0, 1, 1, 0, 0, 0])
    np.testing.assert_array_equal(final["unstable"], [0, 0, 0, 0, 0, 1, 0])
    assert np.isnan(final["heading_error_rad"][5]) and np.isnan(final["lift"][5])
    np.testing.assert_allclose(final["lift"][:5], recorded()["lift"][-1, :5])


def test_summary_matches_reference_per_object_and_overall():
    steps = recorded()
    summary = metrics.summarize(metrics.final_metrics(steps), TRIAL_OBJECT, NAMES)
    want = reference(steps)
    groups = {**summary["objects"], "overall": summary["overall"]}
    assert set(groups) == set(want)
    for name, (n, rate, all_, succ) in want.items():
        got = groups[name]
        assert got["n"] == n and _close(got["success_rate"], rate), name
        assert got["n_success"] == round(rate * n)
        for key in metrics.ERROR_KEYS:
            assert _close(got["all"][key], all_[key]), (name, "all", key)
            assert _close(got["successful"][key], succ[key]), (name, "successful", key)
    # Object 2: no success (trial 5 unstable, trial 6 failed): no means over successful trials.
    assert summary["objects"][NAMES[2]]["successful"]["midpoint_error_cm"] is None
    assert summary["objects"][NAMES[2]]["n_unstable"] == 1
    assert summary["overall"]["n"] == len(TRIAL_OBJECT)
    assert summary["overall"]["success_rate"] == pytest.approx(3 / 7)


def test_overall_equals_mean_of_object_means_with_equal_counts():
    steps = {k: v[:, :6] for k, v in recorded().items()}
    trial_object = np.array([0, 0, 1, 1, 2, 2])
    summary = metrics.summarize(metrics.final_metrics(steps), trial_object, NAMES)
    per_object = [summary["objects"][n]["success_rate"] for n in NAMES]
    assert summary["overall"]["success_rate"] == pytest.approx(np.mean(per_object))


def test_missing_keys_and_table():
    with pytest.raises(KeyError, match="unstable"):
        metrics.final_metrics({k: np.zeros((2, 1)) for k in metrics.ERROR_KEYS})
    summary = metrics.summarize(metrics.final_metrics(recorded()), TRIAL_OBJECT, NAMES)
    table = metrics.format_table(summary, "all")
    lines = table.splitlines()
    assert lines[-1].startswith("overall") and f"{100 * 3 / 7:.1f}" in lines[-1]
    assert len(lines) == 2 + len(NAMES) + 2  # title, header, objects, rule, overall
    assert "-" in metrics.format_table(summary, "successful").splitlines()[4]


def test_outcomes_say_where_each_trial_failed():
    """Hand-built contacts and lifts for one trial per outcome (T = 6, the lift after step 4),
    against the rule written out: success, unstable, then no contact at the last hold step,
    none at the end, lifted no more than the success height, else off target."""
    n_contacts = np.array(
        [
            [3, 3, 0, 2, 2, 2],  # step 3 (hold end): held in all but trial 2
            [3, 3, 0, 0, 2, 2],
            [3, 3, 1, 0, 2, 2],  # trial 2: contact again during the lift, not held at its start
        ],
        float,
    )
    steps = {
        "n_contacts": np.concatenate([np.zeros((3, 6)), n_contacts]),
        "lift": np.tile([0.15, 0.15, 0.15, 0.15, 0.05, 0.15], (6, 1)),
        "success": np.zeros((6, 6)),
        "unstable": np.zeros((6, 6)),
    }
    steps["success"][-1, 0] = 1.0
    steps["unstable"][1, 1] = 1.0
    got = metrics.outcomes(steps, hold_end=4, success_lift=0.1)
    want = ["success", "unstable", "not_held", "dropped", "not_lifted", "off_target"]
    assert list(got) == want == list(metrics.OUTCOMES)
    trials = {k: np.zeros(6) for k in metrics.ERROR_KEYS}
    trials.update(success=got == "success", unstable=got == "unstable", outcome=got)
    stats = metrics.group_stats(trials)
    assert stats["outcomes"] == dict.fromkeys(want, 1)
    assert metrics.format_outcomes({"overall": stats}).startswith("outcomes: success 1, ")
