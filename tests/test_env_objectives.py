"""Objective sampling (the paper's heuristics) and user objectives: properties, no scene."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import box_asset, object_data

from graspxl_jax import rotations as rot
from graspxl_jax.env import default_config, make_objective, sample_objective
from graspxl_jax.env.objectives import HandExtent, table_clearance, world_points
from graspxl_jax.errors import ObjectiveError

TABLE_TOP = 0.5
N_KEYS = 256
# A 20 cm x 6 cm x 4 cm bar resting on the table: many (heading, roll) pairs are too wide.
BAR = box_asset("bar", (0.10, 0.03, 0.02), n_points=400)
REST = (0.0, 0.0, TABLE_TOP + 0.02)
# A stand-in open hand (hand frame: +x the heading), 1 cm spheres: a rigid 6 cm palm 3 cm
# behind the midpoint, fingers from 3 cm behind to 2 cm ahead of it reaching 12 cm along +z.
_PALM = np.stack(np.meshgrid([-0.03], [-0.03, 0.03], [-0.03, 0.03]), -1).reshape(-1, 3)
_FINGERS = np.stack(np.meshgrid([-0.03, 0.02], [-0.03, 0.03], [0.06, 0.12]), -1).reshape(-1, 3)
_GRID = np.concatenate([_PALM, _FINGERS])
_RIGID = np.arange(len(_GRID)) < len(_PALM)
EXTENT = HandExtent(
    jnp.asarray(_GRID, jnp.float32),
    jnp.full(len(_GRID), 0.01),
    jnp.asarray(_RIGID, jnp.float32),
    jnp.asarray(TABLE_TOP),
)


def _clearance(midpoint, frames, distance, rigid_only=False):
    """NumPy reference of `table_clearance` for each objective: ``(K,)`` m."""
    grid = _GRID[_RIGID] if rigid_only else _GRID
    centre = midpoint - distance * frames[:, :, 0]
    world = centre[:, None] + np.einsum("kij,pj->kpi", frames, grid)
    return (world[..., 2] - 0.01).min(1) - TABLE_TOP


def _check_clear(o, cfg):
    """The open hand clears the table at the start, its palm also at the target."""
    frames = _frames(o.heading, o.roll)
    start = _clearance(o.midpoint, frames, cfg.episode.start_distance)
    target = _clearance(o.midpoint, frames, 0.0, rigid_only=True)
    assert (start > cfg.objective.min_clearance - 1e-6).all(), start.min()
    assert (target > cfg.objective.min_clearance - 1e-6).all(), target.min()


def _widths(points: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Extent of ``points`` ``(P, 3)`` along each frame's y axis ``(K, 3, 3)``: ``(K,)``."""
    proj = points @ frames[:, :, 1].T  # (P, K)
    return proj.max(0) - proj.min(0)


def _frames(heading: np.ndarray, roll: np.ndarray) -> np.ndarray:
    return np.asarray(jax.vmap(rot.heading_roll_frame)(jnp.asarray(heading), jnp.asarray(roll)))


def _sample(obj, cfg, n=N_KEYS, seed=0):
    keys = jax.random.split(jax.random.PRNGKey(seed), n)
    fn = jax.jit(jax.vmap(lambda k, o: sample_objective(k, o, cfg, EXTENT), in_axes=(0, None)))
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
    cfg.objective.candidates = 256  # ~5 % pass both rules: a valid one for (practically) any key
    o = _sample(obj, cfg)
    np.testing.assert_allclose(np.linalg.norm(o.heading, axis=1), 1.0, atol=1e-5)
    assert ((o.roll >= 0) & (o.roll < 2 * np.pi)).all()
    # 12 cm rule across the hand after the roll, and the table is out of the way.
    frames = _frames(o.heading, o.roll)
    widths = _widths(pts, frames)
    assert (widths < cfg.objective.max_width).all(), widths.max()
    _check_clear(o, cfg)
    # Target: a surface point facing the hand, moved 1 cm toward the graspable centroid.
    gap, which = _pre_shift(o.midpoint, pts, np.ones(len(pts)), cfg.objective.toward_centroid)
    assert gap.max() < 1e-5
    assert (np.einsum("kj,kj->k", nrm[which], -o.heading) > 0.2).all()
    dist = np.linalg.norm(o.midpoint[:, None] - pts[None], axis=-1).min(1)
    assert dist.max() < 0.015
    # Headings cover the sphere's lower/side part: not all the same.
    assert np.linalg.norm(o.heading.mean(0)) < 0.9


def test_table_clearance_matches_numpy():
    rng = np.random.default_rng(3)
    h = rng.normal(size=(32, 3))
    frames = _frames(h / np.linalg.norm(h, axis=1, keepdims=True), rng.uniform(0, 6, 32))
    mid = rng.uniform(-0.1, 0.1, (32, 3)) + [0, 0, TABLE_TOP]
    for distance, rigid in ((0.0, True), (0.3, False), (0.1, True)):
        fn = jax.vmap(lambda m, f, d=distance, r=rigid: table_clearance(EXTENT, m, f, d, r))
        np.testing.assert_allclose(
            fn(mid, frames), _clearance(mid, frames, distance, rigid), atol=1e-6
        )


def test_flat_objects_get_objectives_that_keep_the_palm_above_the_table():
    """A 1 cm plate on the table: the palm fits only from above. Uniform candidates mostly put
    it into the table; the sampled objectives never do, at the target nor at the start (where
    the whole hand clears it)."""
    plate = box_asset("plate", (0.05, 0.02, 0.005), n_points=400)  # fits any roll
    obj = object_data(plate, (0.0, 0.0, TABLE_TOP + 0.005))
    cfg = default_config()
    cfg.objective.candidates = 256  # under 10 % of the sphere fits this palm
    o = _sample(obj, cfg, n=64)
    _check_clear(o, cfg)
    assert (o.heading[:, 2] < -0.5).all()  # from above
    rng = np.random.default_rng(0)
    h = rng.normal(size=(512, 3))
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    frames = _frames(h, rng.uniform(0, 6, 512))
    raw = _clearance(np.tile(REST, (512, 1)), frames, 0.0, rigid_only=True)
    assert (raw < cfg.objective.min_clearance).mean() > 0.5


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
