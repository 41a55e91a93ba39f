"""The run config: one `ml_collections.ConfigDict` per hand, what every command addresses.

Sections: ``version`` (the layout's, `VERSION`; not a setting), ``hand``, ``seed``,
``total_steps``, ``log_every_steps``, ``ppo`` (keyword arguments of
``brax.training.agents.ppo.train``), ``network`` (the policy and value MLPs), ``curriculum``
(how the total steps split into phases and chunks), ``env`` (the env's settings,
`graspxl_jax.env.default_config` less ``phase`` and the reward weights), ``reward`` (the
weights per phase, ``reward.fixed`` and ``reward.free``) and ``scene`` (the physics of the
scene: `SceneConfig` less ``n_pieces``, which the objects give).

A run stores it whole (``manifest.json``, ``identity.config``); `graspxl_jax.config.stored`
reads it back; `env_config` and `scene_config` derive what the env and the scene take.
"""

from __future__ import annotations

import dataclasses

from ml_collections import config_dict

from graspxl_jax.env.config import PHASES, REWARD_SCALES, default_config
from graspxl_jax.scene.build import SceneConfig

VERSION = 3
"""The run config's layout version, stored with every config (``version``); a stored config
of an older one is brought up to it by `graspxl_jax.config.stored.MIGRATIONS`."""

TRAINING_SECTIONS = (
    "hand",
    "seed",
    "total_steps",
    "log_every_steps",
    "curriculum",
    "ppo",
    "network",
)
"""Top-level keys only a training run uses: a command that does not train refuses them."""

NULLABLE = {
    "network.policy_init_std": float,
    "scene.iterations": int,
    "scene.object_friction": float,
}
"""Keys that may hold None, with the type of their other values (a ConfigDict field that
starts as None takes any type, so the overrides check these)."""

# Per-hand deviations from the common settings (dotted keys). Hands whose collision geometry
# is mostly meshes step slower in MJX, so they get fewer parallel worlds per GPU. Shadow's
# finger actuators at twice Menagerie's kp and force limits: issue 46's A/B on the validation
# split, PD 50.9 -> 59.3 %, guidance 53.2 -> 58.8 %, its shipped policy 69.9 -> 74.5 % (MANO's
# lost 3 to 8 points at 2; docs/physics_ab.md). LEAP's geoms at MuJoCo's default solref and
# solimp instead of Menagerie's stiff 0.0001 / 0.999: on the validation split its guidance
# alone keeps its native success (29.9 against 30.3 %) and MJX comes within 0.5 points of it
# (against 6.7), and its policy trained so, `leap-solref`, within 4.4 (against 11.3 on the
# same H100; docs/evaluation.md, "Where the gap comes from"). Allegro's finger boxes as
# capsules (MJX clips box faces: its policy trained with them, `allegro-capsgain`, is 0.7
# points from native on MJX where `allegro-grid3`'s boxes are 5.6) and its finger actuators
# at twice their kp and force limits (its guidance alone 43.8 -> 47.9 % on validation). A
# run stored before keeps the physics it trained with: a LEAP one its stiff contacts (every
# version-2 config stores both keys), an Allegro one stored before version 3 its boxes
# (`V2_SCENE_VALUES`) and its stored gain.
HAND_OVERRIDES: dict[str, dict[str, object]] = {
    "faive": {"ppo.num_envs": 2048},
    "shadow": {"scene.finger_gain": 2.0},
    "allegro": {"scene.hand_box_capsules": True, "scene.finger_gain": 2.0},
    "leap": {
        "scene.hand_solref": (0.02, 1.0),
        "scene.hand_solimp": (0.9, 0.95, 0.001, 0.5, 2.0),
    },
}

# A grasp-plan run (`graspxl_jax.env.plan_env`): one step is one whole episode, so the steps
# count episodes; phase `free` only (an object held still cannot be lifted); one step per
# rollout, 512 episodes per update in 4 minibatches; the reward is about 1 per episode.
PLAN_OVERRIDES: dict[str, object] = {
    "env.plan.enabled": True,
    "total_steps": 200_000,
    "curriculum.fixed_fraction": 0.0,
    "curriculum.chunk_steps": 10_240,
    "ppo.num_envs": 512,
    "ppo.unroll_length": 1,
    "ppo.batch_size": 128,
    "ppo.num_minibatches": 4,
    "ppo.reward_scaling": 1.0,
}

# A closed-loop run (`graspxl_jax.env.plan_env.ResidualEnv`: a per-step residual on top of a
# frozen grasp-plan policy), at CPU sizes (docs/training.md, "Training on the CPU"): phase
# `free` only (the plan policy's episodes), the residual's exploration started small (its
# mean starts at zero: the untrained closed loop is the plan policy), and the lift rewarded
# per step (`lift`, the object's rise as a share of the success lift).
CLOSED_LOOP_OVERRIDES: dict[str, object] = {
    "total_steps": 20_000_000,
    "curriculum.fixed_fraction": 0.0,
    "curriculum.chunk_steps": 2_000_000,
    "ppo.num_envs": 512,
    "network.policy_init_std": 0.3,
    "reward.free.lift": 1.0,
}

# What a closed-loop run takes from its plan policy's run: the env (phase `free` settings,
# the plan's among them) and the physics.
CLOSED_LOOP_SHARED = ("env", "scene")


def closed_loop_config(plan_config: config_dict.ConfigDict, path: str) -> config_dict.ConfigDict:
    """The run config of a closed-loop run on the grasp-plan policy at ``path``, whose run
    config is ``plan_config``: its hand's per-step config with the plan run's env and scene
    (`CLOSED_LOOP_SHARED`), then `CLOSED_LOOP_OVERRIDES`."""
    cfg = train_config(plan_config.hand)
    with cfg.unlocked():
        for key in CLOSED_LOOP_SHARED:
            cfg[key] = config_dict.ConfigDict(plan_config[key].to_dict())
    cfg.closed_loop.plan_policy = str(path)
    cfg.update_from_flattened_dict(CLOSED_LOOP_OVERRIDES)
    return cfg


def train_config(hand: str, plan: bool = False) -> config_dict.ConfigDict:
    """The run config of ``hand``: the paper's PPO (sized for thousands of envs), the env's
    and the scene's defaults, locked.

    Args:
      hand: a registered hand name, or ``module:ATTR`` naming a `HandSpec`.
      plan: a grasp-plan run instead (`PLAN_OVERRIDES`: one episode per step).
    """
    cfg = config_dict.ConfigDict()
    cfg.version = VERSION
    cfg.hand = hand
    cfg.seed = 0
    cfg.total_steps = 200_000_000  # control steps over both phases
    cfg.log_every_steps = 0  # > 0: training-episode metrics mid-chunk (blocks the jit cache)

    cfg.curriculum = config_dict.ConfigDict()
    cfg.curriculum.fixed_fraction = 0.8  # the original: ~20k phase-1 and ~5k phase-2 iterations
    cfg.curriculum.chunk_steps = 20_000_000  # one `ppo.train` call and one checkpoint each
    # Brax's eval (num_envs worlds x one episode) after every K-th chunk and each phase's last;
    # other chunks log training losses only. Not part of a run's identity: resume with another.
    cfg.curriculum.eval_every = 1

    p = cfg.ppo = config_dict.ConfigDict()
    p.num_envs = 4096
    # 4096 x 8 = 32k env steps per update, 8 minibatches of 512 x 8 = 4k transitions (the
    # original's 17.4k and ~4.4k), 4 passes. Brax's KL-adaptive rate moves the policy about
    # `desired_kl` per update whatever its size, so the updates' count is what learns: 131k
    # steps per update (the first two runs) made 186 updates in 24 M steps (docs/training.md).
    p.unroll_length = 8
    p.batch_size = 512
    p.num_minibatches = 8
    p.num_updates_per_batch = 4
    p.discounting = 0.996
    p.gae_lambda = 0.95
    p.clipping_epsilon = 0.2
    p.learning_rate = 5e-4
    p.learning_rate_schedule = "ADAPTIVE_KL"
    p.desired_kl = 0.01
    p.entropy_cost = 0.0
    p.max_grad_norm = 0.5
    p.vf_loss_coefficient = 0.5
    p.normalize_observations = True
    p.reward_scaling = 0.1
    p.action_repeat = 1
    p.deterministic_eval = True

    cfg.network = config_dict.ConfigDict()
    cfg.network.policy_hidden_layer_sizes = (128, 128)
    cfg.network.value_hidden_layer_sizes = (128, 128)
    cfg.network.activation = "tanh"  # a name in brax.training.networks.ACTIVATION
    # Normalised observations clipped to +-obs_clip (0: off), as the original's normaliser does
    # (10): features constant in phase `fixed` (object velocity, lift progress) have a tiny
    # running std, which would blow up their first nonzero values in phase `free`.
    cfg.network.obs_clip = 10.0
    # The policy's output layer starts at this times Brax's init: near 0 the first policy acts
    # ~0 (the env's wrist and finger guidance: the PD baseline's grasp) with std softplus(0),
    # instead of random state-dependent means of ~0.6 that, accumulated by the finger residual,
    # would undo the closing (1.0: Brax's init, the runs before the ninth session).
    cfg.network.policy_output_scale = 0.01
    # The policy's action std (pre-tanh) at the start; None: softplus(0) ~ 0.69.
    cfg.network.policy_init_std = None

    env = default_config("fixed").to_dict()
    del env["phase"], env["reward"]["scales"]
    env["episode"]["lift_steps"] = 50  # phase `free` trains the lift it is evaluated on
    cfg.env = config_dict.ConfigDict(env)
    cfg.reward = config_dict.ConfigDict({ph: dict(REWARD_SCALES[ph]) for ph in PHASES})
    # Stored with the run, so evaluation and rollouts of its policy restore the physics it
    # trained in (`scene_config`).
    cfg.scene = config_dict.ConfigDict(scene_settings(SceneConfig()))
    # Each training object also at these sizes (factors on its source size), each size a
    # prepared and cached object of its own: a size changes the collision pieces, so it cannot
    # be a per-episode factor (`graspxl_jax.train.load_objects`). (1.0,): the objects as given.
    cfg.objects = config_dict.ConfigDict()
    cfg.objects.scale_variants = (1.0,)
    # Objects built per chunk (0: all of them). Each object is a compiled model in every world
    # batch (LEAP's ~100 MB), so a 2 047-object split cannot be built at once: a run with more
    # objects than this takes another window of a shuffle of them in each chunk
    # (`graspxl_jax.train.config.chunk_assignment`). 0 keeps every run made before it as it was.
    cfg.objects.per_chunk = 0
    # The closed loop (`graspxl_jax.env.plan_env.ResidualEnv`): a per-step residual policy
    # trained on top of a frozen grasp-plan policy, this checkpoint (a path; "": none). Its
    # run needs the plan policy's env.plan settings; each checkpoint holds a copy of it.
    cfg.closed_loop = config_dict.ConfigDict()
    cfg.closed_loop.plan_policy = ""
    # The control step from which the residual acts (`plan_env.residual_gate`; zero before it):
    # 0, from the first (every closed loop before it).
    cfg.closed_loop.residual_from = 0

    name = hand.rsplit(":", 1)[-1].lower()
    cfg.update_from_flattened_dict(HAND_OVERRIDES.get(name, {}))
    if plan:
        cfg.update_from_flattened_dict(PLAN_OVERRIDES)
    cfg.lock()
    return cfg


def scene_settings(scene: SceneConfig) -> dict:
    """The fields of ``scene`` a run stores: all but ``n_pieces`` (the objects' piece count)."""
    out = dataclasses.asdict(scene)
    del out["n_pieces"]
    return out


def scene_config(cfg: config_dict.ConfigDict, n_pieces: int = SceneConfig.n_pieces) -> SceneConfig:
    """The `SceneConfig` of ``cfg.scene``, with ``n_pieces`` P piece slots.

    Raises:
      SceneError: a setting `SceneConfig` rejects (e.g. an unknown cone).
    """
    return SceneConfig(n_pieces=n_pieces, **cfg.scene.to_dict())


def env_config(cfg: config_dict.ConfigDict, phase: str) -> config_dict.ConfigDict:
    """The env's locked config for ``phase``: ``cfg.env`` with that phase's reward weights
    (`graspxl_jax.env.default_config` of the phase, updated in place, no dict round trip)."""
    out = default_config(phase)
    out.update(cfg.env)
    out.reward.scales.update(cfg.reward[phase])
    return out
