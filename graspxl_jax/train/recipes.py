"""The recipe that ships: what `make train HAND=<hand>` (``train --recipe shipped``) trains.

A recipe is a preset of a new run: its objects and ``--set`` overrides, at the sizes of the
machine it runs on (`recipe`). The shipped policies in ``graspxl_jax/policies/<hand>/`` were
trained with it (docs/training.md, "Shipped policies", has each run's steps, wall time and
machine); the per-hand differences below have their measured reasons there.
"""

from __future__ import annotations

import dataclasses

RECIPES = ("shipped",)

SHIPPED_OBJECTS = ("objects/train.txt",)
"""The training split (Apache-2.0 and CC BY sources only: no non-commercial data)."""

# A grasp-plan run (train --plan) on the whole training split: the plan's turn at 0.6 rad per
# unit (MANO's A/B: 71.3 % against 56.7-64.0 % at 0.2), the object's mass (0.5-2x) and
# friction (0.5-1.5x) drawn per episode, 61 440 episodes in 10 240-episode chunks. Shadow's
# gave 78.9 % on validation against 69.9 % for its run before (65 objects, 0.2 rad), Faive's
# 81.7 % against 76.4 %.
_PLAN = {
    "env.plan.rot_scale": 0.6,
    "env.randomize.mass_low": 0.5,
    "env.randomize.mass_high": 2.0,
    "env.randomize.friction_low": 0.5,
    "env.randomize.friction_high": 1.5,
    "total_steps": 61_440,
    "curriculum.chunk_steps": 10_240,
}

# Per machine: a CPU's 512 worlds, a window of 128 objects per chunk (each object is a
# compiled model in every batch) and a progress row per PPO update (steps/s and an ETA within
# the first chunk; on native physics it costs no compile cache, which host callbacks rule out
# anyway); a GPU's 4096 worlds (4096 episodes per update), 512 objects per chunk, no mid-chunk
# rows (they would keep the GPU's compiled step out of the persistent cache).
_SIZES = {
    "native": {"objects.per_chunk": 128, "log_every_steps": 512},
    "mjx": {
        "ppo.num_envs": 4096,
        "ppo.batch_size": 1024,
        "objects.per_chunk": 512,
        "curriculum.chunk_steps": 40_960,
    },
}

# The 65-object list (procedural families and pybullet blobs) that MANO's and Allegro's shipped
# runs trained on: the whole training split with the draws gave MANO 69.2 % on validation
# against 71.5 % on this list (the same recipe otherwise).
_SMALL_LIST = ("experiments/configs/train_65.txt",)
_NO_DRAWS = {
    "env.randomize.mass_low": 1.0,
    "env.randomize.mass_high": 1.0,
    "env.randomize.friction_low": 1.0,
    "env.randomize.friction_high": 1.0,
}

# Per hand: the objects (None: `SHIPPED_OBJECTS`) and what differs from `_PLAN`, each with its
# measured reason (docs/training.md, "The recipe that ships").
_HAND_OBJECTS: dict[str, tuple[str, ...]] = {"mano": _SMALL_LIST, "allegro": _SMALL_LIST}
_HAND = {
    # MANO's shipped run, `experiments/runs/mano-grid3`: 40 960 episodes on 65 objects, the
    # smoothstep lift and the plan's midpoint shift at 3 cm per unit (76.4 % on validation
    # against 71.5 % for `mano-planturn`, its linear lift and 2 cm: won 45, lost 24), and the
    # plan's occupancy grid of 3 cm cells, an 18 cm cube (78.2 % against 76.4 % for
    # `mano-smoothmid`'s 2 cm, 12 cm: won 38, lost 30; dropped 67 against 75).
    "mano": {
        **_NO_DRAWS,
        "env.guidance.lift_profile": "smooth",
        "env.plan.mid_scale": 0.03,
        "env.plan.grid_size": 0.03,
        "total_steps": 40_960,
        "curriculum.chunk_steps": 20_480,
    },
    # Allegro's, `experiments/runs/allegro-capsgain`: 65 objects, the turn at 0.2 rad, the
    # smoothstep lift, MANO's 3 cm grid, 102 400 episodes, the midpoint shift at 2 cm per unit,
    # at Allegro's physics now (capsule fingers, twice the finger kp: `HAND_OVERRIDES`). The
    # policy, its last checkpoint: 68.5 % on validation, 67.8 % on MJX, against 67.4 / 61.8 %
    # for `allegro-grid3` (boxes, gain 1, the 3 cm shift; won 46, lost 41). At gain 2 with the
    # 3 cm shift, `allegro-gain2` lifted 71.1 % but missed the midpoint by 4.13 cm over all
    # trials, over issue 47's 4 cm bar (3.75 here). Before: the 2 cm grid 65.7 %
    # (`allegro-smoothmid`), without the lift and the shift 61.6 % (`allegro-plan`), the
    # training split with the draws 61.3 % at 51 200.
    "allegro": {
        **_NO_DRAWS,
        "env.plan.rot_scale": 0.2,
        "env.guidance.lift_profile": "smooth",
        "env.plan.mid_scale": 0.02,
        "env.plan.grid_size": 0.03,
        "total_steps": 102_400,
        "curriculum.chunk_steps": 20_480,
    },
    # Faive's shipped run, `experiments/runs/faive-smoothmid`: the recipe with MANO's smoothstep
    # lift and 3 cm midpoint shift (83.1 % on validation against 81.7 % for `faive-corpus`).
    "faive": {"env.guidance.lift_profile": "smooth", "env.plan.mid_scale": 0.03},
    # LEAP's model is 42 MB (its meshes): a native world keeps its own copy of its object's
    # model for a per-episode draw, 21 GB for 512 worlds, so LEAP trains without the draws, on
    # 64 objects per chunk (its K models: 2.7 GB). The turn at 0.45 rad: at 0.6 its heading
    # error is 0.387 rad on validation (65.3 %), over the 0.35 rad bar; at 0.45 0.269 (60.9 %),
    # at 0.3 with the smooth lift 0.174 (58.3 %). `leap-smoothmid` added the smoothstep lift and
    # the 3 cm shift: 63.9 % (heading 0.269); `leap-grid3` MANO's 3 cm grid: 65.7 % at 51 200
    # episodes, but 54.4 % on MJX. Its shipped run, `experiments/runs/leap-solref`, is that
    # recipe at LEAP's default contacts now (MuJoCo's solref / solimp, `HAND_OVERRIDES`): 63.0 %
    # at 40 960 episodes (the policy; 42 won, 54 lost against `leap-grid3`, within noise) and
    # 58.6 % on MJX, within 5 points of native where `leap-grid3` is 11.3 under it.
    "leap": {
        **_NO_DRAWS,
        "env.plan.rot_scale": 0.45,
        "objects.per_chunk": 64,
        "env.guidance.lift_profile": "smooth",
        "env.plan.mid_scale": 0.03,
        "env.plan.grid_size": 0.03,
    },
}


@dataclasses.dataclass(frozen=True)
class Recipe:
    """A new run's preset: ``train --plan --objects <objects> --set <overrides>``."""

    plan: bool
    objects: tuple[str, ...]
    overrides: tuple[str, ...]


def recipe(name: str, hand: str, backend: str) -> Recipe:
    """The recipe ``name`` for ``hand`` on ``backend`` (``native`` or ``mjx``).

    Raises:
      ValueError: an unknown recipe or backend.
    """
    if name not in RECIPES:
        raise ValueError(f"unknown recipe {name!r}; recipes: {', '.join(RECIPES)}")
    if backend not in _SIZES:
        raise ValueError(f"no recipe sizes for backend {backend!r}")
    values = {**_PLAN, **_SIZES[backend], **_HAND.get(hand, {})}
    if backend == "mjx":  # the GPU's sizes win over a CPU-memory limit
        values.update(_SIZES["mjx"])
    objects = _HAND_OBJECTS.get(hand, SHIPPED_OBJECTS)
    return Recipe(True, objects, tuple(f"{k}={v!r}" for k, v in values.items()))
