"""Which objects a training chunk builds (`chunk_assignment`) and the shipped recipe's presets
(`graspxl_jax.train.recipes`): a split larger than ``objects.per_chunk`` is seen whole over
the chunks, one window of a per-run shuffle per chunk; a smaller one as before."""

import json
import pathlib

import numpy as np
import pytest

from graspxl_jax.config import apply_overrides, train_config
from graspxl_jax.config.stored import read_config
from graspxl_jax.errors import GraspXLError
from graspxl_jax.train.config import chunk_assignment
from graspxl_jax.train.recipes import recipe

ROOT = pathlib.Path(__file__).resolve().parents[1]
# Hands whose shipped run is on the 65-object list: (episodes, the plan's turn per unit, its
# midpoint shift per unit).
SMALL = {"mano": (40_960, 0.6, 0.03), "allegro": (102_400, 0.2, 0.02)}


def test_a_small_split_cycles_as_before_whatever_the_chunk():
    for chunk in range(3):
        np.testing.assert_array_equal(chunk_assignment(5, 12, 0, chunk), np.arange(12) % 5)
        np.testing.assert_array_equal(chunk_assignment(5, 12, 0, chunk, 8), np.arange(12) % 5)
    assert train_config("mano").objects.per_chunk == 0  # every stored run keeps its worlds


def test_a_large_split_is_seen_whole_in_windows_of_per_chunk():
    k, n, per = 50, 16, 8
    chunks = [chunk_assignment(k, n, 7, c, per) for c in range(7)]
    for a in chunks:
        assert a.shape == (n,) and len(set(a)) == per  # each world one of the window's 8
        np.testing.assert_array_equal(a[:per], a[per:])  # the worlds cycle through it
    seen = np.unique(np.concatenate(chunks))
    np.testing.assert_array_equal(seen, np.arange(k))  # all 50 within ceil(50 / 8) chunks
    assert not np.array_equal(chunks[0], chunks[1])
    np.testing.assert_array_equal(chunk_assignment(k, n, 7, 3, per), chunks[3])  # resumable
    assert not np.array_equal(chunk_assignment(k, n, 8, 0, per), chunks[0])  # per seed
    with pytest.raises(GraspXLError, match="per_chunk"):
        chunk_assignment(k, n, 0, 0, -1)


@pytest.mark.parametrize("hand", ["mano", "shadow", "faive", "allegro", "leap"])
@pytest.mark.parametrize("backend", ["native", "mjx"])
def test_the_shipped_recipe_is_a_valid_plan_run_on_the_training_split(hand, backend):
    preset = recipe("shipped", hand, backend)
    cfg = train_config(hand, plan=preset.plan)
    apply_overrides(cfg, preset.overrides)
    assert cfg.env.plan.enabled
    for listed in preset.objects:  # each list is in the repository
        assert (ROOT / listed).is_file(), listed
    if hand in SMALL:  # its shipped run: 65 objects, no draws
        steps, turn, shift = SMALL[hand]
        assert preset.objects == ("experiments/configs/train_65.txt",)
        assert cfg.total_steps == steps and cfg.env.plan.rot_scale == turn
        assert cfg.env.randomize.mass_low == 1.0
        assert cfg.env.guidance.lift_profile == "smooth" and cfg.env.plan.mid_scale == shift
        assert cfg.env.plan.grid_size == 0.03  # the 3 cm grid won for both (Runs)
        return
    assert cfg.env.plan.rot_scale == (0.45 if hand == "leap" else 0.6)
    assert cfg.env.plan.grid_size == (0.03 if hand == "leap" else 0.02)  # A/Bs: Runs
    # The smoothstep lift and the 3 cm shift won on validation for all but Shadow (Runs).
    assert (cfg.env.guidance.lift_profile == "smooth") == (hand != "shadow")
    assert preset.objects == ("objects/train.txt",) and cfg.objects.per_chunk > 0
    p = cfg.ppo
    assert (p.batch_size * p.num_minibatches) % p.num_envs == 0
    if backend == "native":  # a progress row per PPO update: steps/s and an ETA at once
        assert p.num_envs == 512 and cfg.log_every_steps == p.batch_size * p.num_minibatches
    else:
        assert p.num_envs == 4096 and cfg.log_every_steps == 0
    drawn = cfg.env.randomize.mass_low < 1.0
    assert drawn == (hand != "leap")  # LEAP's 42 MB model: no per-world copies
    with pytest.raises(ValueError, match="recipe"):
        recipe("fastest", hand, backend)


def test_train_recipe_shipped_is_the_cli_preset_and_set_still_overrides():
    from graspxl_jax.train.__main__ import TrainOptions, _config

    args = TrainOptions.parse(["--hand", "mano", "--recipe", "shipped", "--backend", "native"])
    cfg, sources = _config(args)
    assert sources == ["experiments/configs/train_65.txt"] and cfg.env.plan.enabled
    assert cfg.ppo.num_envs == 512 and cfg.total_steps == 40_960
    argv = ["--hand", "leap", "--recipe", "shipped", "--backend", "mjx", "--set", "seed=3"]
    cfg, _ = _config(TrainOptions.parse(argv))
    assert cfg.ppo.num_envs == 4096 and cfg.seed == 3 and cfg.objects.per_chunk == 512


def _dotted(d: dict, prefix: str = "") -> dict:
    """A nested dict's leaves by their dotted keys, as ``--set`` names them."""
    out = {}
    for k, v in d.items():
        out.update(_dotted(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


@pytest.mark.parametrize("hand", ["mano", "shadow", "faive", "allegro", "leap"])
def test_the_cpu_recipe_is_the_config_the_shipped_policy_trained_with(hand):
    """`make train HAND=<hand>` on a CPU trains what ships: the recipe's run config equals the
    one stored in the shipped policy's manifest, key for key."""
    manifest = ROOT / "graspxl_jax" / "policies" / hand / "graspxl_manifest.json"
    stored = _dotted(read_config(json.loads(manifest.read_text())["identity"]["config"]).to_dict())
    preset = recipe("shipped", hand, "native")
    cfg = train_config(hand, plan=preset.plan)
    apply_overrides(cfg, preset.overrides)
    made = _dotted(cfg.to_dict())
    differ = {k for k in stored.keys() | made.keys() if stored.get(k) != made.get(k)}
    assert differ == set()  # every shipped run was started with `--recipe shipped`
