"""CPU learning test: Brax PPO on a trivial GraspXL variant must raise the eval reward.

The variant: `TINY_HAND` (a palm box and two one-hinge capsule fingers), a one-piece box,
16 worlds, 12-step episodes, no wrist guidance, and a reward made of the midpoint term only. The
midpoint is the mean of the two fingertips and the target lies 4 cm ahead of the palm, so the
policy has to learn to curl both fingers. ``TINY_HAND`` is also the hand of the resume test
(``--hand test_train_learning:TINY_HAND``).
"""

from __future__ import annotations

import json
import time

import mujoco
import pytest

from graspxl_jax.hands.spec import HandSpec

FINGER_LENGTH = 0.06  # m
FINGER_RADIUS = 0.008  # m


def build_tiny_hand() -> mujoco.MjSpec:
    """Bare 2-finger hand in the canonical frame (+x palm normal, +z fingers).

    Fingers at y = +-2 cm, each one capsule on a hinge about y, curling toward +x.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "tiny"
    spec.compiler.degree = False
    palm = spec.worldbody.add_body(name="palm")
    palm.add_geom(
        name="palm_col",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, 0.03],
        size=[0.01, 0.035, 0.03],
        mass=0.2,
    )
    for name, y in (("thumb", -0.02), ("finger", 0.02)):
        body = palm.add_body(name=name, pos=[0.0, y, 0.06])
        body.add_geom(
            name=f"{name}_col",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0, 0, FINGER_LENGTH],
            size=[FINGER_RADIUS, 0, 0],
            mass=0.03,
        )
        # About +y, so a positive angle moves the tip toward +x (out of the palm).
        body.add_joint(
            name=f"{name}_flex",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 1, 0],
            range=[-0.2, 1.6],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=0.001,
        )
        body.add_site(name=f"{name}_tip", pos=[0, 0, FINGER_LENGTH], size=[0.004, 0, 0])
        act = spec.add_actuator(
            name=f"act_{name}_flex", target=f"{name}_flex", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=2.0, kv=0.1)
        act.ctrlrange = [-0.2, 1.6]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


TINY_HAND = HandSpec(
    name="tiny",
    source="tests/test_train_learning.py",
    licence="MIT",
    build=build_tiny_hand,
    links=("palm", "thumb", "finger"),
    fingertips=("thumb_tip", "finger_tip"),
    midpoint_sites=("thumb_tip", "finger_tip"),
)


pytestmark = [pytest.mark.xdist_group("train"), pytest.mark.slow]

# Eval reward (sum over a 12-step episode) of the untrained policy is about -0.2 (measured:
# zero finger actions -0.19, curling both fingers at full speed -0.09); the trained one,
# -0.141 (2026-12-21, deterministic). The threshold sits halfway: learning, not a given score.
THRESHOLD = -0.165
LEARNING = [
    "total_steps=46080",
    "curriculum.chunk_steps=46080",
    "curriculum.fixed_fraction=1.0",
    "ppo.num_envs=16",
    "ppo.unroll_length=12",
    "ppo.batch_size=16",
    "ppo.num_minibatches=4",
    "ppo.num_updates_per_batch=8",
    "ppo.learning_rate=3e-3",
    "ppo.learning_rate_schedule=None",
    "ppo.discounting=0.95",
    "ppo.reward_scaling=1.0",
    "network.policy_hidden_layer_sizes=(32,32)",
    "network.value_hidden_layer_sizes=(32,32)",
    "env.guidance.wrist=False",
    "env.guidance.fingers=False",
    "env.episode.start_distance=0.04",
    "env.action.finger_std=0.1",
    "env.action.wrist_std=0.0",
    "env.episode.grasp_steps=12",
    "env.episode.hold_steps=0",
]


def test_ppo_learns_to_reach_the_midpoint(tmp_path):
    from helpers import box_asset

    from graspxl_jax.train import apply_overrides, train, train_config

    cfg = apply_overrides(train_config("test_train_learning:TINY_HAND"), LEARNING)
    with cfg.unlocked():
        for key in cfg.reward.fixed:
            cfg.reward.fixed[key] = 0.0
        cfg.reward.fixed.midpoint = -10.0
    start = time.perf_counter()
    manifest = train(cfg, [("box", box_asset())], tmp_path / "run", progress=False)
    wall = time.perf_counter() - start
    m = json.loads(
        (
            tmp_path / "run" / "checkpoints" / manifest["checkpoints"][-1] / "graspxl_manifest.json"
        ).read_text()
    )["metrics"]
    print(f"learning test: eval reward {m['eval/episode_reward']:.4f}, wall {wall:.0f} s")
    assert m["eval/episode_reward"] > THRESHOLD
