"""experiments/plan_self_imitation.py's fit: the shipped MANO plan policy's mean moved onto a
trial's winning draw, written as a checkpoint `load_policy` reads and verifies (no env)."""

import importlib.util
import pathlib

import numpy as np

from graspxl_jax.control import load_policy
from graspxl_jax.control.policy import _stored
from graspxl_jax.train import checkpoint as ckpt

_PATH = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "plan_self_imitation.py"
_spec = importlib.util.spec_from_file_location("plan_self_imitation", _PATH)
si = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(si)

SHIPPED = pathlib.Path(__file__).resolve().parents[1] / "graspxl_jax" / "policies" / "mano"


def test_fit_moves_the_mode_onto_the_winning_draw_and_writes_a_policy(tmp_path):
    policy = load_policy(SHIPPED)
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, policy.observation_size)).astype(np.float32)
    noise = rng.normal(size=(2, 3, policy.action_size)).astype(np.float32)
    noise[0] = 0.0  # draw 0 is the mode
    won = np.array([[True, False, False], [False, True, False]])  # trial 1 learns draw 1
    np.savez(tmp_path / "draws.npz", plan_obs=obs, won=won, noise=noise, object=np.arange(3))
    out = tmp_path / "run"
    args = ["fit", "--policy", str(SHIPPED), "--data", str(tmp_path / "draws.npz")]
    si.main([*args, "--out", str(out), "--steps", "200", "--lr", "1e-3"])
    (chunk,) = (out / "checkpoints").iterdir()
    new = load_policy(chunk)  # its files digested and checked
    assert new.plans and new.manifest["self_imitation"]["steps"] == 200
    old_plan = np.asarray(ckpt.sampling_actor(_stored(policy), si.STD_SCALE)(obs, noise[1]))
    new_mode = np.asarray(ckpt.deterministic_actor(_stored(new))(obs))
    before = np.asarray(ckpt.deterministic_actor(_stored(policy))(obs))
    # Trial 1's mode moves onto its winning plan; trial 0's stays on its own winning mode.
    assert np.abs(new_mode[1] - old_plan[1]).max() < 0.5 * np.abs(before[1] - old_plan[1]).max()
    assert np.abs(new_mode[0] - before[0]).max() < 0.05
    assert ckpt.params_digest(new.params) != ckpt.params_digest(policy.params)
