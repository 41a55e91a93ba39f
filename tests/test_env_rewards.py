"""Reward terms against a plain NumPy reference, on synthetic `Features` (no scene)."""

import jax.numpy as jnp
import numpy as np
import pytest

from graspxl_jax.env import Features, default_config
from graspxl_jax.env.rewards import GRAVITY, anatomy_cost, reward_terms

L, J, U, N = 6, 5, 11, 40


def _features(rng: np.random.Generator, contacts: bool = True) -> Features:
    """Random but plausible features: some links in contact, forces above and below the cap,
    distances above and below the clip."""
    f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    flags = (rng.uniform(size=(2, L)) < 0.5).astype(np.float32) if contacts else np.zeros((2, L))
    return Features(
        finger_q=f(J),
        tracking_error=f(U),
        wrist_vel=f(6),
        object_pos=f(3),
        object_quat=np.array([1, 0, 0, 0], np.float32),
        object_vel=f(6),
        link_pos=f(L, 3),
        hand_frame=np.eye(3, dtype=np.float32),
        midpoint=f(3),
        contact_graspable=flags[0].astype(np.float32),
        contact_non_graspable=flags[1].astype(np.float32),
        force_graspable=rng.uniform(0, 60, L).astype(np.float32),
        force_non_graspable=rng.uniform(0, 60, L).astype(np.float32),
        to_graspable=0.1 * f(L, 3),
        to_non_graspable=0.1 * f(L, 3),
        heading_error=0.5 * f(3),
        heading_angle=np.float32(0.3),
        roll_error=np.float32(rng.uniform(-np.pi, np.pi)),
        midpoint_error=0.1 * f(3),
        lift=np.float32(rng.uniform(-0.02, 0.15)),
        displacement=np.float32(rng.uniform(0, 0.6)),
        table_contact=np.float32(1.0),
        unstable=np.float32(0.0),
    )


def _reference(f: Features, mass: float, tips: np.ndarray, cfg, anatomy: float, goal_vel) -> dict:
    """The reward terms written out with loops over links (float64)."""
    f = Features(*[np.asarray(x, np.float64) for x in f])
    cap = cfg.reward.force_cap * mass * 9.81
    clip = cfg.reward.distance_clip
    weights = [cfg.reward.fingertip_weight if t else 1.0 for t in tips]
    total_w = sum(weights)
    out = dict.fromkeys(
        [
            "contact_graspable",
            "contact_non_graspable",
            "force_graspable",
            "force_non_graspable",
            "distance_graspable",
            "distance_non_graspable",
        ],
        0.0,
    )
    for i in range(L):
        out["contact_graspable"] += f.contact_graspable[i] / L
        out["contact_non_graspable"] += f.contact_non_graspable[i] / L
        if f.contact_graspable[i]:
            out["force_graspable"] += min(f.force_graspable[i], cap) / cap / L
        if f.contact_non_graspable[i]:
            out["force_non_graspable"] += min(f.force_non_graspable[i], cap) / cap / L
        d_g = min(np.sqrt(sum(c * c for c in f.to_graspable[i])), clip)
        d_n = min(np.sqrt(sum(c * c for c in f.to_non_graspable[i])), clip)
        out["distance_graspable"] += weights[i] / total_w * (d_g / clip) ** 2
        out["distance_non_graspable"] += weights[i] / total_w * (d_n / clip) ** 2
    out.update(
        heading=sum(c * c for c in f.heading_error),
        rotation=float(f.roll_error) ** 2,
        midpoint=sum(c * c for c in f.midpoint_error),
        hand_velocity=sum(c * c for c in f.wrist_vel),
        object_velocity=sum((f.object_vel[i] - goal_vel[i]) ** 2 for i in range(3)),
        object_spin=sum(c * c for c in f.object_vel[3:]),
        anatomy=anatomy,
        displacement=1.0 if f.displacement > cfg.episode.displacement_limit else 0.0,
        lift=min(max(float(f.lift) / cfg.success.lift, 0.0), 1.0),
    )
    return out


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_reward_terms_match_numpy_reference(seed, phase):
    rng = np.random.default_rng(seed)
    cfg = default_config(phase)
    f = _features(rng, contacts=seed != 0)
    mass = float(rng.uniform(0.05, 1.0))
    tips = rng.uniform(size=L) < 0.5
    tips[0] = True
    anatomy = float(rng.uniform(0, 2))
    goal_vel = np.array([0, 0, rng.uniform(0, 0.5)], np.float32)
    got = reward_terms(
        f, jnp.float32(mass), jnp.asarray(tips), cfg, jnp.float32(anatomy), jnp.asarray(goal_vel)
    )
    want = _reference(f, mass, tips, cfg, anatomy, goal_vel)
    assert set(got) == set(want) == set(cfg.reward.scales)
    for k, v in want.items():
        np.testing.assert_allclose(float(got[k]), v, rtol=1e-5, atol=1e-6, err_msg=k)


def test_force_terms_saturate_at_the_cap():
    """Forces far above lambda x weight give exactly 1 per contacting link (over L)."""
    cfg = default_config()
    f = _features(np.random.default_rng(7))
    f = f._replace(
        contact_graspable=np.ones(L, np.float32),
        force_graspable=np.full(L, 1e4, np.float32),
        contact_non_graspable=np.zeros(L, np.float32),
        to_graspable=np.full((L, 3), 10.0, np.float32),
    )
    got = reward_terms(f, jnp.float32(0.2), jnp.zeros(L, bool), cfg, jnp.float32(0), jnp.zeros(3))
    assert float(got["force_graspable"]) == pytest.approx(1.0)
    assert float(got["force_non_graspable"]) == 0.0
    assert float(got["contact_graspable"]) == pytest.approx(1.0)
    assert float(got["distance_graspable"]) == pytest.approx(1.0)  # every link beyond the clip
    assert GRAVITY == pytest.approx(9.81)


def test_anatomy_cost_matches_reference():
    rng = np.random.default_rng(3)
    q = rng.normal(size=J).astype(np.float32)
    twist = np.array([1, 0, 0, 1, 0], np.float32)
    abd = np.array([0, 1, 0, 0, 1], np.float32)
    want = q[0] ** 2 + q[3] ** 2 + 0.25 * (q[1] ** 2 + q[4] ** 2)
    got = anatomy_cost(jnp.asarray(q), jnp.asarray(twist), jnp.asarray(abd))
    np.testing.assert_allclose(float(got), want, rtol=1e-6)
