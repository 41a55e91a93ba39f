"""Objective sampling (the paper's heuristics) and user objectives: properties, no scene."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import box_asset, object_data

from graspxl_jax import rotations as rot
from graspxl_jax.env import default_config, make_objective, sample_objective
from graspxl_jax.env.objectives import world_points
from graspxl_jax.errors import ObjectiveError

TABLE_TOP = 0.5
N_KEYS = 256
# A 20 cm x 6 cm x 4 cm bar resting on the table: many (heading, roll) pairs are too wide.
BAR = box_asset("bar", (0.10, 0.03, 0.02), n_points=400)
REST = (0.0, 0.0, TABLE_TOP + 0.02)


def _widths(points: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Extent of ``points`` ``(P, 3)`` along each frame's y axis ``(K, 3, 3)``: ``(K,)``."""
    proj = points @ frames[:, :, 1].T  # (P, K)
    return proj.max(0) - proj.min(0)


def _frames(heading: np.ndarray, roll: np.ndarray) -> np.ndarray:
    return np.asarray(jax.vmap(rot.heading_roll_frame)(jnp.asarray(heading), jnp.asarray(roll)))


def _sample(obj, cfg, n=N_KEYS, seed=0):
    keys = jax.random.split(jax.random.PRNGKey(seed), n)
    fn = jax.jit(jax.vmap(lambda k, o: sample_objective(k, o, cfg, TABLE_TOP), in_axes=(0, None)))
    return jax.tree.map(np.asarray, fn(keys, obj))


def _pre_shift(target, pts, mask, step):
    """For each target, the distance to the closest ``p + step * unit(centroid - p)`` over the
    masked points ``p`` (0 when made from a masked point by the paper's rule), and which ``p``
    (index into the masked points)."""
    g = pts[mask > 0]
    c = g.mean(0)
    moved = g + step * (c - g) / np.linalg.norm(c - g, axis=1, keepdims=True)
    gaps = np.linalg.norm(target[:, None] - moved[None], axis=-1)
    return gaps.min(1), gaps.argmin(1)


@pytest.fixture(scope="session")
def bar():
    obj = object_data(BAR, REST)
    pts, nrm = (np.asarray(x) for x in world_points(obj))
    return obj, pts, nrm


def test_sampled_objectives_follow_the_heuristics(bar):
    obj, pts, nrm = bar
    cfg = default_config()
    cfg.objective.candidates = 64  # a valid candidate exists for (practically) every key
    o = _sample(obj, cfg)
    np.testing.assert_allclose(np.linalg.norm(o.heading, axis=1), 1.0, atol=1e-5)
    assert ((o.roll >= 0) & (o.roll < 2 * np.pi)).all()
    # 12 cm rule across the hand after the roll, and the start pose clears the table.
    frames = _frames(o.heading, o.roll)
    widths = _widths(pts, frames)
    assert (widths < cfg.objective.max_width).all(), widths.max()
    wrist = o.midpoint - cfg.start_distance * o.heading
    assert (wrist[:, 2] > TABLE_TOP).all()
    # Target: a surface point facing the hand, moved 1 cm toward the graspable centroid.
    gap, which = _pre_shift(o.midpoint, pts, np.ones(len(pts)), cfg.objective.toward_centroid)
    assert gap.max() < 1e-5
    assert (np.einsum("kj,kj->k", nrm[which], -o.heading) > 0.2).all()
    dist = np.linalg.norm(o.midpoint[:, None] - pts[None], axis=-1).min(1)
    assert dist.max() < 0.015
    # Headings cover the sphere's lower/side part: not all the same.
    assert np.linalg.norm(o.heading.mean(0)) < 0.9


def test_twelve_cm_rule_is_not_vacuous(bar):
    """Uniform (heading, roll) pairs are often too wide for this bar, so the rule selects."""
    _, pts, _ = bar
    rng = np.random.default_rng(0)
    h = rng.normal(size=(512, 3))
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    widths = _widths(pts, _frames(h, rng.uniform(0, 2 * np.pi, 512)))
    assert (widths >= 0.12).mean() > 0.3


def test_sampling_uses_only_graspable_points(bar):
    obj, pts, _ = bar
    local = np.asarray(obj.points)
    mask = (local[:, 0] > 0.03).astype(np.float32)  # one end of the bar
    o = _sample(obj._replace(graspable=jnp.asarray(mask)), default_config(), seed=1)
    np.testing.assert_array_equal(o.graspable, np.broadcast_to(mask, o.graspable.shape))
    gap, which = _pre_shift(o.midpoint, pts, mask, 0.01)
    assert gap.max() < 1e-5
    assert (local[mask > 0][which][:, 0] > 0.03).all()
    # The width rule is measured over the graspable part only: 7 cm x 6 cm x 4 cm fits anyway.
    widths = _widths(pts[mask > 0], _frames(o.heading, o.roll))
    assert (widths < 0.12).all()
    dist = np.linalg.norm(o.midpoint[:, None] - pts[mask > 0][None], axis=-1).min(1)
    assert dist.max() < 0.015


def test_no_valid_candidate_keeps_the_narrowest():
    """A 30 cm cube can never pass the 12 cm rule: sampling still returns a usable objective."""
    cube = box_asset("cube", (0.15, 0.15, 0.15), n_points=300)
    obj = object_data(cube, (0.0, 0.0, TABLE_TOP + 0.15))
    o = _sample(obj, default_config(), n=16)
    np.testing.assert_allclose(np.linalg.norm(o.heading, axis=1), 1.0, atol=1e-5)
    assert np.isfinite(o.midpoint).all()


# -- user objectives ----------------------------------------------------------------------------


def test_make_objective_defaults(bar):
    _, pts, _ = bar
    mask = (pts[:, 0] < 0).astype(np.float32)
    o = make_objective(pts, mask, [0.0, 0.0, -2.0])
    np.testing.assert_allclose(np.asarray(o.heading), [0, 0, -1], atol=1e-7)
    np.testing.assert_allclose(np.asarray(o.midpoint), pts[mask > 0].mean(0), atol=1e-6)
    np.testing.assert_array_equal(np.asarray(o.graspable), mask)
    # Default roll: the narrowest extent of the graspable part across the hand.
    grid = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    h = np.tile([0.0, 0.0, -1.0], (len(grid), 1))
    best = _widths(pts[mask > 0], _frames(h, grid)).min()
    chosen = _widths(pts[mask > 0], _frames(h[:1], np.array([float(o.roll)])))[0]
    assert chosen <= best + 2e-3
    assert best < 0.07  # the bar's short side (6 cm), not its half length


def test_make_objective_keeps_given_values(bar):
    _, pts, _ = bar
    mid = pts[0] + 0.01
    o = make_objective(pts, np.ones(len(pts)), [1.0, 0.0, 0.0], roll=0.4, midpoint=mid)
    assert float(o.roll) == pytest.approx(0.4)
    np.testing.assert_allclose(np.asarray(o.midpoint), mid, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(heading=[0.0, 0.0, 0.0]), "heading"),
        (dict(heading=[np.nan, 0.0, 1.0]), "heading"),
        (dict(heading=[0.0, 0.0, np.inf]), "heading"),
        (dict(heading=[0.0, 1.0]), "heading"),
        (dict(heading=[0.0, 0.0, -1.0], midpoint=[1.0, 0.0, TABLE_TOP]), "cm from the object"),
        (dict(heading=[0.0, 0.0, -1.0], midpoint=[np.nan, 0.0, 0.5]), "midpoint"),
        (dict(heading=[0.0, 0.0, -1.0], roll=np.nan), "rotation"),
        (dict(heading=[0.0, 0.0, -1.0], graspable="empty"), "empty"),
        (dict(heading=[0.0, 0.0, -1.0], graspable="short"), "entries"),
    ],
)
def test_make_objective_rejects_invalid(bar, kwargs, match):
    _, pts, _ = bar
    mask = {"empty": np.zeros(len(pts)), "short": np.ones(3)}.get(
        kwargs.pop("graspable", None), np.ones(len(pts))
    )
    with pytest.raises(ObjectiveError, match=match):
        make_objective(pts, mask, **kwargs)
