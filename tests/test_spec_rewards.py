"""The reward against the paper (sec. 3 "Reward Function", eqs. 3-6; supp. table "Weights of
the Reward Function") and the original code (docs/design.md "Facts and sources"), and the
objective-driven guidance (sec. 3 "Objective-driven hand guidance").

The expected weights are written here from those sources, never read from the package's
`REWARD_SCALES`. Each check is a plain function that raises `AssertionError`, so that
`test_mutations.py` can show it fails on a wrong GraspXL.

The shared pieces (`spec_env`, `native_step_run`, `features`) also serve
`test_spec_success.py`, `test_spec_observation.py` and `test_mutations.py`: one tiny-hand native
env per process (no MJX), compiled once (reset_to + one step).
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import box_asset, rodrigues

from graspxl_jax import rotations as rot
from graspxl_jax.env import Features, Objective, build_worlds, default_config, guidance
from graspxl_jax.env.rewards import reward_terms
from graspxl_jax.hands import resolve_hand

GROUP = "spec-native"  # xdist group of every test that uses the shared env
pytestmark = pytest.mark.xdist_group(GROUP)

# -- the specification ------------------------------------------------------------------------
# Signed weights per phase ("fixed" = paper's 1st phase, "free" = 2nd). Signs: eq. (4) r_dis =
# -sum[w_d+ |h - o+|^2 - w_d- |h - o-|^2] (graspable distance a penalty, non-graspable distance a
# reward); eq. (5) r_v, r_w, r_m = -w |.|^2; r_c = w_c+ |c+|^2 - w_c- |c-|^2; r_f = w_f+ c+.min(f+,
# lambda w_o) - w_f- c-.min(f-, lambda w_o); r_reg = -w_h |u_h|^2 - w_o |u_o|^2; anatomy a cost.
SPEC_SCALES = {
    "fixed": dict(
        contact_graspable=+1.0,  # w_c+
        contact_non_graspable=-1.0,  # w_c-
        force_graspable=+0.3,  # w_f+
        force_non_graspable=-0.15,  # w_f-
        distance_graspable=-0.3,  # w_d+
        distance_non_graspable=+0.06,  # w_d-
        heading=-1.0,  # w_v
        rotation=-1.0,  # w_omega
        midpoint=-10.0,  # w_m
        hand_velocity=-0.001,  # w_h
        object_velocity=0.0,  # w_o (phase 1: 0)
        object_spin=0.0,  # w_o's angular part (phase 1: 0)
        anatomy=-0.2,  # w_anatomy
        # The original code: -10 when the object moves > ~0.32 m (phase 2). Ours keeps it in
        # phase fixed too, where it cannot fire (the object is held at rest).
        displacement=-10.0,
        # Ours: the object's rise as a share of the success lift; 0 but in a closed-loop run.
        lift=0.0,
    ),
    "free": dict(
        contact_graspable=+1.0,
        contact_non_graspable=-1.0,
        force_graspable=+0.5,
        force_non_graspable=-0.25,
        distance_graspable=-0.3,
        distance_non_graspable=+0.06,
        heading=-0.01,
        rotation=-0.01,
        midpoint=-10.0,
        hand_velocity=-0.001,
        # Deliberate difference: the paper's w_o = 0.1 on |u_o|^2; ours (docs/design.md "Facts
        # and sources" and "Curriculum phases") follows the
        # original code: linear velocity 1.5, angular velocity a separate 0.01.
        object_velocity=-1.5,
        object_spin=-0.01,
        anatomy=-0.1,
        displacement=-10.0,
        lift=0.0,
    ),
}
FORCE_CAP = 5.0  # lambda (supp. table: 5.0 in both phases)
FINGERTIP_WEIGHT = 4.0  # the original code weights fingertips x4
DISTANCE_CLIP = 0.1  # ours (docs/design.md "Rewards"): distance terms saturate at 10 cm
DISPLACEMENT_LIMIT = (
    0.32  # the original code ends the episode (reward -10) when the object moves > ~0.32 m
)
GRAVITY = 9.81


# -- shared env -------------------------------------------------------------------------------
@functools.cache
def spec_env():
    """``(env, genv)``: a 3-world native `WorldBatch` of the tiny hand over one box in phase
    `free`, with the hand starting on its target (``start_distance = 0``), and its `GraspEnv`.
    Nothing compiled."""
    cfg = default_config("free")
    cfg.episode.start_distance = 0.0
    hand = resolve_hand("test_train_learning:TINY_HAND")
    env = build_worlds(hand, [box_asset()], 3, cfg, backend="native", threads=1)
    return env, env.unwrapped


def env_with(cfg) -> object:
    """A copy of the shared `GraspEnv` with config ``cfg``, for calling its pure pieces
    (`_reward`, `_observe`, `_metrics`) eagerly; its default world holds the batch's one box."""
    _, genv = spec_env()
    out = copy.copy(genv)
    out._cfg = cfg
    return out


def mass(genv) -> jax.Array:
    """The mass of the object in ``genv``'s default world (kg)."""
    return genv.default_world.object.mass


def sizes(genv) -> tuple[int, int, int]:
    """``(L, J, U)``: links, finger joints, actuators."""
    idx = genv._index
    return len(idx.link_body_ids), len(idx.finger_qpos_adr), genv.action_size


def features(genv, **kw) -> Features:
    """A `Features` of ``genv``'s sizes: small generic values, overridden by ``kw``."""
    n_l, n_j, n_u = sizes(genv)
    f = dict(
        finger_q=np.full(n_j, 0.1),
        tracking_error=np.full(n_u, 0.01),
        wrist_vel=np.full(6, 0.05),
        object_pos=np.array([0.0, 0.0, 0.55]),
        object_quat=np.array([1.0, 0.0, 0.0, 0.0]),
        object_vel=np.zeros(6),
        link_pos=np.zeros((n_l, 3)),
        hand_frame=np.eye(3),
        midpoint=np.zeros(3),
        contact_graspable=np.zeros(n_l),
        contact_non_graspable=np.zeros(n_l),
        force_graspable=np.zeros(n_l),
        force_non_graspable=np.zeros(n_l),
        to_graspable=np.full((n_l, 3), 0.01),
        to_non_graspable=np.full((n_l, 3), 0.01),
        heading_error=np.full(3, 0.05),
        heading_angle=0.1,
        roll_error=0.1,
        midpoint_error=np.full(3, 0.02),
        lift=0.0,
        displacement=0.0,
        table_contact=0.0,
        unstable=0.0,
    )
    f.update(kw)
    return Features(**{k: jnp.asarray(v, jnp.float32) for k, v in f.items()})


def _set_object_pos(d, adr: int, pos: np.ndarray):
    """Native pipeline state ``d`` (N worlds) with the object's position set to ``pos``
    ``(N, 3)`` (the float64 state, as uint32 pairs: time, qpos, ...; and its float32 copy)."""
    n, nq = d.qpos.shape
    words = np.asarray(d.state).reshape(n, -1, 2).copy()
    q = words[:, 1 : 1 + nq].copy().view(np.float64)[..., 0]
    q[:, adr : adr + 3] = pos
    words[:, 1 : 1 + nq] = q[..., None].view(np.uint32).reshape(n, nq, 2)
    return dataclasses.replace(
        d, state=jnp.asarray(words.reshape(n, -1)), qpos=jnp.asarray(q, jnp.float32)
    )


@functools.cache
def native_step_run() -> dict:
    """One native env step of three worlds (phase `free`, objective: heading straight down,
    target midpoint 25 cm above the box's rest position; the hand starts on it). Before the
    step the box is placed: world 0 raised under the fingers, touching them (2 mm deep);
    world 1 at rest on the table; world 2 raised 12 cm, clear of the hand.

    Returns a dict of numpy arrays: ``reset`` and ``step`` (the States), ``objective``, the
    step's ``features`` and unscaled ``terms`` (recomputed from the step's readout by the env's
    own `_features` and `reward_terms`), ``readout0`` (world 0's readout at reset).
    """
    env, genv = spec_env()
    idx, cfg = genv._index, genv.config
    n = env.n_worlds
    objs = env.objects
    rest = np.asarray(objs.rest_pos, np.float64)
    objective = Objective(
        heading=jnp.tile(jnp.array([0.0, 0.0, -1.0]), (n, 1)),
        roll=jnp.zeros(n),
        midpoint=jnp.asarray(rest + [0.0, 0.0, 0.25], jnp.float32),
        graspable=objs.graspable,
    )
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    state = jax.jit(env.reset_to)(keys, objective)
    r0 = jax.vmap(genv.physics.readout)(state.pipeline_state)
    mid = np.asarray(r0.midpoint_sites.mean(1), np.float64)
    top = float(np.asarray(objs.points[0])[:, 2].max())  # box half height (rest: upright)
    radius = 0.008  # the tiny hand's finger capsules, whose axes pass through the midpoint
    pos = rest.copy()
    pos[0] = mid[0] - [0.0, 0.0, radius - 0.002 + top]
    pos[2] = rest[2] + [0.0, 0.0, 0.12]
    placed = state.replace(
        pipeline_state=_set_object_pos(state.pipeline_state, idx.object_qpos_adr, pos)
    )

    fingertip = jnp.asarray(genv._maps.fingertip_link)

    def step_and_features(s):
        s = env.step(s, jnp.zeros((n, env.action_size)))

        def one(i, d, goal):
            obj = env.world(i).object
            f = genv._features(genv.physics.readout(d), obj, goal)  # lift_steps 0: goal = objective
            terms = reward_terms(f, obj.mass, fingertip, cfg, jnp.zeros(()), jnp.zeros(3))
            return f, terms

        f, terms = jax.vmap(one)(s.info["object_index"], s.pipeline_state, objective)
        return s, f, terms

    step, f, terms = jax.jit(step_and_features)(placed)
    to_np = functools.partial(jax.tree.map, np.asarray)
    return dict(
        reset=to_np(state),
        step=to_np(step),
        objective=to_np(objective),
        features=to_np(f),
        terms=to_np(terms),
        readout0=jax.tree.map(lambda x: np.asarray(x[0]), r0),
    )


@pytest.fixture(scope="module")
def run():
    return native_step_run()


# -- checks -----------------------------------------------------------------------------------
def check_scales(phase: str) -> None:
    """`default_config(phase).reward.scales` holds exactly the spec's signed weights."""
    scales = default_config(phase).reward.scales.to_dict()
    assert set(scales) == set(SPEC_SCALES[phase]), sorted(set(scales) ^ set(SPEC_SCALES[phase]))
    for k, want in SPEC_SCALES[phase].items():
        assert scales[k] == pytest.approx(want, rel=1e-9, abs=0.0), (phase, k, scales[k], want)


def check_constants(phase: str) -> None:
    """lambda, the fingertip weight, the distance clip and the displacement limit."""
    cfg = default_config(phase)
    assert cfg.reward.force_cap == FORCE_CAP
    assert cfg.reward.fingertip_weight == FINGERTIP_WEIGHT
    assert cfg.reward.distance_clip == DISTANCE_CLIP
    assert cfg.episode.displacement_limit == DISPLACEMENT_LIMIT


def check_step_reward(run: dict, phase: str = "free") -> None:
    """The step's reward is sum_k spec_scale_k x term_k of the step's features, and
    ``metrics["reward/<k>"]`` is each scaled term."""
    state, terms = run["step"], run["terms"]
    spec = SPEC_SCALES[phase]
    logged = {k[len("reward/") :] for k in state.metrics if k.startswith("reward/")}
    assert logged == set(spec) == set(terms), sorted(logged ^ set(spec))
    total = np.zeros_like(state.reward)
    for k, w in spec.items():
        np.testing.assert_allclose(
            state.metrics[f"reward/{k}"], w * terms[k], rtol=1e-5, atol=1e-7, err_msg=k
        )
        total = total + w * terms[k]
    np.testing.assert_allclose(state.reward, total, rtol=1e-5, atol=1e-6)


def check_term_definitions(genv) -> None:
    """Unscaled terms of constructed features against the paper's formulas (eqs. 4-6), with
    our documented normalisation (docs/design.md "Rewards": contact counts and capped forces
    divided by the number of links; distances weighted x4 at fingertips, normalised by the
    weights' sum and the 10 cm clip squared)."""
    n_l, _, _ = sizes(genv)
    mass_kg = float(mass(genv))
    cap = FORCE_CAP * mass_kg * GRAVITY
    rng = np.random.default_rng(0)
    c_g = (np.arange(n_l) % 2).astype(float)
    c_n = 1.0 - c_g
    f_g = rng.uniform(0, 2 * cap, n_l)
    f_n = rng.uniform(0, 2 * cap, n_l)
    l_g = rng.uniform(-0.08, 0.08, (n_l, 3))
    l_n = rng.uniform(-0.08, 0.08, (n_l, 3))
    f = features(
        genv,
        contact_graspable=c_g,
        contact_non_graspable=c_n,
        force_graspable=f_g,
        force_non_graspable=f_n,
        to_graspable=l_g,
        to_non_graspable=l_n,
        heading_error=[0.1, -0.2, 0.05],
        roll_error=-0.3,
        midpoint_error=[0.01, 0.02, -0.03],
        wrist_vel=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        object_vel=[0.1, -0.2, 0.3, 1.0, 2.0, -3.0],
        displacement=0.5,
        lift=0.04,
    )
    tip = np.asarray(genv._maps.fingertip_link)
    t = reward_terms(f, mass(genv), jnp.asarray(tip), genv.config, jnp.zeros(()), jnp.zeros(3))
    t = {k: float(v) for k, v in t.items()}
    w = np.where(tip, FINGERTIP_WEIGHT, 1.0)
    w = w / w.sum()
    dist = lambda v: (w * np.minimum(np.linalg.norm(v, axis=1), DISTANCE_CLIP) ** 2).sum()  # noqa: E731
    want = dict(
        contact_graspable=c_g.sum() / n_l,  # |c+|^2 of 0/1 flags, per link
        contact_non_graspable=c_n.sum() / n_l,
        force_graspable=(c_g * np.minimum(f_g, cap)).sum() / (cap * n_l),
        force_non_graspable=(c_n * np.minimum(f_n, cap)).sum() / (cap * n_l),
        distance_graspable=dist(l_g) / DISTANCE_CLIP**2,
        distance_non_graspable=dist(l_n) / DISTANCE_CLIP**2,
        heading=0.1**2 + 0.2**2 + 0.05**2,  # |v - v_bar|^2
        rotation=0.3**2,  # |omega - omega_bar|^2
        midpoint=0.01**2 + 0.02**2 + 0.03**2,  # |m - m_bar|^2
        hand_velocity=sum(x**2 for x in [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),  # |u_h|^2
        object_velocity=0.1**2 + 0.2**2 + 0.3**2,  # |u_o|^2, linear (ours: split)
        object_spin=1.0 + 4.0 + 9.0,
        anatomy=0.0,
        displacement=1.0,  # 0.5 m > the limit
        lift=0.4,  # 4 cm of the 10 cm success lift
    )
    assert set(t) == set(want)
    for k, v in want.items():
        assert t[k] == pytest.approx(v, rel=1e-4, abs=1e-7), (k, t[k], v)


def test_object_velocity_penalties_saturate_at_their_caps():
    """``object_speed_cap`` / ``object_spin_cap`` (ours, off by default): the object-velocity
    and spin terms are the squared speeds up to the caps' squares and constant beyond; off (0)
    they grow without bound."""
    from graspxl_jax.env.rewards import reward_terms

    cfg = default_config("free")
    genv = env_with(cfg)
    tip = jnp.asarray(np.asarray(genv._maps.fingertip_link))

    def terms(vel, speed_cap, spin_cap):
        c = default_config("free")
        with c.unlocked():
            c.reward.object_speed_cap, c.reward.object_spin_cap = speed_cap, spin_cap
        f = features(genv, object_vel=vel)
        t = reward_terms(f, mass(genv), tip, c, jnp.zeros(()), jnp.zeros(3))
        return float(t["object_velocity"]), float(t["object_spin"])

    slow, fast = [0.1, 0.0, 0.0, 1.0, 0.0, 0.0], [3.0, 4.0, 0.0, 0.0, 30.0, 40.0]
    assert terms(slow, 1.0, 10.0) == pytest.approx((0.01, 1.0))  # under the caps: unchanged
    assert terms(fast, 1.0, 10.0) == pytest.approx((1.0, 100.0))  # 5 m/s, 50 rad/s: capped
    assert terms(fast, 0.0, 0.0) == pytest.approx((25.0, 2500.0))  # off: as the paper


def _reward(genv, **kw) -> float:
    return float(genv._reward(features(genv, **kw), mass(genv), jnp.zeros(3))[0])


def check_directions(phase: str) -> None:
    """On constructed features, each quantity moves the total reward the way the paper says,
    by the spec's weight: more graspable contact / force raises it, non-graspable lowers it;
    farther from graspable points lowers it, farther from non-graspable points raises it; larger
    heading / roll / midpoint errors and velocities lower it; the object's velocity costs only
    in phase `free`; the displacement term fires only past the limit."""
    genv = env_with(default_config(phase))
    spec = SPEC_SCALES[phase]
    n_l, _, _ = sizes(genv)
    cap = FORCE_CAP * float(mass(genv)) * GRAVITY
    base = _reward(genv)
    some = np.array([0.0] + [1.0] * (n_l - 1))
    ones = np.ones(n_l)

    def delta(**kw):
        return _reward(genv, **kw) - base

    # r_c: +w_c+ per graspable link in contact, -w_c- per non-graspable.
    assert delta(contact_graspable=some) == pytest.approx(spec["contact_graspable"] * some.mean())
    assert delta(contact_graspable=some) > 0
    assert delta(contact_non_graspable=some) < 0
    # r_f: forces in contact, capped at lambda x weight.
    half = _reward(genv, contact_graspable=ones, force_graspable=0.5 * cap * ones)
    full = _reward(genv, contact_graspable=ones, force_graspable=cap * ones)
    over = _reward(genv, contact_graspable=ones, force_graspable=3 * cap * ones)
    assert half < full and over == pytest.approx(full, abs=1e-6)
    assert full - half == pytest.approx(0.5 * spec["force_graspable"], rel=1e-4)
    half = _reward(genv, contact_non_graspable=ones, force_non_graspable=0.5 * cap * ones)
    full = _reward(genv, contact_non_graspable=ones, force_non_graspable=cap * ones)
    assert full < half
    # r_dis: graspable distance a penalty, non-graspable distance a reward.
    far = np.full((n_l, 3), 0.04)
    assert delta(to_graspable=far) < 0
    assert delta(to_non_graspable=far) > 0
    # r_v, r_omega, r_m: penalties on the errors.
    assert delta(heading_error=np.full(3, 0.2)) < 0
    assert delta(roll_error=0.5) < 0
    e = np.array([0.04, 0.0, 0.0])
    want = spec["midpoint"] * (0.04**2 - 3 * 0.02**2)
    assert delta(midpoint_error=e) == pytest.approx(want, rel=1e-4)
    assert delta(midpoint_error=e) < 0
    # r_reg: velocities.
    assert delta(wrist_vel=np.full(6, 0.5)) < 0
    moving = delta(object_vel=[0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    spinning = delta(object_vel=[0.0, 0.0, 0.0, 2.0, 0.0, 0.0])
    if phase == "free":
        assert moving == pytest.approx(spec["object_velocity"] * 0.09, rel=1e-4)
        assert moving < 0 and spinning < 0
    else:
        assert moving == 0.0 and spinning == 0.0
    # Displacement: -10 past the limit, nothing below it.
    assert delta(displacement=DISPLACEMENT_LIMIT - 0.01) == 0.0
    assert delta(displacement=DISPLACEMENT_LIMIT + 0.01) == pytest.approx(-10.0)


def check_guidance(run: dict) -> None:
    """Sec. 3 "Objective-driven hand guidance": the wrist PD bias is the difference between the
    target and the current midpoint (translation; ours step-limited to ``guidance.pos_step``)
    and a rotation toward the target heading and roll (ours step-limited to
    ``guidance.rot_step``). Checked on world 0's readout at reset with goals off the hand."""
    cfg = spec_env()[1].config
    steps = cfg.guidance.pos_step, cfg.guidance.rot_step

    def guide(r, mid, goal):  # traced now: sees a patch
        return guidance.wrist_guidance(r.wrist_mat, r.hinge_axes, mid, goal, *steps)

    guide = jax.jit(guide)
    r = jax.tree.map(jnp.asarray, run["readout0"])
    mid = r.midpoint_sites.mean(0)
    frame = np.asarray(r.wrist_mat, np.float64)
    obj = jax.tree.map(lambda x: jnp.asarray(x[0]), run["objective"])
    # Near: the bias is the midpoint difference itself; far: that direction, 5 cm long.
    for offset in ([0.02, -0.01, 0.015], [0.3, 0.2, -0.1]):
        offset = np.asarray(offset)
        goal = obj._replace(midpoint=mid + jnp.asarray(offset, jnp.float32))
        bias = np.asarray(guide(r, mid, goal))
        d = np.asarray(goal.midpoint - mid, np.float64)
        if np.linalg.norm(d) <= cfg.guidance.pos_step:
            np.testing.assert_allclose(bias[:3], d, atol=1e-5)
        else:
            np.testing.assert_allclose(
                bias[:3], d / np.linalg.norm(d) * cfg.guidance.pos_step, atol=1e-5
            )
    # Rotation: heading tilted by 0.3 rad, roll by 0.25: the hinges' bias turns the hand frame
    # toward the target, by the step limit.
    axis = np.cross(frame[:, 0], [1.0, 0.0, 0.0] if abs(frame[0, 0]) < 0.9 else [0.0, 1.0, 0.0])
    tilt = rodrigues(0.3 * axis / np.linalg.norm(axis))  # about an axis normal to the heading
    heading = tilt @ frame[:, 0]
    roll0 = float(rot.roll_about(jnp.asarray(heading), jnp.asarray(tilt @ frame[:, 1])))
    goal = obj._replace(
        heading=jnp.asarray(heading, jnp.float32),
        roll=jnp.asarray(roll0 + 0.25, jnp.float32),
        midpoint=mid,
    )
    bias = np.asarray(guide(r, mid, goal))
    np.testing.assert_allclose(bias[:3], 0.0, atol=1e-6)
    axes = np.asarray(r.hinge_axes, np.float64)  # rows: world axes of the x, y, z hinges
    turned = rodrigues(axes.T @ bias[3:]) @ frame
    goal_frame = np.asarray(rot.heading_roll_frame(goal.heading, goal.roll), np.float64)

    def angle(a, b):  # rotation angle between two frames
        return np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1))

    before, after = angle(frame, goal_frame), angle(turned, goal_frame)
    step = np.linalg.norm(bias[3:])
    assert step == pytest.approx(cfg.guidance.rot_step, rel=1e-3), step
    # (The step limit is on the hinge angles; the Euler chain's axes are not orthonormal.)
    assert before - after > 0.5 * cfg.guidance.rot_step, (before, after)
    assert np.arccos(np.clip(turned[:, 0] @ heading, -1, 1)) < np.arccos(frame[:, 0] @ heading)


# -- tests ------------------------------------------------------------------------------------
@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_reward_weights_and_signs_per_phase(phase):
    """Supp. table "Weights of the Reward Function" with the signs of eqs. 3-6 (docs/design.md
    "Facts and sources"); object velocity in phase free as our documented
    choice (1.5 linear + 0.01 angular, the original code's, not the paper's 0.1)."""
    check_scales(phase)


@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_force_cap_fingertip_weight_clip_and_displacement_limit(phase):
    """lambda = 5 (supp. table), fingertip x4 (the original code), 0.32 m displacement
    (the original code), the 10 cm distance clip (ours, docs/design.md "Rewards")."""
    check_constants(phase)


def test_an_env_step_reward_is_the_weighted_sum_of_its_terms(run):
    """Eq. 2 r = r_goal + r_grasp, i.e. sum over terms of weight x term, on a real native step
    (phase free; world 0 touches the box, so the contact and force terms are non-zero), with
    the weights written here, not read back from the config."""
    f = run["features"]
    assert f.contact_graspable[0].sum() > 0 and run["terms"]["force_graspable"][0] > 0
    assert (run["step"].metrics["unstable"] == 0).all()
    check_step_reward(run, "free")


def test_term_definitions(run):
    """Eqs. 4-6 and r_c, r_f, r_reg of sec. 3, with our normalisation (docs/design.md
    "Rewards"), on constructed features."""
    env, genv = spec_env()
    check_term_definitions(env_with(genv.config))


@pytest.mark.parametrize("phase", ["fixed", "free"])
def test_reward_directions(phase):
    """Eqs. 3-6: which way each quantity moves the total reward (constructed features)."""
    check_directions(phase)


def test_guidance_biases_the_wrist_toward_the_objective(run):
    """Sec. 3 "Objective-driven hand guidance": midpoint difference as the slides' bias, a
    rotation toward the target heading and roll as the hinges' (our step limits)."""
    check_guidance(run)
