"""The observation vector (`GraspEnv._observe`) against its specification, block by block.

Sources: the paper's feature extraction Phi(s, T) = (q, d, u_h, u_o, c, f, v~, m~, omega~, l)
(sec. 3 "Feature Extraction") and the original code's; ours (docs/design.md "Observations",
"Control"): every vector in the hand frame (the original: object frame), forces as tanh of
force over the object's weight, the roll error as its sine and cosine, a lift-progress input,
and the finger guidance's closing flag (only with ``guidance.fingers``). The expected vector is
built here in numpy from a `Features` whose blocks all hold different values, so a swapped,
missing or mis-rotated block fails. Checks are plain functions raising `AssertionError`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import rodrigues
from test_spec_rewards import (
    GRAVITY,
    GROUP,
    env_with,
    features,
    mass,
    native_step_run,
    sizes,
    spec_env,
)

from graspxl_jax.env import default_config

pytestmark = pytest.mark.xdist_group(GROUP)


def blocks(n_l: int, n_j: int, n_u: int, closing: bool = True) -> list[tuple[str, int]]:
    """The spec's ``(name, length)`` blocks of the observation, in order."""
    out = [
        ("finger_q", n_j),
        ("tracking_error", n_u),
        ("wrist_vel", 6),
        ("object_lin_vel", 3),
        ("object_ang_vel", 3),
        ("contact_graspable", n_l),
        ("contact_non_graspable", n_l),
        ("force_graspable", n_l),
        ("force_non_graspable", n_l),
        ("heading_error", 3),
        ("roll_sin_cos", 2),
        ("midpoint_error", 3),
        ("to_graspable", 3 * n_l),
        ("to_non_graspable", 3 * n_l),
        ("lift_progress", 1),
    ]
    return out + [("closing", 1)] if closing else out


def expected_observation(f, weight: float, progress: float, closing: float | None, dist=True):
    """The spec's observation of features ``f`` (numpy), vectors in the hand frame (``R^T v``,
    ``R`` = ``f.hand_frame``, columns the hand axes in world)."""
    f = jax.tree.map(lambda x: np.asarray(x, np.float64), f)
    rt = f.hand_frame.T
    d = 1.0 if dist else 0.0
    parts = dict(
        finger_q=f.finger_q,
        tracking_error=f.tracking_error,
        wrist_vel=f.wrist_vel,
        object_lin_vel=rt @ f.object_vel[:3],
        object_ang_vel=rt @ f.object_vel[3:],
        contact_graspable=f.contact_graspable,
        contact_non_graspable=f.contact_non_graspable,
        force_graspable=np.tanh(f.force_graspable / weight),
        force_non_graspable=np.tanh(f.force_non_graspable / weight),
        heading_error=rt @ f.heading_error,
        roll_sin_cos=np.array([np.sin(f.roll_error), np.cos(f.roll_error)]),
        midpoint_error=rt @ f.midpoint_error,
        to_graspable=d * np.stack([rt @ v for v in f.to_graspable]).ravel(),
        to_non_graspable=d * np.stack([rt @ v for v in f.to_non_graspable]).ravel(),
        lift_progress=np.array([progress]),
    )
    if closing is not None:
        parts["closing"] = np.array([closing])
    return parts


def distinct_features(genv):
    """Features whose every observed block holds its own values (no two blocks alike)."""
    n_l, n_j, n_u = sizes(genv)
    weight = float(mass(genv)) * GRAVITY
    links = np.arange(n_l)
    return features(
        genv,
        finger_q=0.11 + 0.01 * np.arange(n_j),
        tracking_error=-0.21 - 0.01 * np.arange(n_u),
        wrist_vel=0.31 + 0.01 * np.arange(6),
        object_vel=[0.41, 0.42, 0.43, -0.51, -0.52, -0.53],
        hand_frame=rodrigues(np.array([0.3, -0.5, 0.7])),
        contact_graspable=(links % 2 == 0).astype(float),
        contact_non_graspable=(links % 2 == 1).astype(float) if n_l > 1 else [0.0],
        force_graspable=weight * (0.2 + 0.1 * links),
        force_non_graspable=weight * (1.5 + 0.3 * links),
        heading_error=[0.61, -0.62, 0.63],
        roll_error=0.7,
        midpoint_error=[-0.081, 0.082, 0.083],
        to_graspable=0.9 + 0.01 * np.arange(3 * n_l).reshape(n_l, 3),
        to_non_graspable=-0.7 - 0.01 * np.arange(3 * n_l).reshape(n_l, 3),
    )


def _split(obs: np.ndarray, layout) -> dict[str, np.ndarray]:
    ends = np.cumsum([n for _, n in layout])
    assert obs.shape == (ends[-1],), (obs.shape, ends[-1])
    return {name: obs[e - n : e] for (name, n), e in zip(layout, ends, strict=True)}


def _observe(genv, f, progress=0.25, closing=1.0) -> np.ndarray:
    fn = jax.jit(lambda f, p, c: genv._observe(f, mass(genv), p, c))  # traced now: sees a patch
    return np.asarray(fn(f, jnp.asarray(progress), jnp.asarray(closing)), np.float64)


def _compare(got: dict, want: dict) -> None:
    assert list(got) == list(want)
    for name in want:
        np.testing.assert_allclose(got[name], want[name], atol=1e-5, err_msg=name)


def check_observation_layout(genv) -> None:
    """Every block, in order, equals the spec's value of the distinct features."""
    f = distinct_features(genv)
    weight = float(mass(genv)) * GRAVITY
    layout = blocks(*sizes(genv), closing=genv.config.guidance.fingers)
    obs = _observe(genv, f)
    want = expected_observation(f, weight, 0.25, 1.0 if genv.config.guidance.fingers else None)
    _compare(_split(obs, layout), want)


def check_ablations() -> None:
    """``observation.distance_features=False`` zeroes the two distance blocks (same length, the rest
    unchanged); ``guidance.fingers=False`` drops the closing flag (the last entry)."""
    full = env_with(default_config("free"))
    f = distinct_features(full)
    base = _observe(full, f)
    cfg = default_config("free")
    cfg.observation.distance_features = False
    no_dist = env_with(cfg)
    layout = blocks(*sizes(full))
    got, ref = _split(_observe(no_dist, f), layout), _split(base, layout)
    for name, _ in layout:
        if name.startswith("to_"):
            np.testing.assert_array_equal(got[name], 0.0, err_msg=name)
        else:
            np.testing.assert_allclose(got[name], ref[name], atol=1e-6, err_msg=name)
    cfg = default_config("free")
    cfg.guidance.fingers = False
    no_flag = _observe(env_with(cfg), f)
    assert no_flag.shape == (base.shape[0] - 1,)
    np.testing.assert_allclose(no_flag, base[:-1], atol=1e-6)


def check_step_observation(run: dict) -> None:
    """A native env step's observation is the spec's layout of that step's features (lift
    progress 0: no lift configured; closing flag from the state)."""
    env, genv = spec_env()
    state, f = run["step"], run["features"]
    layout = blocks(*sizes(genv), closing=genv.config.guidance.fingers)
    mass = np.asarray(env.objects.mass)
    for w in range(env.n_worlds):
        fw = jax.tree.map(lambda x, w=w: x[w], f)
        want = expected_observation(fw, float(mass[w]) * GRAVITY, 0.0, state.info["closing"][w])
        _compare(_split(np.asarray(state.obs[w], np.float64), layout), want)


def test_every_observation_block_in_order():
    """Paper sec. 3 Phi(s, T) and the original code's observation, in our layout (docs/design.md):
    q J, d U, u_h 6, u_o 3 + 3 (hand frame), c L + L, tanh(f / weight) L + L, heading error 3,
    sin/cos roll error 2, midpoint error 3, l+ 3L, l- 3L, lift progress 1, closing flag 1."""
    check_observation_layout(env_with(default_config("free")))


def test_observation_size_is_the_sum_of_the_blocks():
    """The env's declared size is the spec's sum for the tiny hand."""
    env, genv = spec_env()
    assert env.observation_size == sum(n for _, n in blocks(*sizes(genv)))


def test_distance_and_finger_guidance_switches():
    """Ablation "w/o Distance" (sec. 4.5) zeroes l+ and l-; without our finger guidance the
    closing flag is not observed (docs/design.md "Control")."""
    check_ablations()


def test_a_native_step_observes_its_features():
    """On a real native step (three worlds, one touching the box) the observation is the spec's
    layout of the step's own features."""
    check_step_observation(native_step_run())
