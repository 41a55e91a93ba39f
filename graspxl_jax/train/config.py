"""Training settings: one `ml_collections.ConfigDict` per hand, with dotted overrides.

Sections: ``ppo`` (keyword arguments of ``brax.training.agents.ppo.train``), ``network`` (the
policy and value MLPs), ``curriculum`` (how the total steps split into phases and chunks),
``env`` (the env's settings, less phase and weights), ``reward`` (weights per phase), ``scene``
(the physics of the scene: `SceneConfig` less ``n_pieces``, which the objects give).
"""

from __future__ import annotations

import ast
import dataclasses
import math
from collections.abc import Iterable

from ml_collections import config_dict

from graspxl_jax.env.config import (
    PHASES,
    REWARD_SCALES,
    default_config,
    migrate,
    renamed_key,
    set_phase,
)
from graspxl_jax.errors import CheckpointError, GraspXLError
from graspxl_jax.scene.build import SceneConfig

# Per-hand deviations from the common settings (dotted keys). Hands whose collision geometry
# is mostly meshes step slower in MJX, so they get fewer parallel worlds per GPU.
HAND_OVERRIDES: dict[str, dict[str, object]] = {
    "faive": {"ppo.num_envs": 2048},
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


def train_config(hand: str, plan: bool = False) -> config_dict.ConfigDict:
    """The training settings of ``hand`` (the paper's PPO, sized for thousands of envs).

    Args:
      hand: a registered hand name, or ``module:ATTR`` naming a `HandSpec`.
      plan: a grasp-plan run instead (`PLAN_OVERRIDES`: one episode per step).
    """
    cfg = config_dict.ConfigDict()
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
    # trained in (`scene_config`); a run made before this section: the defaults.
    cfg.scene = config_dict.ConfigDict(scene_settings(SceneConfig()))

    name = hand.rsplit(":", 1)[-1].lower()
    apply_overrides(cfg, [f"{k}={v!r}" for k, v in HAND_OVERRIDES.get(name, {}).items()])
    if plan:
        apply_overrides(cfg, [f"{k}={v!r}" for k, v in PLAN_OVERRIDES.items()])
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


def _parse_value(text: str):
    """A Python literal (``3e-4``, ``(64, 64)``, ``True``, ``'x'``) or else the raw string."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        lowered = text.strip().lower()
        return {"true": True, "false": False, "none": None}.get(lowered, text)


def apply_overrides(cfg: config_dict.ConfigDict, items: Iterable[str]) -> config_dict.ConfigDict:
    """Apply ``key.sub=value`` overrides in place (type-checked by the ConfigDict).

    Raises:
      GraspXLError: a malformed item, an unknown key (naming the grouped key where it is one
        of the env config's flat layout, `graspxl_jax.env.config.FLAT_KEYS`), or a value of
        the wrong type.
    """
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise GraspXLError(f"override {item!r} is not of the form key=value")
        key = key.strip()
        *parents, leaf = key.split(".")
        node = cfg
        try:
            for part in parents:
                node = node[part]
            if leaf not in node:
                raise KeyError(leaf)
            value = _parse_value(text)
            if isinstance(value, list):
                value = tuple(value)
            if isinstance(node[leaf], config_dict.ConfigDict) and not isinstance(value, dict):
                raise TypeError(f"{key!r} is a group of settings, not one")
            node[leaf] = value
        except KeyError:
            hint = _renamed_hint(cfg, key)
            raise GraspXLError(f"override {item!r}: unknown key {key!r}{hint}") from None
        except TypeError as e:
            raise GraspXLError(f"override {item!r}: {e}{_renamed_hint(cfg, key)}") from None
    return cfg


def _renamed_hint(cfg: config_dict.ConfigDict, key: str) -> str:
    """Where the env config's flat-layout ``key`` lives now, as the end of an error message
    (a training config's bare env key gets its ``env.`` prefix); empty for other keys."""
    new = renamed_key(key if "env" not in cfg or key.startswith("env.") else f"env.{key}")
    return f"; the env settings are grouped now: use {new!r}" if new else ""


def env_config(cfg: config_dict.ConfigDict, phase: str) -> config_dict.ConfigDict:
    """The env's locked config for ``phase``: ``cfg.env`` with that phase's reward weights."""
    base = default_config("fixed")
    with base.unlocked():
        base.update(cfg.env.to_dict())
    out = set_phase(base, phase)
    with out.unlocked():
        out.reward.scales = config_dict.ConfigDict(cfg.reward[phase].to_dict())
    out.lock()
    return out


@dataclasses.dataclass(frozen=True)
class Chunk:
    """One ``ppo.train`` call of the curriculum.

    Attributes:
      index: position in the run (0-based).
      phase: env phase (``fixed`` or ``free``).
      start: control steps done before it.
      steps: control steps it trains.
      first_of_phase: the first chunk of its phase (restores from the previous phase).
    """

    index: int
    phase: str
    start: int
    steps: int
    first_of_phase: bool

    @property
    def end(self) -> int:
        return self.start + self.steps


def steps_per_update(cfg: config_dict.ConfigDict) -> int:
    """Control steps per PPO training step (Brax rounds ``num_timesteps`` up to a multiple)."""
    p = cfg.ppo
    return p.batch_size * p.unroll_length * p.num_minibatches * p.action_repeat


def plan_chunks(cfg: config_dict.ConfigDict) -> list[Chunk]:
    """Split ``cfg.total_steps`` into chunks: phase `fixed` first, then phase `free`.

    ``chunk_steps`` is rounded up to a multiple of `steps_per_update` and the total up to a
    whole number of chunks (both recorded in the manifest); ``fixed_fraction`` of the chunks
    (rounded, at least one of each phase when there are two or more) go to phase `fixed`.

    Raises:
      GraspXLError: inconsistent PPO sizes or a non-positive step count.
    """
    p = cfg.ppo
    if (p.batch_size * p.num_minibatches) % p.num_envs:
        raise GraspXLError(
            f"ppo.batch_size * ppo.num_minibatches ({p.batch_size * p.num_minibatches}) must be "
            f"a multiple of ppo.num_envs ({p.num_envs})"
        )
    if cfg.total_steps <= 0 or cfg.curriculum.chunk_steps <= 0:
        raise GraspXLError("total_steps and curriculum.chunk_steps must be positive")
    if cfg.env.plan.enabled and cfg.curriculum.fixed_fraction > 0:
        raise GraspXLError(
            "a grasp-plan run (env.plan.enabled) trains phase free only: "
            "set curriculum.fixed_fraction=0.0"
        )
    if cfg.curriculum.eval_every < 1:
        raise GraspXLError(f"curriculum.eval_every must be >= 1, got {cfg.curriculum.eval_every}")
    unit = steps_per_update(cfg)
    chunk = unit * math.ceil(cfg.curriculum.chunk_steps / unit)
    n = math.ceil(cfg.total_steps / chunk)
    n_fixed = round(n * cfg.curriculum.fixed_fraction)
    if n >= 2:
        n_fixed = min(max(n_fixed, 1), n - 1) if 0 < cfg.curriculum.fixed_fraction < 1 else n_fixed
    phases = ["fixed"] * n_fixed + ["free"] * (n - n_fixed)
    return [
        Chunk(i, ph, i * chunk, chunk, i == 0 or phases[i - 1] != ph) for i, ph in enumerate(phases)
    ]


def evaluates(chunks: list[Chunk], chunk: Chunk, every: int) -> bool:
    """Whether ``chunk`` ends with Brax's eval: every ``every``-th chunk and each phase's last."""
    last_of_phase = chunk.index + 1 == len(chunks) or chunks[chunk.index + 1].phase != chunk.phase
    return last_of_phase or (chunk.index + 1) % every == 0


def _tuples(x):
    if isinstance(x, dict):
        return {k: _tuples(v) for k, v in x.items()}
    return tuple(_tuples(v) for v in x) if isinstance(x, list) else x


def config_from_dict(data: dict):
    """A run's stored config (``manifest.json`` ``identity.config``) as a locked ConfigDict.

    Raises:
      CheckpointError: the stored config is missing or has keys this version does not know.
    """
    if not data.get("hand"):
        raise CheckpointError("the run manifest holds no config")
    cfg = train_config(data["hand"])
    stored = _with_legacy_values(_tuples(data))
    unknown = _unknown_keys(stored, cfg.to_dict())
    if unknown:
        raise CheckpointError(f"the run's config has keys this version lacks: {unknown[:5]}")
    try:
        with cfg.unlocked():
            cfg.update(stored)
    except (TypeError, KeyError) as e:
        raise CheckpointError(f"the run's config does not fit this version: {e}") from None
    return cfg


def _with_legacy_values(stored: dict) -> dict:
    """Keys added with a default that changed behaviour, at the value that keeps it for runs
    made before them: no observation clip, Brax's policy init, the spin penalty that
    ``object_velocity`` then included (their episodes had no lift, so its linear part is
    unchanged), MuJoCo's default contact ``impratio`` of 1, no finger guidance,
    world-frame wrist residuals and no guidance press. A flat env config (runs made before
    its groups) is migrated first (`graspxl_jax.env.config.migrate`)."""
    if "network" in stored:
        stored["network"].setdefault("obs_clip", 0.0)
        stored["network"].setdefault("policy_output_scale", 1.0)
    if "env" in stored:
        env = stored["env"] = migrate(stored["env"])
        legacy = {"physics.impratio": 1.0, "guidance.fingers": False}
        legacy.update({"action.wrist_frame": "world", "guidance.press": 0.0})
        for key, value in legacy.items():
            group, leaf = key.split(".")
            env.setdefault(group, {}).setdefault(leaf, value)
    for scales in stored.get("reward", {}).values():
        if "object_velocity" in scales:
            scales.setdefault("object_spin", scales["object_velocity"])
    return stored


def _unknown_keys(stored: dict, known: dict, prefix: str = "") -> list[str]:
    """Dotted keys of ``stored`` that ``known`` lacks."""
    out = []
    for k, v in stored.items():
        if k not in known:
            out.append(prefix + k)
        elif isinstance(v, dict) and isinstance(known[k], dict):
            out += _unknown_keys(v, known[k], f"{prefix}{k}.")
    return out
