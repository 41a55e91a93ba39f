"""CPU learning test: Brax PPO on a trivial GraspXL variant must beat both trivial policies.

The variant: `TINY_HAND` (a palm box and two one-hinge capsule fingers), a one-piece box held
still (phase `fixed`), 16 worlds, 24-step episodes, no wrist guidance, no finger guidance, and
a reward made of the midpoint term only (-10 |midpoint - target|^2 per step). The midpoint is
the mean of the two fingertips and the target lies 4 cm ahead of it, along the palm normal: the
fingers must curl about 0.6 rad, where the midpoint comes within ~1.3 cm of it, and stop there.
A finger action moves its PD target by up to 0.3 rad a step (``action.finger_std``; the
residual accumulates), so curling on at full speed overshoots within a few steps and ends the
episode 6 cm off; not curling stays 4 cm off. Measured on the test's own objectives (episode
reward, the mean of 16 worlds): zero actions -0.40, full-speed curl -0.49, the best constant
curl (0.15 of full speed) -0.19, the trained policy -0.12 (Brax's eval, on its own
objectives: -0.14 to -0.15 at seeds 0, 1, 2). The test asserts that it beats both trivial
policies by 0.1 (its measured lead: 0.28).

Time budget (`make test-slow`): about a minute on 2 CPU cores (92 160 env steps of training,
20-40 s; the scoring's compiles ~15 s). ``TINY_HAND`` is also the hand of the resume and
determinism tests (``--hand test_train_learning:TINY_HAND``).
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

EPISODE = 24  # control steps
MARGIN = 0.1  # the trained policy's lead over the better trivial policy (measured: 0.25)
LEARNING = [
    "total_steps=92160",
    "curriculum.chunk_steps=92160",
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
    "env.action.finger_std=0.3",
    "env.action.wrist_std=0.0",
    f"env.episode.grasp_steps={EPISODE}",
    "env.episode.hold_steps=0",
]


def learning_config():
    """The task's training config: `LEARNING`, and the midpoint term its only reward."""
    from graspxl_jax.config import apply_overrides, train_config

    cfg = apply_overrides(train_config("test_train_learning:TINY_HAND"), LEARNING)
    with cfg.unlocked():
        for key in cfg.reward.fixed:
            cfg.reward.fixed[key] = 0.0
        cfg.reward.fixed.midpoint = -10.0
    return cfg


def episode_rewards(cfg, box, policy, key):
    """Mean episode reward of 16 worlds (the same objectives for every controller) of the zero
    action, the full-speed curl and ``policy`` (`graspxl_jax.control.policy.Policy`)."""
    import jax
    import jax.numpy as jnp

    from graspxl_jax.config import env_config
    from graspxl_jax.control.policy import policy_controller
    from graspxl_jax.env import build_worlds, world_scene
    from graspxl_jax.hands import resolve_hand
    from graspxl_jax.scene.build import SceneConfig

    hand = resolve_hand(cfg.hand)
    scene = world_scene(hand, SceneConfig(n_pieces=1))
    env = build_worlds(
        scene.hand, [box], cfg.ppo.num_envs, env_config(cfg, "fixed"), scene=scene, backend="native"
    )
    n, fingers = env.n_worlds, list(scene.index.finger_actuator_ids)

    def episode(act):
        def body(carry, _):
            s, total, alive = carry
            s = env.step(s, act(s))
            return (s, total + alive * s.reward, alive * (1.0 - s.done)), None

        start = (env.reset(jax.random.split(key, n)), jnp.zeros(n), jnp.ones(n))
        (_, total, _), _ = jax.lax.scan(body, start, None, length=EPISODE)
        return total.mean()

    constant = jax.jit(lambda a: episode(lambda s: jnp.broadcast_to(a, (n, env.action_size))))
    curl = jnp.zeros(env.action_size).at[jnp.asarray(fingers)].set(1.0)
    return dict(
        zero=float(constant(jnp.zeros(env.action_size))),
        curl=float(constant(curl)),
        trained=float(jax.jit(lambda: episode(policy_controller(policy)))()),
    )


def test_ppo_beats_not_curling_and_curling_at_full_speed(tmp_path):
    import jax
    from helpers import box_asset

    from graspxl_jax.control.policy import load_policy
    from graspxl_jax.train import train

    cfg = learning_config()
    box = box_asset()
    start = time.perf_counter()
    manifest = train(cfg, [("box", box)], tmp_path / "run", progress=False)
    wall = time.perf_counter() - start
    brax = json.loads(
        (
            tmp_path / "run" / "checkpoints" / manifest["checkpoints"][-1] / "graspxl_manifest.json"
        ).read_text()
    )["metrics"]["eval/episode_reward"]
    score = episode_rewards(cfg, box, load_policy(tmp_path / "run"), jax.random.PRNGKey(1))
    print(f"learning test: {score}, Brax's eval {brax:.4f}, training wall {wall:.0f} s")
    assert score["trained"] > max(score["zero"], score["curl"]) + MARGIN, score
