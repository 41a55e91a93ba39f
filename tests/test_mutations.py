"""Each spec check of `test_spec_rewards.py`, `test_spec_success.py` and
`test_spec_observation.py` fails on a deliberately wrong GraspXL.

Every case applies one mutation with ``monkeypatch`` (a flipped reward weight in the package's
per-phase table, a broken success threshold or rule, two observation blocks swapped, the
observation's vectors left in the world frame, the wrist guidance reversed) and expects the
matching check to raise `AssertionError`. No extra compiles: the checks run the env's pure
pieces eagerly or under small jits, and the guidance check reuses the shared reset.
"""

from __future__ import annotations

import jax.numpy as jnp
import pytest
from ml_collections import config_dict
from test_spec_observation import blocks, check_ablations, check_observation_layout
from test_spec_rewards import (
    GROUP,
    SPEC_SCALES,
    check_directions,
    check_guidance,
    check_scales,
    env_with,
    native_step_run,
    sizes,
    spec_env,
)
from test_spec_success import check_success_thresholds

from graspxl_jax.env import REWARD_SCALES, GraspEnv, default_config, guidance

pytestmark = pytest.mark.xdist_group(GROUP)

WEIGHTED = [(p, k) for p, spec in SPEC_SCALES.items() for k, w in spec.items() if w != 0.0]


@pytest.fixture(autouse=True, scope="module")
def _shared_env_built_before_any_mutation():
    """The spec files share one env and one native step (cached per process); build them here,
    from the package as it is, so that a mutation patched in by one of these tests never leaks
    into them (under xdist this module may run before the spec files)."""
    spec_env()
    native_step_run()


# -- reward weights ---------------------------------------------------------------------------
@pytest.mark.parametrize(("phase", "term"), WEIGHTED)
def test_a_flipped_weight_fails_the_weight_check(monkeypatch, phase, term):
    """Any non-zero weight of either phase with its sign flipped."""
    monkeypatch.setitem(REWARD_SCALES[phase], term, -REWARD_SCALES[phase][term])
    with pytest.raises(AssertionError):
        check_scales(phase)


@pytest.mark.parametrize(
    ("phase", "term"),
    [("free", k) for k, w in SPEC_SCALES["free"].items() if w != 0.0 and k != "anatomy"]
    + [("fixed", "heading"), ("fixed", "rotation")],
)
def test_a_flipped_weight_fails_the_direction_check(monkeypatch, phase, term):
    """The direction check sees a flipped sign in the reward itself (anatomy: the tiny hand
    has no anatomy term)."""
    monkeypatch.setitem(REWARD_SCALES[phase], term, -REWARD_SCALES[phase][term])
    with pytest.raises(AssertionError):
        check_directions(phase)


@pytest.mark.parametrize(("phase", "term", "value"), [("fixed", "object_velocity", -0.1)])
def test_a_weight_that_should_be_zero(monkeypatch, phase, term, value):
    """Phase 1 has no object-velocity penalty (w_o = 0)."""
    monkeypatch.setitem(REWARD_SCALES[phase], term, value)
    with pytest.raises(AssertionError):
        check_scales(phase)
    with pytest.raises(AssertionError):
        check_directions(phase)


# -- success ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "value"),
    [("lift", 0.05), ("lift", 0.2), ("midpoint", 0.05), ("midpoint", 0.2)],
)
def test_a_wrong_success_threshold_fails(monkeypatch, key, value):
    cfg = default_config("free")
    monkeypatch.setattr(cfg.success, key, value)
    with pytest.raises(AssertionError):
        check_success_thresholds(env_with(cfg))


@pytest.mark.parametrize("rule", ["held ignored", "graspable contact only"])
def test_a_wrong_held_rule_fails(monkeypatch, rule):
    """Success without contact, or only with a graspable-part contact."""
    original = GraspEnv._metrics

    def metrics(self, f, terms):
        if rule == "held ignored":
            f = f._replace(contact_graspable=jnp.ones_like(f.contact_graspable))
        else:
            f = f._replace(contact_non_graspable=jnp.zeros_like(f.contact_non_graspable))
        return original(self, f, terms)

    monkeypatch.setattr(GraspEnv, "_metrics", metrics)
    with pytest.raises(AssertionError):
        check_success_thresholds(env_with(default_config("free")))


# -- observation ------------------------------------------------------------------------------
SWAPS = [
    ("object_lin_vel", "object_ang_vel"),
    ("contact_graspable", "contact_non_graspable"),
    ("force_graspable", "force_non_graspable"),
    ("to_graspable", "to_non_graspable"),
    ("heading_error", "midpoint_error"),
    ("finger_q", "tracking_error"),
    ("wrist_vel", "roll_sin_cos"),
    ("lift_progress", "closing"),
]


@pytest.mark.parametrize(("a", "b"), SWAPS)
def test_two_swapped_observation_blocks_fail(monkeypatch, a, b):
    original = GraspEnv._observe

    def observe(self, f, mass, progress, closing):
        obs = original(self, f, mass, progress, closing)
        layout = blocks(*sizes(self), closing=self.config.guidance.fingers)
        parts, start = {}, 0
        for name, n in layout:
            parts[name], start = obs[start : start + n], start + n
        parts[a], parts[b] = parts[b], parts[a]
        return jnp.concatenate(list(parts.values()))

    monkeypatch.setattr(GraspEnv, "_observe", observe)
    with pytest.raises(AssertionError):
        check_observation_layout(env_with(default_config("free")))


def test_world_frame_observations_fail(monkeypatch):
    """Vectors left in the world frame (the hand frame replaced by the identity)."""
    original = GraspEnv._observe
    monkeypatch.setattr(
        GraspEnv,
        "_observe",
        lambda self, f, m, p, c: original(self, f._replace(hand_frame=jnp.eye(3)), m, p, c),
    )
    with pytest.raises(AssertionError):
        check_observation_layout(env_with(default_config("free")))


def test_distance_features_that_ignore_their_switch_fail(monkeypatch):
    original = GraspEnv._observe

    def observe(self, f, mass, progress, closing):  # the distance blocks always on
        keep = self._cfg
        self._cfg = config_dict.ConfigDict(keep.to_dict())
        self._cfg.observation.distance_features = True
        try:
            return original(self, f, mass, progress, closing)
        finally:
            self._cfg = keep

    monkeypatch.setattr(GraspEnv, "_observe", observe)
    with pytest.raises(AssertionError):
        check_ablations()


# -- guidance ---------------------------------------------------------------------------------
@pytest.mark.parametrize("part", ["all", "rotation"])
def test_reversed_guidance_fails(monkeypatch, part):
    """The wrist guidance negated (all six DoFs, or the hinges' rotation only)."""
    original = guidance.wrist_guidance
    sign = jnp.array([-1.0] * 6) if part == "all" else jnp.array([1.0] * 3 + [-1.0] * 3)
    monkeypatch.setattr(guidance, "wrist_guidance", lambda *a: sign * original(*a))
    with pytest.raises(AssertionError):
        check_guidance(native_step_run())
