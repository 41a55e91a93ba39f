"""Our MANO-topology right hand, built in code from human anthropometry (no MANO data needed).

Topology (MANO's): a root ``palm`` body and 5 fingers x 3 links = 16 bodies. Every finger joint
is 3 hinges in one body, applied in the order flexion, abduction, twist (``index1_flex``,
``index1_abd``, ``index1_twist``, ...), so the hand has 45 finger DoF, each driven by a position
actuator (``act_<joint>``, ctrlrange = joint range). Bodies follow MANO's joint order: 0 wrist
(``palm``); 1-3 ``index1..3``; 4-6 ``middle1..3``; 7-9 ``little1..3``; 10-12 ``ring1..3``;
13-15 ``thumb1..3`` (thumb1 sits at the carpometacarpal joint and carries the metacarpal).

Frame: the canonical hand frame of ``graspxl_jax.hands.spec`` (origin at the wrist, +x out of
the palm, +z along the fingers, +y = z x x). For a right hand this puts the thumb on the **+y**
side (palm facing away from you, fingers up: the thumb points left, and with x forward and z up,
+y is left). Each link's own frame has z along its bone and x toward its pad, so for every joint
positive flexion curls the link toward its pad and positive abduction turns it toward its +y
(for the fingers: toward the thumb; for the thumb CMC: palmar abduction, out of the palm plane).

Collision: capsules for the 15 phalanges (the thumb metacarpal included) and one box for the
palm. Contact bits: every hand geom has ``contype=2, conaffinity=1`` (``HAND_CONTYPE``,
``HAND_CONAFFINITY``). MuJoCo pairs two geoms when ``contype_a & conaffinity_b`` or
``contype_b & conaffinity_a`` is non-zero, so hand-hand pairs (2 & 1) never collide, while a geom
the hand must touch (an object, a table) needs bit 1 in its ``contype`` or bit 2 in its
``conaffinity``; e.g. objects ``contype=1, conaffinity=3`` touch the hand and each other.

Link lengths are fractions of hand length (HL = 0.19 m) from Buchholz, Armstrong & Goldstein
(1992), "Anthropometric data for describing the kinematics of the human hand", Ergonomics 35(3):
261-273; the wrist-to-MCP lengths use their metacarpal fractions:
  thumb   metacarpal 0.251, proximal 0.196, distal 0.158
  index   metacarpal 0.374, proximal 0.265, middle 0.143, distal 0.097
  middle  metacarpal 0.373, proximal 0.277, middle 0.170, distal 0.108
  ring    metacarpal 0.336, proximal 0.259, middle 0.165, distal 0.107
  little  metacarpal 0.295, proximal 0.206, middle 0.117, distal 0.093
Knuckle spacing (index +21 mm, middle 0, ring -19 mm, little -38 mm in y), the thumb CMC position
and splay, capsule radii (8-11 mm proximal, 6.5-8.5 mm distal) and the palm box are our choices.

Joint ranges (degrees; flexion upper limits are the mean active flexion of Hume et al. (1990),
"Functional range of motion of the joints of the hand", J Hand Surg Am 15(2): 240-243; extension
limits are the AAOS normal values, Greene & Heckman (1994), "The Clinical Measurement of Joint
Motion", AAOS):
  finger MCP (x1)  flex [-45, 100]  abd [-20, 20]  twist [-10, 10]
  finger PIP (x2)  flex [  0, 105]  abd [ -5,  5]  twist [ -5,  5]
  finger DIP (x3)  flex [-10,  85]  abd [ -5,  5]  twist [ -5,  5]
  thumb CMC (t1)   flex [-20,  45]  abd [-10, 70]  twist [-20, 20]
  thumb MCP (t2)   flex [  0,  56]  abd [-10, 10]  twist [-10, 10]
  thumb IP  (t3)   flex [-20,  73]  abd [ -5,  5]  twist [ -5,  5]
The abduction and twist ranges of PIP/DIP/IP and all twist ranges are ours (small, to keep
MANO's 3 DoF per joint without unanatomical motion); thumb CMC abduction is AAOS palmar
abduction (70); thumb CMC flexion widens AAOS's 15/20 arc toward flexion (our CMC has no saddle
coupling and its zero is MANO's flat, splayed thumb).

Actuation: position actuators with kp 4 / 2.5 / 1.5 N m/rad at levels 1 / 2 / 3 (thumb CMC 5),
each joint given armature ``kp / OMEGA**2`` and actuator damping ``kv = 2 kp / OMEGA``
(critically damped, natural frequency ``OMEGA`` = 40 rad/s: settled in ~0.15 s), so
the PD loop is stable at the scene's 5 ms implicitfast step whatever the link inertia
(40 rad/s x 5 ms = 0.2, far inside explicit stiffness's limit of 2).
Mass: 1100 kg/m^3 phalanges plus a 0.25 kg palm, about 0.4 kg in all.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from graspxl_jax.hands.spec import HandSpec

HAND_LENGTH = 0.19  # m
HAND_CONTYPE = 2
HAND_CONAFFINITY = 1
OMEGA = 40.0  # rad/s, PD natural frequency with the joint armature
FINGERS = ("index", "middle", "little", "ring", "thumb")  # MANO order, joints 1-3, 4-6, ...
TIP_ORDER = ("thumb", "index", "middle", "ring", "little")
DOFS = ("flex", "abd", "twist")
# Hinge axes in the link frame: flexion toward the pad (+x), abduction toward +y, twist.
DOF_AXES = ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
LINKS = ("palm",) + tuple(f"{f}{k}" for f in FINGERS for k in (1, 2, 3))
TISSUE_DENSITY = 1100.0  # kg/m^3
PALM_MASS = 0.25  # kg
THUMB_PAD = np.array([0.6, -0.8, 0.0])  # thumb pad faces the palm's ulnar side and out of it

# Buchholz et al. (1992) segment lengths / hand length: metacarpal, proximal, middle, distal.
_BUCHHOLZ = {
    "thumb": (0.251, 0.196, 0.158),
    "index": (0.374, 0.265, 0.143, 0.097),
    "middle": (0.373, 0.277, 0.170, 0.108),
    "ring": (0.336, 0.259, 0.165, 0.107),
    "little": (0.295, 0.206, 0.117, 0.093),
}
_KNUCKLE_Y = {"index": 0.021, "middle": 0.0, "ring": -0.019, "little": -0.038}  # m
_THUMB_CMC = np.array([0.010, 0.019, 0.020])  # m
_THUMB_DIR = np.array([0.30, 0.50, 0.81])  # splayed 32 deg in the palm plane, a little palmar
_RADII = {  # m, links 1-3
    "thumb": (0.0110, 0.0095, 0.0085),
    "index": (0.0095, 0.0085, 0.0075),
    "middle": (0.0095, 0.0085, 0.0075),
    "ring": (0.0090, 0.0080, 0.0070),
    "little": (0.0080, 0.0072, 0.0065),
}
_PALM_CENTER = np.array([0.0, -0.007, 0.031])
_PALM_HALF = np.array([0.014, 0.037, 0.031])

# Joint ranges in degrees per (flex, abd, twist); see the module docstring for the sources.
_FINGER_RANGES = (
    ((-45, 100), (-20, 20), (-10, 10)),
    ((0, 105), (-5, 5), (-5, 5)),
    ((-10, 85), (-5, 5), (-5, 5)),
)
_THUMB_RANGES = (
    ((-20, 45), (-10, 70), (-20, 20)),
    ((0, 56), (-10, 10), (-10, 10)),
    ((-20, 73), (-5, 5), (-5, 5)),
)
_KP = (4.0, 2.5, 1.5)  # N m/rad per level
_KP_THUMB_CMC = 5.0

OPEN_POSE = (
    ("index1_flex", 0.15),
    ("index1_abd", 0.08),
    ("index2_flex", 0.15),
    ("index3_flex", 0.10),
    ("middle1_flex", 0.15),
    ("middle2_flex", 0.15),
    ("middle3_flex", 0.10),
    ("ring1_flex", 0.15),
    ("ring1_abd", -0.06),
    ("ring2_flex", 0.15),
    ("ring3_flex", 0.10),
    ("little1_flex", 0.15),
    ("little1_abd", -0.15),
    ("little2_flex", 0.15),
    ("little3_flex", 0.10),
    ("thumb1_abd", 0.50),
    ("thumb1_flex", 0.10),
    ("thumb2_flex", 0.15),
    ("thumb3_flex", 0.15),
)
# The thumb's closed grasp: opposition, its tip on the closed index and middle fingertips
# (found by least squares on the thumb's five flexion/abduction/twist angles). The range rule
# alone closes the splayed thumb away from the fingers, toward the wrist.
GRASP_POSE = (
    ("thumb1_flex", 0.15),
    ("thumb1_abd", 0.57),
    ("thumb1_twist", -0.34),
    ("thumb2_flex", 0.97),
    ("thumb3_flex", 1.27),
)


@dataclasses.dataclass(frozen=True)
class ManoGeometry:
    """Rest-pose geometry of a MANO-topology hand in the canonical frame (metres).

    Attributes:
      joints: (16, 3) joint centres in MANO order (0 = wrist).
      tips: (5, 3) fingertip surface points, in ``FINGERS`` order (index, middle, little, ring,
        thumb).
      radii: (15,) capsule radius of the link at joint ``j + 1``.
      palm_center: (3,) palm box centre.
      palm_half: (3,) palm box half sizes.
    """

    joints: np.ndarray
    tips: np.ndarray
    radii: np.ndarray
    palm_center: np.ndarray
    palm_half: np.ndarray

    def __post_init__(self):
        shapes = {"joints": (16, 3), "tips": (5, 3), "radii": (15,)}
        shapes |= {"palm_center": (3,), "palm_half": (3,)}
        for key, shape in shapes.items():
            value = getattr(self, key)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"ManoGeometry.{key}: want finite {shape}, got {value.shape}")


def anthropometric_geometry(hand_length: float = HAND_LENGTH) -> ManoGeometry:
    """Flat-hand rest geometry from Buchholz et al. (1992) segment fractions.

    Args:
      hand_length: wrist crease to middle fingertip (m); knuckle spacing, radii and the palm
        scale with it (they are set for 0.19 m).

    Returns:
      The geometry; fingers straight along +z, the thumb splayed in the palm plane.
    """
    s = hand_length / HAND_LENGTH
    joints = np.zeros((16, 3))
    tips = np.zeros((5, 3))
    radii = np.zeros(15)
    for i, finger in enumerate(FINGERS):
        fractions = np.array(_BUCHHOLZ[finger]) * hand_length
        if finger == "thumb":
            base, direction, lengths = _THUMB_CMC * s, _unit(_THUMB_DIR), fractions
        else:
            base = np.array([0.0, _KNUCKLE_Y[finger] * s, fractions[0]])
            direction, lengths = np.array([0.0, 0.0, 1.0]), fractions[1:]
        offsets = np.concatenate([[0.0], np.cumsum(lengths)])
        points = base + offsets[:, None] * direction
        joints[1 + 3 * i : 4 + 3 * i] = points[:3]
        tips[i] = points[3]
        radii[3 * i : 3 * i + 3] = np.array(_RADII[finger]) * s
    return ManoGeometry(joints, tips, radii, _PALM_CENTER * s, _PALM_HALF * s)


def build_mano(hand_length: float = HAND_LENGTH) -> mujoco.MjSpec:
    """Bare MANO-topology right hand from anthropometry (see the module docstring).

    Args:
      hand_length: wrist crease to middle fingertip (m).

    Returns:
      A bare hand spec in the canonical frame: 16 bodies, 45 hinges, 45 position actuators,
      sites ``<finger>_tip`` and ``middle_j3``.
    """
    return build_mano_from_geometry(anthropometric_geometry(hand_length))


def build_mano_from_geometry(geometry: ManoGeometry) -> mujoco.MjSpec:
    """Bare MANO-topology right hand from a rest geometry (anthropometric or from a MANO file).

    Args:
      geometry: joint centres, tips, radii and palm box in the canonical frame.

    Returns:
      A bare hand spec (see ``build_mano``).
    """
    spec = mujoco.MjSpec()
    spec.modelname = "mano"
    spec.compiler.degree = False
    palm = spec.worldbody.add_body(name="palm")
    palm.add_geom(
        name="palm_col",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=geometry.palm_center,
        size=geometry.palm_half,
        mass=PALM_MASS,
        **_collision_bits(),
    )
    for i, finger in enumerate(FINGERS):
        _add_finger(spec, palm, finger, geometry, i)
    return spec


def _add_finger(
    spec: mujoco.MjSpec, palm: mujoco.MjsBody, finger: str, geometry: ManoGeometry, i: int
) -> None:
    """Add one finger's 3 links, 9 hinges, 9 actuators and its sites under ``palm``."""
    points = np.concatenate([geometry.joints[1 + 3 * i : 4 + 3 * i], geometry.tips[i : i + 1]])
    pad = _unit(THUMB_PAD) if finger == "thumb" else np.array([1.0, 0.0, 0.0])
    ranges = _THUMB_RANGES if finger == "thumb" else _FINGER_RANGES
    parent, parent_pos, parent_rot = palm, geometry.joints[0], np.eye(3)
    for level in range(3):
        bone = points[level + 1] - points[level]
        rot = link_frame(bone, pad)
        name = f"{finger}{level + 1}"
        body = parent.add_body(
            name=name,
            pos=parent_rot.T @ (points[level] - parent_pos),
            quat=_mat_to_quat(parent_rot.T @ rot),
        )
        radius = float(geometry.radii[3 * i + level])
        length = float(np.linalg.norm(bone))
        end = max(length - radius, 1e-3) if level == 2 else length
        body.add_geom(
            name=f"{name}_col",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0, 0, end],
            size=[radius, 0, 0],
            density=TISSUE_DENSITY,
            **_collision_bits(),
        )
        kp = _KP_THUMB_CMC if (finger == "thumb" and level == 0) else _KP[level]
        for dof, axis, (lo, hi) in zip(DOFS, DOF_AXES, ranges[level], strict=True):
            _add_hinge(spec, body, f"{name}_{dof}", axis, np.deg2rad([lo, hi]), kp)
        if level == 2:
            body.add_site(name=f"{finger}_tip", pos=[0, 0, end], size=[0.004, 0, 0])
        if finger == "middle" and level == 2:
            body.add_site(name="middle_j3", pos=[0, 0, 0], size=[0.004, 0, 0])
        parent, parent_pos, parent_rot = body, points[level], rot


def _add_hinge(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    name: str,
    axis: tuple[float, float, float],
    joint_range: np.ndarray,
    kp: float,
) -> None:
    """Add a limited hinge and its critically damped position actuator."""
    body.add_joint(
        name=name,
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=axis,
        range=joint_range,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=kp / OMEGA**2,
    )
    act = spec.add_actuator(name=f"act_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, kv=2.0 * kp / OMEGA)
    act.ctrlrange = joint_range
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE


def link_frame(bone: np.ndarray, pad: np.ndarray) -> np.ndarray:
    """Rotation of a link frame: z along the bone, x toward the pad, y = z x x.

    Args:
      bone: (3,) bone vector in the canonical frame.
      pad: (3,) direction the link's pad faces (need not be orthogonal to ``bone``).

    Returns:
      (3, 3) rotation whose columns are the link's x, y, z axes in the canonical frame.
    """
    z = _unit(bone)
    x = _unit(pad - np.dot(pad, z) * z)
    return np.stack([x, np.cross(z, x), z], axis=1)


def _collision_bits() -> dict[str, int]:
    return {"contype": HAND_CONTYPE, "conaffinity": HAND_CONAFFINITY}


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def _mat_to_quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=float).ravel())
    return quat


MANO = HandSpec(
    name="mano",
    source="builtin (graspxl_jax MANO-topology capsule hand)",
    licence="Apache-2.0",
    build=build_mano,
    links=LINKS,
    fingertips=tuple(f"{f}_tip" for f in TIP_ORDER),
    midpoint_sites=("thumb_tip", "middle_j3"),
    open_pose=OPEN_POSE,
    grasp_pose=GRASP_POSE,
    wrist_kp_pos=2000.0,
    wrist_kv_pos=100.0,
    wrist_kp_rot=50.0,
    wrist_kv_rot=2.0,
    anatomy=True,
)
