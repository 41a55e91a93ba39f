"""`hand_extent` (the open hand as spheres) against native MuJoCo: at poses placed into and
above the table, `table_clearance` is the depth of the hand's deepest table contact."""

import jax.numpy as jnp
import numpy as np
import pytest

from graspxl_jax import rotations as rot
from graspxl_jax.bench.clearance import table_penetration
from graspxl_jax.env.objectives import Objective, table_clearance
from graspxl_jax.env.poses import hand_extent
from graspxl_jax.env.worlds import world_scene
from graspxl_jax.hands import resolve_hand
from graspxl_jax.scene.build import SceneConfig


@pytest.fixture(scope="module")
def mano_scene():
    hand = resolve_hand("mano")
    return world_scene(hand, SceneConfig(n_pieces=1))


def test_table_clearance_is_the_open_hands_table_penetration(mano_scene):
    scene = mano_scene
    extent = hand_extent(scene)
    assert extent.points.shape[0] == extent.radii.shape[0] == extent.rigid.shape[0]
    assert 0 < float(extent.rigid.sum()) < extent.rigid.shape[0]  # the palm, not the fingers
    rng = np.random.default_rng(0)
    top = scene.config.table_top
    checked = {True: 0, False: 0}
    for _ in range(40):
        h = rng.normal(size=3)
        goal = Objective(
            jnp.asarray(h / np.linalg.norm(h), jnp.float32),
            jnp.asarray(rng.uniform(0, 2 * np.pi), jnp.float32),
            jnp.asarray([0.0, 0.0, top + rng.uniform(-0.02, 0.08)], jnp.float32),
            None,
        )
        frame = rot.heading_roll_frame(goal.heading, goal.roll)
        for rigid in (False, True):
            clear = float(table_clearance(extent, goal.midpoint, frame, 0.0, rigid))
            depth = table_penetration(scene, goal, 0.0)[int(rigid)]
            if clear < -2e-3:
                np.testing.assert_allclose(depth, clear, atol=1e-3)
                checked[rigid] += 1
            elif clear > 2e-3:
                assert depth == 0.0, (clear, depth)
    assert min(checked.values()) >= 5, checked  # both kinds of penetration were compared
