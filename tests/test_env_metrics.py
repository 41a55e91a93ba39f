"""The evaluation's metric columns and the displacement termination on a real env step.

``heading_error_rad``, ``rotation_error_rad`` and ``contact_ratio`` (the columns of
`graspxl_jax.evaluate.metrics`, which reduce the env's ``state.metrics``) are recomputed here
from the env state with C MuJoCo (``mj_forward``) and NumPy, and ``done`` is checked where the
object lies just past and just short of ``episode.displacement_limit``.

One native step of the tiny hand in phase ``free``, with one physics substep per control step:
the step's poses and contacts are then those of the state it starts from (the readout comes
from the last substep's forward pass, before its integration; `graspxl_jax.physics.readout`),
which the test sets exactly. Three worlds, the same box:

- world 0: the box against the palm and both fingers, graspable below 5 cm in the palm frame
  (the palm touches both parts, the fingers the non-graspable one: a ratio of 1/4, 3/4 with
  the labels swapped); the objective turned away from the hand (heading 0.40 rad off, roll
  -0.28 rad: the sign that ``|.|`` drops);
- world 1: the box 1 cm past the displacement limit (straight up from its rest position);
- world 2: the box 1 cm short of it.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from helpers import box_asset, rodrigues

from graspxl_jax import rotations as rot
from graspxl_jax.env import build_worlds, default_config, static_maps, world_scene
from graspxl_jax.evaluate import metrics as eval_metrics
from graspxl_jax.hands import resolve_hand
from graspxl_jax.scene.build import SceneConfig

pytestmark = pytest.mark.xdist_group("env-metrics")

HALF = np.array([0.03, 0.03, 0.05])  # the box's half extents (m)
# The tiny hand (palm frame, x the palm normal): the palm box x in [-1, 1] cm, z in [0, 6] cm;
# the finger capsules on x = 0, z in [6, 12] cm, of radius:
FINGER_RADIUS = 0.008
GRASPABLE_BELOW = 0.05  # m, palm frame
DEPTH = 0.002  # how far the box is pushed into the palm and the fingers
TURN = np.array([0.25, -0.35, 0.2])  # the objective's frame against the hand's (rotation vector)


@functools.cache
def metric_step() -> dict:
    """The env step of the three worlds (module docstring), as NumPy arrays: ``qpos`` (the
    state the step starts from, float32 values), ``objective`` (world 0's), ``graspable``
    (its mask), ``metrics`` and ``done`` of the step, the batch and the scene."""
    hand = resolve_hand("test_train_learning:TINY_HAND")
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    cfg = default_config("free")
    cfg.episode.start_distance = 0.0
    cfg.episode.ctrl_dt = float(scene.mj_model.opt.timestep)  # one substep per control step
    box = box_asset(half=tuple(HALF))
    env = build_worlds(scene.hand, [box], 3, cfg, scene=scene, backend="native", threads=1)
    genv, idx = env.unwrapped, scene.index
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), 3))

    # The hand where reset put it; the palm frame from C MuJoCo.
    m = env._batch.mj_models[0]
    qpos = np.asarray(state.pipeline_state.qpos, np.float64)
    d = mujoco.MjData(m)
    d.qpos[:] = qpos[0]
    mujoco.mj_forward(m, d)
    palm = idx.link_body_ids[0]
    palm_pos, palm_mat = d.xpos[palm].copy(), d.xmat[palm].reshape(3, 3).copy()

    # World 0: the box's axes along the palm's, its -x face DEPTH into the fingers (and more
    # into the palm, which stands 2 mm in front of them).
    o = idx.object_qpos_adr
    centre = np.array([FINGER_RADIUS - DEPTH + HALF[0], 0.0, 0.08])  # palm frame: z 3 .. 13 cm
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, palm_mat.ravel())
    qpos[0, o : o + 3] = palm_pos + palm_mat @ centre
    qpos[0, o + 3 : o + 7] = quat
    # Worlds 1, 2: straight up from rest, 1 cm past / short of the displacement limit.
    limit = cfg.episode.displacement_limit
    rest = np.asarray(env.objects.rest_pos, np.float64)
    for w, dz in ((1, limit + 0.01), (2, limit - 0.01)):
        qpos[w, o : o + 3] = rest[w] + [0.0, 0.0, dz]
    qpos = qpos.astype(np.float32)
    ctrl = state.pipeline_state.ctrl
    data = jax.jit(jax.vmap(genv.physics.init))(state.info["object_index"], jnp.asarray(qpos), ctrl)

    # World 0's objective: its frame turned by TURN from the palm's; graspable: the box's points
    # below 5 cm in the palm frame (the object's frame is the palm's), by the palm only.
    pts = np.asarray(box.points, np.float64)
    graspable = (pts[:, 2] + centre[2] < GRASPABLE_BELOW).astype(np.float32)
    goal = palm_mat @ rodrigues(TURN)
    objective = state.info["objective"]
    objective = objective._replace(
        heading=objective.heading.at[0].set(jnp.asarray(goal[:, 0], jnp.float32)),
        roll=objective.roll.at[0].set(rot.roll_about(jnp.asarray(goal[:, 0]), goal[:, 1])),
        graspable=objective.graspable.at[0].set(jnp.asarray(graspable)),
    )
    start = state.replace(pipeline_state=data, info=dict(state.info, objective=objective))
    step = jax.jit(env.step)(start, jnp.zeros((3, env.action_size)))
    return dict(
        qpos=qpos.astype(np.float64),
        objective=jax.tree.map(lambda x: np.asarray(x[0], np.float64), objective),
        graspable=graspable > 0,
        points=pts,
        metrics=jax.tree.map(np.asarray, step.metrics),
        done=np.asarray(step.done),
        env=env,
        scene=scene,
    )


@pytest.fixture(scope="module")
def run():
    return metric_step()


def _reference(run) -> dict:
    """World 0's columns from C MuJoCo at the step's starting state, by NumPy."""
    env, scene = run["env"], run["scene"]
    idx = scene.index
    m = env._batch.mj_models[0]
    d = mujoco.MjData(m)
    d.qpos[:] = run["qpos"][0]
    mujoco.mj_forward(m, d)
    goal = run["objective"]
    g = goal.heading / np.linalg.norm(goal.heading)

    # The hand frame: the palm's axes (x the palm normal). Heading: the angle between normals.
    frame = d.xmat[static_maps(m, idx).wrist_body].reshape(3, 3)
    heading = np.arccos(np.clip(frame[:, 0] @ g, -1.0, 1.0))
    # Roll: the signed angle about the objective's heading from the objective's y axis to the
    # hand's y axis projected onto the plane normal to that heading.
    y_goal = np.asarray(rot.heading_roll_frame(jnp.asarray(g), jnp.asarray(goal.roll)))[:, 1]
    y = frame[:, 1] - (frame[:, 1] @ g) * g
    y /= np.linalg.norm(y)
    roll = np.arctan2(np.cross(y_goal, y) @ g, y_goal @ y)

    # Contacts: every hand-object contact, labelled by its nearest object point; per link, a
    # graspable and a non-graspable flag; the ratio of graspable flags.
    ob = idx.object_body_id
    pts = run["points"] @ d.xmat[ob].reshape(3, 3).T + d.xpos[ob]
    links = {int(b): i for i, b in enumerate(idx.link_body_ids)}
    obj_geoms = set(int(gid) for gid in idx.piece_geom_ids)
    flags = np.zeros((2, len(links)))
    for c in d.contact[: d.ncon]:
        g1, g2 = (int(x) for x in c.geom)
        if g2 in obj_geoms:
            g1, g2 = g2, g1
        if g1 not in obj_geoms or int(m.geom_bodyid[g2]) not in links:
            continue
        near = np.linalg.norm(pts - c.pos, axis=1).argmin()
        flags[0 if run["graspable"][near] else 1, links[int(m.geom_bodyid[g2])]] = 1.0
    return dict(
        heading_error_rad=heading,
        rotation_error_rad=abs(roll),
        contact_ratio=flags[0].sum() / flags.sum(),
        flags=flags,
        roll=roll,
    )


def test_the_metric_columns_match_c_mujoco_at_an_env_step(run):
    ref = _reference(run)
    # Not vacuous: both errors well away from 0, the signed roll error negative (|.| matters),
    # contacts of both labels, the ratio away from 1/2 (where swapped labels would agree).
    assert ref["heading_error_rad"] > 0.3 and ref["roll"] < -0.2, ref
    assert ref["flags"].sum(1).min() >= 1 and 0 < ref["contact_ratio"] != 0.5, ref
    step = {k: v[None] for k, v in run["metrics"].items()}  # one recorded step (T=1, N=3)
    final = eval_metrics.final_metrics(step)
    for key in ("heading_error_rad", "rotation_error_rad", "contact_ratio"):
        np.testing.assert_allclose(run["metrics"][key][0], ref[key], atol=2e-5, err_msg=key)
        np.testing.assert_allclose(final[key][0], ref[key], atol=2e-5, err_msg=key)


def test_the_episode_ends_when_the_object_is_displaced_past_the_limit(run):
    """Phase free: done where the object is more than ``displacement_limit`` from its rest
    position (world 1), not 1 cm short of it (world 2) nor in the hand (world 0)."""
    np.testing.assert_array_equal(run["done"], [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(run["metrics"]["unstable"], 0.0)  # not a blow-up's done
