"""The Faive Hand P0, modelled in code from its public kinematics, with capsule collision.

Written from the kinematics of the public Faive P0 MJCF (srl-ethz/faive_gym_oss, Apache-2.0):
joint anchors, axes, ranges, the rolling-joint pairs, the distal coupling, actuator gains and the
link masses are that model's, re-expressed in the canonical hand frame; the collision capsules
and the palm box are fitted by us to its meshes (which we do not use).

Frame: the canonical hand frame of ``graspxl_jax.hands.spec``. The public model has the fingers
along +y and the palm facing -z with the thumb at -x; here canonical (x, y, z) =
(-z, -x, +y) of that model, and the origin is the centre of the palm's proximal face, where the
palm meets the motor base (the base, a 2.7 kg housing, is not modelled). With it the thumb lies
on **+y**, the middle knuckle 7 degrees dorsal of +z, and every finger flexes toward +x.

Kinematics (30 hinges, 11 actuated, 19 joint equalities):
  thumb: ``root2thumb_base`` (opposition, [0, 2.27]) and ``thumb_base2pp`` ([-1.66, 1.05]) are
    plain hinges; its PIP and DIP are rolling joints.
  fingers (index, middle, ring, pinky): MCP, PIP and DIP are all rolling joints.
  A rolling joint is two parallel hinges at the two contact-circle centres, ``<name>_virt`` (on
  a massless body) and ``<name>``, kept equal by an equality; the joint bends twice the
  commanded angle. The DIP pair follows the PIP: ``<f>_mp2dp_virt = 0.71 <f>_pp2mp`` (the public
  model's linear fit of its tendon linkage). Actuated joints: ``root2thumb_base``,
  ``thumb_base2pp``, ``thumb_pp2mp`` and per finger ``root2<f>_pp``, ``<f>_pp2mp``.
  Joint ranges (rad): MCP [0, 0.83], PIP [0, 0.96], DIP [0, 0.68] per hinge of each pair.
Actuators: position, kp 1 (thumb base joints), 2 (MCPs), 4 (PIPs, which also move the DIPs),
force range +-1 N m, joint damping 0.05 and armature 0.001, as in the public model.
Collision: ``graspxl_jax.hands.mano``'s contact bits (``contype=2, conaffinity=1``: the hand never
collides with itself). Sites: ``<finger>_tip`` at the centre of each distal capsule's end cap,
and ``middle_j3`` at the middle finger's DIP (third joint), midway between its two hinges.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from graspxl_jax.hands.mano import HAND_CONAFFINITY, HAND_CONTYPE
from graspxl_jax.hands.spec import HandSpec

FINGERS = ("index", "middle", "ring", "pinky")
TIP_ORDER = ("thumb", *FINGERS)
MCP_RANGE, PIP_RANGE, DIP_RANGE = (0.0, 0.83), (0.0, 0.96), (0.0, 0.68)
DIP_COUPLING = 0.71  # <f>_mp2dp_virt = DIP_COUPLING * <f>_pp2mp
JOINT_DAMPING = 0.05  # N m s/rad
JOINT_ARMATURE = 0.001  # kg m^2
FORCE_LIMIT = 1.0  # N m
VIRTUAL_MASS = 0.001  # kg, the bodies between the two hinges of a rolling joint
PALM_MASS = 0.137  # kg
PALM_LO = np.array([-12.0, -50.5, 0.0]) * 1e-3  # palm box corners, m
PALM_HI = np.array([16.0, 26.5, 85.0]) * 1e-3  # z: up to the knuckles
DIP_REACH = 0.0224  # m, distal bone length from the DIP hinge to the fingertip surface
THUMB_DIP_REACH = 0.0240
# Capsule radii (m).
R_THUMB = {"base": 0.011, "pp": 0.0095, "mp": 0.009, "dp": 0.0085}
R_FINGER = {"pp": 0.0105, "mp": 0.0095, "dp": 0.0085}
# Link masses (kg) of the public model.
THUMB_MASS = {"base": 0.0026, "pp": 0.0084, "mp": 0.0056, "dp": 0.0040}
FINGER_MASS = {
    "index": (0.0091, 0.0048, 0.0039),
    "middle": (0.0104, 0.0054, 0.0039),
    "ring": (0.0091, 0.0048, 0.0039),
    "pinky": (0.0084, 0.0045, 0.0039),
}

# Hinge anchors (mm, canonical frame) and unit axes.
THUMB_BASE = (
    ("root2thumb_base", (16.3, 23.9, 25.6), (0.6489, -0.2972, -0.7004), (0.0, 2.27)),
    ("thumb_base2pp", (20.3, 38.2, 23.3), (-0.7118, 0.0882, -0.6969), (-1.66, 1.05)),
)
THUMB_AXIS = (0.9546, -0.2844, -0.0886)
THUMB_ANCHORS = ((27.9, 73.4, 11.3), (31.1, 84.8, 9.1), (38.3, 109.8, 4.4), (40.7, 118.4, 2.8))
FINGER_AXES = {
    "index": (0.0905, 0.9904, -0.1042),
    "middle": (0.0, 1.0, 0.0),
    "ring": (-0.0905, 0.9904, 0.1042),
    "pinky": (-0.2142, 0.9510, 0.2231),
}
FINGER_ANCHORS = {  # MCP virt, MCP, PIP virt, PIP, DIP virt, DIP
    "index": (
        (-7.9, 23.8, 79.4),
        (-10.1, 25.9, 97.2),
        (-13.8, 29.4, 127.8),
        (-15.2, 30.8, 139.6),
        (-18.0, 33.5, 162.8),
        (-19.1, 34.5, 171.6),
    ),
    "middle": (
        (-9.7, 0.0, 81.6),
        (-11.9, 0.0, 99.5),
        (-16.1, 0.0, 134.2),
        (-17.6, 0.0, 146.1),
        (-20.7, 0.0, 171.4),
        (-21.8, 0.0, 180.4),
    ),
    "ring": (
        (-8.2, -23.6, 76.5),
        (-10.4, -25.7, 94.2),
        (-14.1, -29.2, 124.8),
        (-15.5, -30.6, 136.6),
        (-18.3, -33.3, 159.8),
        (-19.4, -34.3, 168.7),
    ),
    "pinky": (
        (-3.2, -46.7, 65.9),
        (-5.0, -51.2, 83.2),
        (-7.8, -57.9, 109.2),
        (-9.0, -60.9, 120.8),
        (-11.0, -65.7, 139.5),
        (-12.0, -68.0, 148.2),
    ),
}

OPEN_POSE = (
    ("root2thumb_base", 1.0),
    ("thumb_base2pp", -0.3),
    ("thumb_pp2mp_virt", 0.1),
    ("thumb_pp2mp", 0.1),
    ("thumb_mp2dp_virt", 0.071),
    ("thumb_mp2dp", 0.071),
)


@dataclasses.dataclass(frozen=True)
class _Link:
    """One body of a finger chain: its hinge, and optionally a capsule from the hinge to ``end``."""

    name: str
    joint: str
    anchor: np.ndarray  # (3,) m, canonical frame
    axis: tuple[float, float, float]
    joint_range: tuple[float, float]
    end: np.ndarray | None = None  # (3,) capsule end-cap centre, m; None: massless, no geom
    radius: float = 0.0
    mass: float = VIRTUAL_MASS


def build_faive() -> mujoco.MjSpec:
    """Bare Faive P0 right hand (see the module docstring).

    Returns:
      A bare hand spec in the canonical frame: 30 hinges, 19 joint equalities, 11 position
      actuators, sites ``<finger>_tip`` and ``middle_j3``.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "faive"
    spec.compiler.degree = False
    palm = spec.worldbody.add_body(name="palm")
    palm.add_geom(
        name="palm_col",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(PALM_LO + PALM_HI) / 2,
        size=(PALM_HI - PALM_LO) / 2,
        mass=PALM_MASS,
        contype=HAND_CONTYPE,
        conaffinity=HAND_CONAFFINITY,
    )
    chains = {"thumb": _thumb_links(), **{f: _finger_links(f) for f in FINGERS}}
    for finger, links in chains.items():
        tip = _add_chain(palm, links)
        tip.add_site(name=f"{finger}_tip", pos=links[-1].end - links[-1].anchor, size=[0.004, 0, 0])
    middle = chains["middle"]
    dip_virt = spec.body("middle_dp_virt")
    dip_virt.add_site(
        name="middle_j3", pos=(middle[-1].anchor - middle[-2].anchor) / 2, size=[0.004, 0, 0]
    )
    for body1, body2 in _rolling_neighbours(chains):
        spec.add_exclude(bodyname1=body1, bodyname2=body2)
    for joint, independent, coef in _couplings():
        spec.add_equality(
            name=f"couple_{joint}",
            type=mujoco.mjtEq.mjEQ_JOINT,
            objtype=mujoco.mjtObj.mjOBJ_JOINT,
            name1=joint,
            name2=independent,
            data=[0.0, coef] + [0.0] * 10,  # polycoef: joint1 = coef * joint2
        )
    for joint, kp in _actuated():
        act = spec.add_actuator(
            name=f"act_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=kp)
        act.ctrlrange = spec.joint(joint).range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-FORCE_LIMIT, FORCE_LIMIT]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def _thumb_links() -> list[_Link]:
    """Thumb: base, proximal, (virt) middle, (virt) distal links."""
    (j0, a0, x0, r0), (j1, a1, x1, r1) = THUMB_BASE
    a0, a1 = _m(a0), _m(a1)
    p_v, p, d_v, d = (_m(a) for a in THUMB_ANCHORS)
    dp_dir = _unit(d - p)
    t_end = d + (THUMB_DIP_REACH - R_THUMB["dp"]) * dp_dir
    return [
        _Link("thumb_base", j0, a0, x0, r0, a1, R_THUMB["base"], THUMB_MASS["base"]),
        _Link("thumb_pp", j1, a1, x1, r1, p_v, R_THUMB["pp"], THUMB_MASS["pp"]),
        _Link("thumb_mp_virt", "thumb_pp2mp_virt", p_v, THUMB_AXIS, PIP_RANGE),
        _Link(
            "thumb_mp",
            "thumb_pp2mp",
            p,
            THUMB_AXIS,
            PIP_RANGE,
            d_v,
            R_THUMB["mp"],
            THUMB_MASS["mp"],
        ),
        _Link("thumb_dp_virt", "thumb_mp2dp_virt", d_v, THUMB_AXIS, DIP_RANGE),
        _Link(
            "thumb_dp",
            "thumb_mp2dp",
            d,
            THUMB_AXIS,
            DIP_RANGE,
            t_end,
            R_THUMB["dp"],
            THUMB_MASS["dp"],
        ),
    ]


def _finger_links(f: str) -> list[_Link]:
    """A finger: (virt) proximal, (virt) middle, (virt) distal links, all on rolling joints."""
    m_v, m, p_v, p, d_v, d = (_m(a) for a in FINGER_ANCHORS[f])
    axis = FINGER_AXES[f]
    t_end = d + (DIP_REACH - R_FINGER["dp"]) * _unit(d - p)
    pp, mp, dp = FINGER_MASS[f]
    r = R_FINGER
    return [
        _Link(f"{f}_pp_virt", f"root2{f}_pp_virt", m_v, axis, MCP_RANGE),
        _Link(f"{f}_pp", f"root2{f}_pp", m, axis, MCP_RANGE, p_v, r["pp"], pp),
        _Link(f"{f}_mp_virt", f"{f}_pp2mp_virt", p_v, axis, PIP_RANGE),
        _Link(f"{f}_mp", f"{f}_pp2mp", p, axis, PIP_RANGE, d_v, r["mp"], mp),
        _Link(f"{f}_dp_virt", f"{f}_mp2dp_virt", d_v, axis, DIP_RANGE),
        _Link(f"{f}_dp", f"{f}_mp2dp", d, axis, DIP_RANGE, t_end, r["dp"], dp),
    ]


def _add_chain(palm: mujoco.MjsBody, links: list[_Link]) -> mujoco.MjsBody:
    """Add a serial chain of links under ``palm`` (frames stay aligned with the palm's).

    Returns:
      The last body of the chain.
    """
    parent, parent_pos = palm, np.zeros(3)
    for link in links:
        body = parent.add_body(name=link.name, pos=link.anchor - parent_pos)
        body.add_joint(
            name=link.joint,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=link.axis,
            range=link.joint_range,
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=JOINT_DAMPING,
            armature=JOINT_ARMATURE,
        )
        if link.end is None:
            body.explicitinertial = True
            body.ipos = np.zeros(3)  # unset (NaN), the compiler takes the body's `pos`
            body.mass = link.mass
            body.inertia = [4e-10, 4e-10, 3e-10]
        else:
            body.add_geom(
                name=f"{link.name}_col",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=np.concatenate([np.zeros(3), link.end - link.anchor]),
                size=[link.radius, 0, 0],
                mass=link.mass,
                contype=HAND_CONTYPE,
                conaffinity=HAND_CONAFFINITY,
            )
        parent, parent_pos = body, link.anchor
    return parent


def _rolling_neighbours(chains: dict[str, list[_Link]]) -> list[tuple[str, str]]:
    """Body pairs on either side of a rolling joint's massless body (palm included)."""
    pairs = []
    for links in chains.values():
        names = ["palm"] + [link.name for link in links]
        for i, link in enumerate(links):
            if link.end is None:  # names[i] is this link's parent, names[i + 2] its child
                pairs.append((names[i], names[i + 2]))
    return pairs


def _couplings() -> list[tuple[str, str, float]]:
    """(dependent joint, independent joint, coefficient) of every joint equality."""
    pairs = [
        ("thumb_pp2mp_virt", "thumb_pp2mp", 1.0),
        ("thumb_mp2dp_virt", "thumb_pp2mp", DIP_COUPLING),
        ("thumb_mp2dp", "thumb_mp2dp_virt", 1.0),
    ]
    for f in FINGERS:
        pairs += [
            (f"root2{f}_pp_virt", f"root2{f}_pp", 1.0),
            (f"{f}_pp2mp_virt", f"{f}_pp2mp", 1.0),
            (f"{f}_mp2dp_virt", f"{f}_pp2mp", DIP_COUPLING),
            (f"{f}_mp2dp", f"{f}_mp2dp_virt", 1.0),
        ]
    return pairs


def _actuated() -> list[tuple[str, float]]:
    """(actuated joint, kp in N m/rad), thumb first."""
    joints = [("root2thumb_base", 1.0), ("thumb_base2pp", 1.0), ("thumb_pp2mp", 4.0)]
    for f in FINGERS:
        joints += [(f"root2{f}_pp", 2.0), (f"{f}_pp2mp", 4.0)]
    return joints


def _m(mm: tuple[float, float, float]) -> np.ndarray:
    return np.array(mm) * 1e-3


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


FAIVE = HandSpec(
    name="faive",
    source="graspxl_jax MJCF written from the Faive P0 public model (srl-ethz/faive_gym_oss)",
    licence="Apache-2.0",
    build=build_faive,
    links=("palm", "thumb_base", "thumb_pp", "thumb_mp", "thumb_dp")
    + tuple(f"{f}_{p}" for f in FINGERS for p in ("pp", "mp", "dp")),
    fingertips=tuple(f"{f}_tip" for f in TIP_ORDER),
    midpoint_sites=("thumb_tip", "middle_j3"),
    open_pose=OPEN_POSE,
    # At 4, 10 of 40 PD trials on knives and scissors blew up (13 succeeded); at 8, none (10).
    solver_iterations=8,
)
