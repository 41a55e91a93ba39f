"""The wrist control scheme (tiny hand, CPU): a constant residual action offsets the wrist's PD
target by ``action x action_std_wrist`` on top of the guidance, once per step; it never
accumulates into a velocity command that outruns the guidance."""

import jax
import jax.numpy as jnp
import numpy as np
from helpers import box_asset

from graspxl_jax.env import default_config, make_batched_env
from graspxl_jax.scene.build import SceneConfig, build_scene
from graspxl_jax.train.run import resolve_hand

STEPS = 150


def test_a_constant_wrist_action_offsets_where_the_midpoint_settles():
    """Two worlds with one objective whose target is 10 cm back from the object along the
    heading (the hand meets nothing): zero actions settle on the target, a full backward
    action on the slides settles 5 mm short of it."""
    cfg = default_config("fixed")
    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = build_scene(hand, hand.build(), SceneConfig(n_pieces=1))
    env = make_batched_env(scene, [box_asset()], 2, cfg)
    key = jax.random.split(jax.random.PRNGKey(0), 2)[1]
    keys = jnp.stack([key, key])
    objective = jax.jit(env.reset)(keys).info["objective"]
    heading = objective.heading[0]
    free_air = objective._replace(midpoint=objective.midpoint - 0.1 * objective.heading)
    state = jax.jit(env.reset_to)(keys, free_air)
    slides = np.asarray(scene.index.wrist_actuator_ids[:3])
    actions = jnp.zeros((2, env.action_size)).at[1, slides].set(-heading)

    def body(s, _):
        s = env.step(s, actions)
        return s, s.metrics["midpoint_error_cm"]

    _, err = jax.jit(lambda s: jax.lax.scan(body, s, None, length=STEPS))(state)
    err = np.asarray(err)  # (STEPS, 2)
    assert (err[0] > 25.0).all()  # 30 cm back along the heading at the start
    assert err[-1, 0] < 0.3
    assert abs(err[-1, 1] - 100 * cfg.action_std_wrist) < 0.15, err[-5:]
    assert np.ptp(err[-20:], axis=0).max() < 0.05  # settled, not drifting
