"""The env's `ml_collections.ConfigDict` (grouped), the per-phase reward weights (the paper's
and the original code's: docs/design.md "Facts and sources") and the episode length. A run's
config holds these settings under ``env`` (`graspxl_jax.config`), which also reads stored
ones back."""

from __future__ import annotations

from ml_collections import config_dict

PHASES = ("fixed", "free")

# MuJoCo `impratio` of the stepped model. 10 (Menagerie's Shadow hand's choice, "for better
# noslip"): the PD baseline lifts 54 % of the non-flat validation trials at 10, 41 % at 1 and
# 46 % at 30 (docs/design.md, Physics).
IMPRATIO = 10.0

# Reward weights, phase `fixed` -> phase `free` (the original's curriculum; see docs/design.md).
# Object velocity and spin: the original code's split (linear 1.5, angular 0.01), not the paper's
# 0.1 on both, which made spin the largest penalty of phase `free` (docs/training.md).
REWARD_SCALES = {
    "fixed": dict(
        contact_graspable=1.0,
        contact_non_graspable=-1.0,
        force_graspable=0.3,
        force_non_graspable=-0.15,
        distance_graspable=-0.3,
        distance_non_graspable=0.06,
        heading=-1.0,
        rotation=-1.0,
        midpoint=-10.0,
        hand_velocity=-0.001,
        object_velocity=0.0,
        object_spin=0.0,
        anatomy=-0.2,
        displacement=-10.0,
        lift=0.0,
    ),
    "free": dict(
        contact_graspable=1.0,
        contact_non_graspable=-1.0,
        force_graspable=0.5,
        force_non_graspable=-0.25,
        distance_graspable=-0.3,
        distance_non_graspable=0.06,
        heading=-0.01,
        rotation=-0.01,
        midpoint=-10.0,
        hand_velocity=-0.001,
        object_velocity=-1.5,
        object_spin=-0.01,
        anatomy=-0.1,
        displacement=-10.0,
        lift=0.0,
    ),
}


def default_config(phase: str = "fixed") -> config_dict.ConfigDict:
    """Env settings in groups; override with dotted keys, e.g. ``cfg.reward.scales.midpoint``.

    Groups: ``episode`` (timing, start, termination), ``physics``, ``randomize`` (per-episode
    factors on the object's mass and friction), ``action`` (the residual's
    scale and frame), ``guidance`` (wrist and finger), ``observation``, ``reward`` (weights per
    term and the terms' caps), ``success``, ``plan`` (the grasp plan's part of the action,
    `graspxl_jax.env.plan`), ``objective`` (the sampling heuristics). A command's ``--set``
    addresses them as ``env.<group>.<key>`` of the run config (`graspxl_jax.config`).

    Args:
      phase: ``"fixed"`` (object immovable, goal-heavy weights) or ``"free"``.
    """
    if phase not in PHASES:
        raise ValueError(f"phase must be one of {PHASES}, got {phase!r}")
    cfg = config_dict.ConfigDict()
    cfg.phase = phase

    e = cfg.episode = config_dict.ConfigDict()
    e.ctrl_dt = 0.01  # control step (s); physics step comes from the scene (5 ms)
    e.grasp_steps = 100
    e.hold_steps = 30
    e.lift_steps = 0  # after hold, the target rises (phase `free` only; evaluation: 50)
    e.lift_height = 0.2  # m, midpoint target rise over the lift steps
    e.start_distance = 0.3  # m, wrist start from the target midpoint along -heading
    e.displacement_limit = 0.32  # m, phase `free`: object moved further ends the episode

    ph = cfg.physics = config_dict.ConfigDict()
    # MuJoCo `impratio`, set on the model the env steps whatever the scene's: MuJoCo's soft
    # friction lets a held object creep out of the grip (see `IMPRATIO`).
    ph.impratio = IMPRATIO
    ph.max_velocity = 100.0  # |qvel| beyond this counts as a physics blow-up

    # Per-episode factors on the object (`graspxl_jax.env.randomize`): its mass and inertia
    # (log-uniform in [mass_low, mass_high]) and its pieces' sliding friction (uniform in
    # [friction_low, friction_high]). All 1: off, and the episode draws nothing.
    rz = cfg.randomize = config_dict.ConfigDict()
    rz.mass_low = rz.mass_high = 1.0
    rz.friction_low = rz.friction_high = 1.0

    a = cfg.action = config_dict.ConfigDict()
    a.wrist_std = 0.005  # wrist PD-target offset per unit action, this step only (m, rad)
    a.finger_std = 0.015  # rad, finger PD-target change per unit action (accumulates)
    # Frame of the wrist slides' residual: "hand" (x along the palm normal, as the
    # observation's vectors) or "world" (the slides' own axes; older runs).
    a.wrist_frame = "hand"

    g = cfg.guidance = config_dict.ConfigDict()
    g.wrist = True  # objective-driven wrist guidance (ablation: False)
    g.pos_step = 0.05  # m, max guidance bias per control step (~1 m/s far away)
    g.rot_step = 0.1  # rad
    # Wrist target this far (m) past the guidance's along the palm normal, as the PD
    # baseline's `press`: MANO's guidance alone lifts 54.0 % of the validation trials at 15 mm,
    # 46.7 % at 5 mm (docs/evaluation.md).
    g.press = 0.015
    # Finger guidance: once the midpoint is within `close_distance` of the target (or from
    # `close_latest` of the grasp steps on), a reference pose moves `finger_step` per step
    # toward a closed grasp (each flexion joint `closure` of its range from the near end); the
    # finger PD targets are that reference plus the policy's accumulated residual, so a policy
    # acting 0 is the PD baseline's grasp. Off (False): the residual alone, as the paper.
    g.fingers = True
    g.finger_step = 0.03  # rad per control step
    g.closure = 0.8
    g.close_distance = 0.03  # m
    g.close_latest = 0.8  # fraction of grasp_steps
    # The lift's rise: "linear" (a step change of speed at its start and end, as the paper), or
    # "smooth" (smoothstep: speed from 0 and back to 0, the same height at the same step count).
    # Smooth leaves success as it is and takes the midpoint error of the final step 0.7-0.8 cm
    # lower (MANO, Shadow, Allegro shipped policies on validation; docs/evaluation.md).
    g.lift_profile = "linear"

    cfg.observation = config_dict.ConfigDict()
    cfg.observation.distance_features = True  # nearest-point vectors (ablation: False)

    r = cfg.reward = config_dict.ConfigDict()
    r.scales = config_dict.ConfigDict(REWARD_SCALES[phase])
    r.force_cap = 5.0  # lambda: forces capped at lambda * object weight
    r.fingertip_weight = 4.0  # distance-term weight of fingertip links (the original's x4)
    r.distance_clip = 0.1  # m, distance terms saturate beyond this
    # The object-velocity and spin penalties saturate at these speeds (m/s, rad/s; 0: no cap):
    # uncapped, a thin object struck by the closing fingers spins at up to ~130 rad/s for a
    # step, and the spin term's episode sums have a std of 98 (the contact term's: 25).
    r.object_speed_cap = 0.0
    r.object_spin_cap = 0.0

    cfg.success = config_dict.ConfigDict()
    cfg.success.lift = 0.1  # m, the object's rise
    cfg.success.midpoint = 0.1  # m, the midpoint's distance from its target

    # The grasp plan (`graspxl_jax.env.plan`): off, the action is the residual alone.
    pl = cfg.plan = config_dict.ConfigDict()
    pl.enabled = False
    pl.mid_scale = 0.02  # m per unit, the guidance's midpoint target in the goal's hand frame
    pl.rot_scale = 0.2  # rad per unit, the guidance's target frame
    pl.closure_scale = 0.25  # fraction of each closing joint's span per unit
    pl.press_scale = 0.01  # m per unit
    pl.grid = 6  # plan observation: G^3 occupancy cells ...
    pl.grid_size = 0.02  # ... of this size (m): a 12 cm cube around the target midpoint
    # The plan episode's reward (`PlanEnv`): success (1/0) plus these times the final contact
    # ratio, midpoint error (m) and heading error (rad); an episode whose physics blew up gets
    # `reward_unstable` instead (scored as the others, its NaN errors would read as none).
    pl.reward_contact = 0.2
    pl.reward_midpoint = -5.0
    pl.reward_heading = -0.5
    pl.reward_unstable = -1.0

    o = cfg.objective = config_dict.ConfigDict()
    o.max_width = 0.12  # m, graspable width across the hand (12 cm rule)
    o.candidates = 64  # objective samples tried per reset (first valid kept)
    o.toward_centroid = 0.01  # m, midpoint moved toward the graspable centroid
    o.min_clearance = 0.005  # m, open hand above the table at start and target
    cfg.lock()
    return cfg


def check_config(cfg: config_dict.ConfigDict) -> config_dict.ConfigDict:
    """``cfg`` once its values that no type check catches are checked.

    Raises:
      ValueError: ``action.wrist_frame`` not ``hand`` / ``world``; ``guidance.lift_profile``
        not ``linear`` / ``smooth``; a ``randomize`` range with low > high or a factor <= 0.
    """
    frame = cfg.action.wrist_frame
    if frame not in ("hand", "world"):
        raise ValueError(f"action.wrist_frame must be 'hand' or 'world', got {frame!r}")
    profile = cfg.guidance.lift_profile
    if profile not in ("linear", "smooth"):
        raise ValueError(f"guidance.lift_profile must be 'linear' or 'smooth', got {profile!r}")
    for name in ("mass", "friction"):
        low, high = cfg.randomize[f"{name}_low"], cfg.randomize[f"{name}_high"]
        if not 0 < low <= high:
            raise ValueError(f"randomize.{name}_low/high: need 0 < low <= high, got {low}, {high}")
    return cfg


def episode_steps(cfg: config_dict.ConfigDict, with_lift: bool | None = None) -> int:
    """Control steps of one episode: grasp + hold (+ lift).

    Args:
      cfg: env config.
      with_lift: count the lift steps; None: in phase `free` only (the env lifts only there).
    """
    e = cfg.episode
    if with_lift is None:
        with_lift = cfg.phase == "free"
    return int(e.grasp_steps + e.hold_steps + (e.lift_steps if with_lift else 0))
