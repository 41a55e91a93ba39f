"""Hand description (`HandSpec`) and the common floating wrist every hand is mounted on.

Canonical hand frame (every builder must place its bare hand in it):
  origin at the wrist joint centre, +x = palm normal (out of the palm, toward a grasped object),
  +z = finger direction (wrist toward the middle finger's knuckle), +y = z cross x.
With this convention the paper's heading direction ``v`` is the wrist frame's +x axis and the
wrist rotation ``omega`` is the roll about it.

A *bare* hand is an ``mujoco.MjSpec`` whose worldbody holds exactly one body (the hand root,
already posed in the canonical frame), with its finger joints, finger position actuators,
fingertip sites and the two midpoint sites. ``mount_on_wrist`` wraps it in the 6-DoF wrist.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable

import mujoco
import numpy as np

WRIST_JOINTS = ("wrist_tx", "wrist_ty", "wrist_tz", "wrist_rx", "wrist_ry", "wrist_rz")
WRIST_BODY = "wrist"
HAND_PREFIX = "hand/"  # prefix of every name of the bare hand once mounted


@dataclasses.dataclass(frozen=True)
class HandSpec:
    """Everything the scene and env need to know about one hand, by name.

    Attributes:
      name: registry key (``make train HAND=<name>``).
      source: where the model comes from, for humans.
      licence: SPDX-like licence of the model source.
      build: ``build(**kwargs) -> mujoco.MjSpec``: a fresh bare hand (see module docstring).
      links: body names of the L links the policy sees, palm first, then every phalanx.
      fingertips: site names at the fingertips (thumb first).
      midpoint_sites: (thumb tip site, middle finger third-joint site); the hand midpoint is
        their mean.
      open_pose: (joint name, angle) pairs of the open initial pose; joints not listed are 0.
      grasp_pose: (joint name, angle) pairs of the closed grasp the env's finger guidance and
        the PD baseline close to, for joints the range rule of `env.poses.closed_pose`
        gets wrong (a thumb's opposition); used as given, whatever ``closure``. Joints not
        listed follow the range rule.
      wrist_kp_pos, wrist_kv_pos: wrist slide PD gains (N/m, N s/m).
      wrist_kp_rot, wrist_kv_rot: wrist hinge PD gains (N m/rad, N m s/rad).
      wrist_range: translation range of each wrist slide (m), symmetric about 0.
      anatomy: True for the human hand (the anatomy reward applies).
      solver_iterations: constraint solver iterations of the hand's scenes (where
        `SceneConfig.iterations` is None). MJX's Newton solver stops there whether it has
        converged or not; a robot hand squeezing a light or thin object needs more than MANO
        (docs/evaluation.md, "Decisions the evaluation made"; docs/history.md, "The blow-ups were
        the solver stopping short").
    """

    name: str
    source: str
    licence: str
    build: Callable[..., mujoco.MjSpec] = dataclasses.field(compare=False, repr=False)
    links: tuple[str, ...]
    fingertips: tuple[str, ...]
    midpoint_sites: tuple[str, str]
    open_pose: tuple[tuple[str, float], ...] = ()
    grasp_pose: tuple[tuple[str, float], ...] = ()
    wrist_kp_pos: float = 2000.0
    wrist_kv_pos: float = 100.0
    wrist_kp_rot: float = 50.0
    wrist_kv_rot: float = 2.0
    wrist_range: float = 2.0
    anatomy: bool = False
    solver_iterations: int = 4

    def __post_init__(self):
        if len(self.midpoint_sites) != 2:
            raise ValueError(f"{self.name}: midpoint_sites needs two site names")
        if not self.links or not self.fingertips:
            raise ValueError(f"{self.name}: links and fingertips must not be empty")
        if self.solver_iterations < 1:
            raise ValueError(f"{self.name}: solver_iterations must be >= 1")


def hand_id(spec: HandSpec) -> str:
    """Content id of a hand: a hash of its bare MJCF (16 hex digits)."""
    return hashlib.sha256(spec.build().to_xml().encode()).hexdigest()[:16]


def mount_on_wrist(bare: mujoco.MjSpec, hand: HandSpec) -> mujoco.MjSpec:
    """Mount a bare hand on the common 6-DoF wrist (3 slides then 3 hinges, PD actuated).

    Every hand body gets ``gravcomp = 1``: the wrist PD then needs no gravity offset and the
    fingers hold their targets without sagging (the original's m*g/P bias, done exactly).

    Args:
      bare: a fresh bare hand spec from ``hand.build``; it is attached, not copied.
      hand: the hand's description (wrist gains and ranges).

    Returns:
      A new spec: world -> ``wrist`` body (joints ``WRIST_JOINTS``) -> the bare hand, whose names
      all gain ``HAND_PREFIX``. The 6 wrist actuators come first, then the hand's own.
    """
    spec = mujoco.MjSpec()
    spec.modelname = hand.name
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = bare.option.cone
    spec.option.impratio = bare.option.impratio
    wrist = spec.worldbody.add_body(name=WRIST_BODY)
    # A small inertia so the wrist chain is well conditioned; it never collides.
    wrist.add_geom(
        name="wrist_inertia",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.01, 0, 0],
        mass=0.05,
        contype=0,
        conaffinity=0,
        group=3,
    )
    r = hand.wrist_range
    for i, jname in enumerate(WRIST_JOINTS):
        slide = i < 3
        wrist.add_joint(
            name=jname,
            type=mujoco.mjtJoint.mjJNT_SLIDE if slide else mujoco.mjtJoint.mjJNT_HINGE,
            axis=np.eye(3)[i % 3],
            range=[-r, r] if slide else [-2 * np.pi, 2 * np.pi],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE
            if slide
            else mujoco.mjtLimited.mjLIMITED_FALSE,
            armature=0.01 if slide else 0.005,
        )
    for i, jname in enumerate(WRIST_JOINTS):
        slide = i < 3
        kp = hand.wrist_kp_pos if slide else hand.wrist_kp_rot
        kv = hand.wrist_kv_pos if slide else hand.wrist_kv_rot
        act = spec.add_actuator(name=f"act_{jname}", target=jname)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kv)
        if slide:
            act.ctrlrange = [-r, r]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    frame = wrist.add_frame()
    spec.attach(bare, frame=frame, prefix=HAND_PREFIX)
    for b in spec.bodies:
        if b.name != "world":
            b.gravcomp = 1.0
    return spec
