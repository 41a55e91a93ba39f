"""The success flag ``metrics["success"]`` against its specification.

The original code (docs/design.md "Facts and sources"): object raised > 10 cm AND midpoint
within 10 cm of the target at the step; the paper (sec. 4.1 "Grasping Success Rate") adds
"remains stable until the sequence terminates", for which ours (docs/evaluation.md,
``success_rate``) requires the object held: at least one hand-object contact at the step.
Checks are plain functions raising `AssertionError` (`test_mutations.py` runs them on a broken
env).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from test_spec_rewards import GROUP, env_with, features, mass, native_step_run, sizes

from graspxl_jax.env import default_config

pytestmark = pytest.mark.xdist_group(GROUP)

SUCCESS_LIFT = 0.10  # m (paper sec. 4.1: "lifted higher than 10cm"; the original code)
SUCCESS_MIDPOINT = 0.10  # m (the original code: midpoint within 10 cm of the target)


def _success(genv, lift: float, mid_err: float, contact: str) -> float:
    """``metrics["success"]`` of `GraspEnv._metrics` on constructed features: object lifted by
    ``lift``, midpoint error of norm ``mid_err`` (along a diagonal), ``contact`` one of
    ``"graspable"``, ``"non_graspable"``, ``"none"`` (one link in contact)."""
    n_l, _, _ = sizes(genv)
    one = np.zeros(n_l)
    one[-1] = 1.0
    c_g = one if contact == "graspable" else np.zeros(n_l)
    c_n = one if contact == "non_graspable" else np.zeros(n_l)
    f = features(
        genv,
        lift=lift,
        midpoint_error=mid_err * np.array([1.0, -1.0, 1.0]) / np.sqrt(3.0),
        contact_graspable=c_g,
        contact_non_graspable=c_n,
    )
    _, terms = genv._reward(f, mass(genv), jnp.zeros(3))
    return float(genv._metrics(f, terms)["success"])


CASES = [  # (lift m, midpoint error m, contact, success)
    (0.15, 0.02, "graspable", 1.0),
    (0.101, 0.02, "graspable", 1.0),  # just raised enough
    (0.099, 0.02, "graspable", 0.0),  # just too low
    (0.0, 0.0, "graspable", 0.0),  # on the table, on target
    (0.15, 0.099, "graspable", 1.0),  # midpoint just inside
    (0.15, 0.101, "graspable", 0.0),  # just outside
    (0.15, 0.02, "none", 0.0),  # raised and on target, but not held
    (0.15, 0.02, "non_graspable", 1.0),  # held is any hand-object contact
    (0.099, 0.101, "none", 0.0),
]


def check_success_thresholds(genv) -> None:
    """Every case of `CASES` on `GraspEnv._metrics`."""
    got = [_success(genv, lift, mid, c) for lift, mid, c, _ in CASES]
    want = [s for *_, s in CASES]
    bad = [(case, g) for case, g in zip(CASES, got, strict=True) if g != case[-1]]
    assert got == want, bad


def check_native_success(run: dict) -> None:
    """The native step (`native_step_run`): world 0 (box raised ~19 cm, touching the fingers,
    hand on target) succeeds; world 1 (box on the table) is not lifted; world 2 (box raised
    12 cm, clear of the hand) is not held. Nothing succeeds at reset."""
    m = run["step"].metrics
    assert m["lift"][0] > SUCCESS_LIFT and m["lift"][2] > SUCCESS_LIFT, m["lift"]
    assert abs(m["lift"][1]) < 1e-3, m["lift"]
    assert (m["midpoint_error_cm"] < 100 * SUCCESS_MIDPOINT).all(), m["midpoint_error_cm"]
    assert m["n_contacts"][0] > 0 and m["n_contacts"][2] == 0, m["n_contacts"]
    np.testing.assert_array_equal(m["success"], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(run["reset"].metrics["success"], 0.0)


def test_success_thresholds_on_constructed_features():
    """The original code's success (lift > 10 cm, midpoint within 10 cm) plus ours: held at the
    step (docs/evaluation.md ``success_rate``), each just inside and just outside."""
    check_success_thresholds(env_with(default_config("free")))


def test_success_thresholds_are_10_cm():
    """Paper sec. 4.1 and the original code: 10 cm lift, 10 cm midpoint, in both phases."""
    for phase in ("fixed", "free"):
        cfg = default_config(phase)
        assert cfg.success.lift == SUCCESS_LIFT and cfg.success.midpoint == SUCCESS_MIDPOINT


def test_a_native_step_with_the_object_raised_and_held_succeeds():
    """Success is 1 on a real native env step (phase free) where the box is raised and touches
    the fingers, 0 where it rests on the table or is raised but not touched."""
    check_native_success(native_step_run())
