"""The env's `ml_collections.ConfigDict` and the per-phase reward weights (from FACTS.md)."""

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
    ),
}


def default_config(phase: str = "fixed") -> config_dict.ConfigDict:
    """Env settings; override with dotted keys, e.g. ``cfg.reward.scales.midpoint = -5``.

    Args:
      phase: ``"fixed"`` (object immovable, goal-heavy weights) or ``"free"``.
    """
    if phase not in PHASES:
        raise ValueError(f"phase must be one of {PHASES}, got {phase!r}")
    cfg = config_dict.ConfigDict()
    cfg.phase = phase
    cfg.ctrl_dt = 0.01  # control step (s); physics step comes from the scene (5 ms)
    # Friction-to-normal contact stiffness (MuJoCo `impratio`, set on the model the env steps,
    # whatever the scene's): MuJoCo's soft friction lets a held object creep out of the grip.
    cfg.impratio = IMPRATIO
    cfg.grasp_steps = 100
    cfg.hold_steps = 30
    cfg.lift_steps = 0  # after hold, the target rises (phase `free` only; evaluation: 50)
    cfg.lift_height = 0.2  # m, midpoint target rise over the lift steps
    cfg.action_std_wrist = 0.005  # wrist PD-target offset per unit action, this step only (m, rad)
    # Frame of the wrist slides' residual: "hand" (x along the palm normal, as the observation's
    # vectors) or "world" (the slides' own axes; runs made before the ninth session).
    cfg.wrist_action_frame = "hand"
    cfg.action_std_finger = 0.015  # rad, finger PD-target change per unit action (accumulates)
    cfg.guidance = True  # objective-driven wrist guidance (ablation: False)
    cfg.guidance_pos_step = 0.05  # m, max guidance bias per control step (~1 m/s far away)
    cfg.guidance_rot_step = 0.1  # rad
    # Wrist target this far (m) past the guidance's along the palm normal, as the PD baseline's
    # `press`: the midpoint settles that much deeper, the palm on the object's surface. MANO's
    # guidance alone on the validation trials (one checkout): 46.7 % at 5 mm, 54.0 % at 15 mm
    # (15 trials gained, 4 lost), 55.3 % at 25 mm with 9 unstable, 23.3 % at 40 mm.
    cfg.guidance_press = 0.015
    # Finger guidance: once the midpoint is within `close_distance` of the target (or from
    # `close_latest` of the grasp steps on), a reference pose moves `finger_guidance_step` per
    # step toward a closed grasp (each flexion joint `closure` of its range from the near end);
    # the finger PD targets are that reference plus the policy's accumulated residual. A policy
    # acting 0 is then the PD baseline's grasp; off (False): the residual alone, as the paper.
    cfg.finger_guidance = True
    cfg.finger_guidance_step = 0.03  # rad per control step
    cfg.closure = 0.8
    cfg.close_distance = 0.03  # m
    cfg.close_latest = 0.8  # fraction of grasp_steps
    cfg.distance_features = True  # nearest-point vectors (ablation: False)
    cfg.start_distance = 0.3  # m, wrist start from the target midpoint along -heading
    cfg.force_cap = 5.0  # lambda: forces capped at lambda * object weight
    cfg.fingertip_weight = 4.0  # distance-term weight of fingertip links (the original's x4)
    cfg.distance_clip = 0.1  # m, distance terms saturate beyond this
    cfg.displacement_limit = 0.32  # m, phase `free`: object moved further ends the episode
    cfg.max_velocity = 100.0  # |qvel| beyond this counts as a physics blow-up
    # The object-velocity and spin penalties saturate at these speeds (m/s, rad/s; 0: no cap).
    # Uncapped, a thin object struck by the closing fingers spins at up to ~130 rad/s for a
    # step: the spin term's episode sums then have a std of 98 (the contact term's: 25) and
    # single steps of -169, which the value function cannot predict.
    cfg.object_speed_cap = 0.0
    cfg.object_spin_cap = 0.0
    cfg.success_lift = 0.1  # m
    cfg.success_midpoint = 0.1  # m
    cfg.objective = config_dict.ConfigDict()
    cfg.objective.max_width = 0.12  # m, graspable width across the hand (12 cm rule)
    cfg.objective.candidates = 64  # objective samples tried per reset (first valid kept)
    cfg.objective.toward_centroid = 0.01  # m, midpoint moved toward the graspable centroid
    cfg.objective.min_clearance = 0.005  # m, open hand above the table at start and target
    cfg.reward = config_dict.ConfigDict()
    cfg.reward.scales = config_dict.ConfigDict(REWARD_SCALES[phase])
    cfg.lock()
    return cfg


def set_phase(cfg: config_dict.ConfigDict, phase: str) -> config_dict.ConfigDict:
    """A copy of ``cfg`` in ``phase``, with that phase's reward weights."""
    out = config_dict.ConfigDict(cfg.to_dict())
    new = default_config(phase)
    out.phase = phase
    out.reward.scales = new.reward.scales
    out.lock()
    return out
