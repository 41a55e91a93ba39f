"""Scene assembly: a mounted hand, a table and one object slot of P convex pieces.

``MjSpec`` -> ``MjModel`` -> ``mjx.Model`` (jax impl), plus the `SceneIndex`. CPU only; never
imported by jitted code.

Contact scheme (contype / conaffinity bits, set here for every geom so it does not depend on the
hand's own choice): hand ``HAND_BIT`` / ``OBJECT_BIT | TABLE_BIT``; object pieces ``OBJECT_BIT``
/ ``HAND_BIT | TABLE_BIT``; table ``TABLE_BIT`` / ``HAND_BIT | OBJECT_BIT``. A pair collides
when ``contype1 & conaffinity2 or contype2 & conaffinity1``, so hand-object, hand-table and
object-table pairs collide and hand-hand pairs never do. Hand geoms that the bare hand marks as
visual only (contype = conaffinity = 0) stay visual only. With ``hand_table_contact`` off the
hand and the table leave each other's bit out, so only hand-object and object-table collide.

Object slot: a free body whose frame is the object frame (origin at the centre of mass), with
explicit inertia from the asset and P mesh geoms ``object_piece_<i>`` (mesh assets of the same
name). A slot the object does not use holds a 1 cm tetrahedron placed ``unused_offset`` metres
below the object frame (see `docs/design.md`): it is in the model, and in every collision
function MJX runs, but it never comes near the hand or the table.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import mujoco
import numpy as np
from mujoco import mjx
from tqdm import tqdm

from graspxl_jax.errors import SceneError
from graspxl_jax.hands.spec import WRIST_BODY, WRIST_JOINTS, HandSpec, mount_on_wrist
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.scene.index import (
    OBJECT_BODY,
    OBJECT_JOINT,
    TABLE_GEOM,
    SceneIndex,
    build_index,
    piece_name,
)

HAND_BIT = 1
OBJECT_BIT = 2
TABLE_BIT = 4

_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG}
# Unused slot: a small tetrahedron (4 vertices, the least a hull can have).
_UNUSED_HULL = 0.01 * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
# Placeholder object of a scene built without an asset: a 4 cm cube of 100 g.
_PLACEHOLDER_HALF = 0.02
_PLACEHOLDER_MASS = 0.1


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """Scene settings. Lengths in metres, angles in radians.

    Attributes:
      n_pieces: P, object piece slots.
      max_hull_vertices: V, the most hull vertices one piece may have.
      timestep: physics step (s).
      object_friction: sliding friction of every object piece; None takes the asset's own.
        A contact's friction is the larger of its two geoms' (MuJoCo's rule).
      table_friction: sliding friction of the table.
      table_half_size: ``(3,)`` half extents of the table box.
      table_top: height of the table top.
      object_pos: ``(3,)`` initial position of the object frame (qpos0).
      cone: ``"pyramidal"`` or ``"elliptic"`` friction cone.
      solver: ``"newton"`` or ``"cg"`` (conjugate gradient: no Hessian, no factorization).
      iterations: constraint solver iterations; None: the hand's
        (`HandSpec.solver_iterations`).
      ls_iterations: line-search iterations.
      max_contact_points: MJX cap on contacts per condim group (most penetrating kept); -1: none.
      max_geom_pairs: MJX cap on geom pairs per collision function (nearest kept); -1: none.
      frame_offset_pos: distance (m) by which every piece geom is moved off the object frame, and
      frame_offset_rot: angle (rad) by which every piece geom and the object's principal axes are
        turned, so the compiler's static frame flags (``geom_sameframe``, ``body_sameframe``,
        ``body_simple``, ``dof_simplenum``) are the same for every object (see `docs/design.md`).
        Both sit just above MuJoCo's tolerances (~1e-6 m, ~1e-5 rad) and far below the physics.
      unused_offset: distance (m) below the object frame at which unused slots sit.
      object_condim: contact dimensionality of the object pieces (3: sliding friction; 4: and
        torsional; 6: and rolling). A contact takes the larger of its two geoms' (MuJoCo's
        rule), so it sets every hand-object and object-table contact.
      object_torsional: torsional friction (m) of the object pieces (used with condim >= 4;
        the larger of a contact's two geoms' applies).
      hand_solref, hand_solimp: ``solref`` (2) and ``solimp`` (5) of every colliding hand geom;
        ``()``: the hand's own. A contact mixes its two geoms' (``solmix``, equal by default:
        the mean).
      finger_gain: factor on the hand's own position actuators' stiffness (kp) and on their
        force limits where they have them (the wrist's 6 stay as `HandSpec` says).
      hand_box_capsules: every colliding hand box becomes the capsule along its longest side,
        of its larger other half width and its length (a diagnostic of the two engines' box
        collisions: MJX clips box faces, native MuJoCo runs CCD).
      hand_table_contact: the hand collides with the table; False: it passes through it, as
        in the paper's RaiSim scenes (its hand's collision mask leaves the table out), which
        sample headings over the whole sphere, from below the table top too. The object
        always rests on the table.
    """

    n_pieces: int = 8
    max_hull_vertices: int = 32
    timestep: float = 0.005
    object_friction: float | None = 3.0
    table_friction: float = 1.0
    table_half_size: tuple[float, float, float] = (0.4, 0.4, 0.25)
    table_top: float = 0.5
    object_pos: tuple[float, float, float] = (0.0, 0.0, 0.6)
    cone: str = "pyramidal"
    solver: str = "newton"
    iterations: int | None = None
    ls_iterations: int = 8
    max_contact_points: int = 48
    max_geom_pairs: int = -1
    frame_offset_pos: float = 1e-5
    frame_offset_rot: float = 1e-4
    unused_offset: float = 10.0
    object_condim: int = 3
    object_torsional: float = 0.005
    hand_solref: tuple[float, ...] = ()
    hand_solimp: tuple[float, ...] = ()
    finger_gain: float = 1.0
    hand_box_capsules: bool = False
    hand_table_contact: bool = True

    def __post_init__(self):
        if self.n_pieces < 1 or self.max_hull_vertices < 4:
            raise SceneError("n_pieces must be >= 1 and max_hull_vertices >= 4")
        if self.cone not in _CONES:
            raise SceneError(f"cone must be one of {sorted(_CONES)}, got {self.cone!r}")
        if self.solver not in _SOLVERS:
            raise SceneError(f"solver must be one of {sorted(_SOLVERS)}, got {self.solver!r}")
        if self.timestep <= 0:
            raise SceneError(f"timestep must be > 0, got {self.timestep}")
        if self.iterations is not None and self.iterations < 1:
            raise SceneError(f"iterations must be >= 1 or None, got {self.iterations}")
        if self.object_condim not in (1, 3, 4, 6):
            raise SceneError(f"object_condim must be 1, 3, 4 or 6, got {self.object_condim}")
        if len(self.hand_solref) not in (0, 2) or len(self.hand_solimp) not in (0, 5):
            raise SceneError(
                "hand_solref takes 2 values and hand_solimp 5 (or none: the hand's own), got "
                f"{self.hand_solref} and {self.hand_solimp}"
            )
        if self.finger_gain <= 0 or self.object_torsional < 0:
            raise SceneError(
                f"finger_gain must be > 0 and object_torsional >= 0, got {self.finger_gain} "
                f"and {self.object_torsional}"
            )


@dataclasses.dataclass(frozen=True)
class Scene:
    """A compiled scene holding one object.

    Attributes:
      hand: the mounted hand's description.
      config: the scene settings.
      spec: the assembled spec with an empty object slot, never compiled; `with_object` fills a
        copy of it.
      mj_model: the compiled native model.
      mjx_model: ``mjx.put_model(mj_model, impl="jax")``.
      index: names resolved to indices.
      object_name: name of the asset in the slot (``"placeholder"`` when built without one).
    """

    hand: HandSpec
    config: SceneConfig
    spec: mujoco.MjSpec = dataclasses.field(repr=False)
    mj_model: mujoco.MjModel = dataclasses.field(repr=False)
    mjx_model: mjx.Model = dataclasses.field(repr=False)
    index: SceneIndex
    object_name: str

    def with_object(self, asset: ObjectAsset | None) -> Scene:
        """The same scene with ``asset`` in the object slot (a new spec, model and mjx model)."""
        return _compile(self.hand, self.config, self.spec, asset)


def build_scene(
    hand: HandSpec,
    bare: mujoco.MjSpec,
    config: SceneConfig = SceneConfig(),
    asset: ObjectAsset | None = None,
) -> Scene:
    """Build hand (on the 6-DoF wrist) + table + one object slot.

    Args:
      hand: the hand's description.
      bare: a fresh bare hand spec (``hand.build()``); it is consumed (attached).
      config: scene settings.
      asset: the object to put in the slot; None puts a 4 cm, 100 g placeholder cube there.

    Returns:
      The compiled `Scene`.

    Raises:
      SceneError: the asset does not fit the slot (too many pieces or hull vertices, non-positive
        mass or inertia), or a hand name cannot be resolved, or MuJoCo refuses the model.
    """
    spec = mount_on_wrist(bare, hand)
    _set_hand_bits(spec, config)
    _scale_finger_gains(spec, config.finger_gain)
    opt = spec.option
    opt.timestep = config.timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = _CONES[config.cone]
    opt.iterations = hand.solver_iterations if config.iterations is None else config.iterations
    opt.ls_iterations = config.ls_iterations
    opt.solver = _SOLVERS[config.solver]
    for name, value in (
        ("max_contact_points", config.max_contact_points),
        ("max_geom_pairs", config.max_geom_pairs),
    ):
        if value >= 0:
            spec.add_numeric(name=name, data=[float(value)])

    hx, hy, hz = config.table_half_size
    spec.worldbody.add_geom(
        name=TABLE_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[hx, hy, hz],
        pos=[0.0, 0.0, config.table_top - hz],
        friction=[config.table_friction, 0.005, 0.0001],
        contype=TABLE_BIT,
        conaffinity=(HAND_BIT if config.hand_table_contact else 0) | OBJECT_BIT,
        rgba=[0.55, 0.4, 0.3, 1.0],
    )
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(config.object_pos))
    body.add_freejoint(name=OBJECT_JOINT)
    body.explicitinertial = True
    for i in range(config.n_pieces):
        mesh = spec.add_mesh(name=piece_name(i))
        # Shell inertia only positions the mesh frame; it accepts flat or sliver hulls.
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        body.add_geom(
            name=piece_name(i),
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=piece_name(i),
            contype=OBJECT_BIT,
            conaffinity=HAND_BIT | TABLE_BIT,
            condim=config.object_condim,
        )
    return _compile(hand, config, spec, asset)


def _set_hand_bits(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """Give every colliding hand geom the hand's contact bits (visual geoms stay off),
    ``config``'s hand ``solref`` / ``solimp`` where it sets them, and capsules for boxes with
    ``hand_box_capsules``."""
    for g in spec.body(WRIST_BODY).find_all(mujoco.mjtObj.mjOBJ_GEOM):
        if g.contype or g.conaffinity:
            g.contype = HAND_BIT
            g.conaffinity = OBJECT_BIT | (TABLE_BIT if config.hand_table_contact else 0)
            if config.hand_solref:
                g.solref = list(config.hand_solref)
            if config.hand_solimp:
                g.solimp = list(config.hand_solimp)
            if config.hand_box_capsules and g.type == mujoco.mjtGeom.mjGEOM_BOX:
                _box_to_capsule(g)


# A capsule lies along its z: the turn taking z to the box's x, y or z.
_TO_AXIS = (
    np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0]),
    np.array([np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0]),
    np.array([1.0, 0.0, 0.0, 0.0]),
)


def _box_to_capsule(g: mujoco.MjsGeom) -> None:
    """Turn a box geom (a quaternion-oriented one) into the capsule along its longest side, of
    the larger of its other two half widths and the box's length."""
    if g.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
        raise SceneError(f"hand_box_capsules: box {g.name!r} is not oriented by a quaternion")
    half = np.asarray(g.size, np.float64)
    axis = int(np.argmax(half))
    radius = float(np.delete(half, axis).max())
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, np.asarray(g.quat, np.float64), _TO_AXIS[axis])
    g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    g.size = [radius, max(half[axis] - radius, 1e-4), 0.0]
    g.quat = quat


def _scale_finger_gains(spec: mujoco.MjSpec, factor: float) -> None:
    """Scale the hand's own position actuators' kp (``gainprm[0]``, ``biasprm[1]``) and force
    limits by ``factor``; the wrist's actuators (``mount_on_wrist``'s first 6) stay."""
    if factor == 1.0:
        return
    for act in list(spec.actuators)[len(WRIST_JOINTS) :]:
        if (
            act.gaintype != mujoco.mjtGain.mjGAIN_FIXED
            or act.biastype != mujoco.mjtBias.mjBIAS_AFFINE
        ):
            continue
        gain, bias = np.array(act.gainprm), np.array(act.biasprm)
        gain[0] *= factor
        bias[1] *= factor
        act.gainprm, act.biasprm = gain, bias
        if act.forcelimited != mujoco.mjtLimited.mjLIMITED_FALSE:
            act.forcerange = factor * np.asarray(act.forcerange)


def _check_asset(asset: ObjectAsset, config: SceneConfig) -> None:
    if asset.n_pieces < 1 or asset.n_pieces > config.n_pieces:
        raise SceneError(
            f"object {asset.name!r} has {asset.n_pieces} pieces; the scene has "
            f"{config.n_pieces} slots: raise SceneConfig.n_pieces or decompose it coarser"
        )
    for i, p in enumerate(asset.pieces):
        if p.ndim != 2 or p.shape[1] != 3 or not 4 <= len(p) <= config.max_hull_vertices:
            raise SceneError(
                f"object {asset.name!r} piece {i} has hull vertices of shape {p.shape}; need "
                f"(V, 3) with 4 <= V <= {config.max_hull_vertices} (SceneConfig.max_hull_vertices)"
            )
        if not np.all(np.isfinite(p)):
            raise SceneError(f"object {asset.name!r} piece {i} has non-finite vertices")
    inertia = np.asarray(asset.inertia, dtype=np.float64)
    if not (asset.mass > 0 and inertia.shape == (3,) and np.all(inertia > 0)):
        raise SceneError(
            f"object {asset.name!r}: mass {asset.mass} and inertia {inertia} must be positive"
        )


def _axis_angle(axis: list[float], config: SceneConfig) -> np.ndarray:
    """``(4,)`` w,x,y,z quaternion turning by ``config.frame_offset_rot`` about a unit ``axis``."""
    half = 0.5 * config.frame_offset_rot
    return np.concatenate([[np.cos(half)], np.sin(half) * np.asarray(axis, np.float64)])


def _fill_object(spec: mujoco.MjSpec, asset: ObjectAsset | None, config: SceneConfig) -> None:
    """Write ``asset`` (or the placeholder) into the object slot of an assembled spec."""
    if asset is None:
        half = _PLACEHOLDER_HALF
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        pieces, mass = (half * corners,), _PLACEHOLDER_MASS
        inertia = np.full(3, mass * (2 * half) ** 2 / 6)
        iquat, friction = np.array([1.0, 0, 0, 0]), config.object_friction or 1.0
    else:
        _check_asset(asset, config)
        pieces, mass, inertia = asset.pieces, asset.mass, asset.inertia
        iquat = asset.inertia_quat
        friction = asset.friction if config.object_friction is None else config.object_friction
    body = spec.body(OBJECT_BODY)
    body.mass = float(mass)
    body.inertia = np.asarray(inertia, dtype=np.float64)
    body.ipos = np.zeros(3)
    turn = np.zeros(4)
    mujoco.mju_mulQuat(turn, np.asarray(iquat, np.float64), _axis_angle([0, 1, 0], config))
    body.iquat = turn / np.linalg.norm(turn)
    offset = config.frame_offset_pos * np.ones(3) / np.sqrt(3.0)
    geom_turn = _axis_angle([1, 0, 0], config)
    for i in range(config.n_pieces):
        mesh, geom = spec.mesh(piece_name(i)), spec.geom(piece_name(i))
        used = i < len(pieces)
        mesh.uservert = np.asarray(pieces[i] if used else _UNUSED_HULL, np.float64).ravel()
        geom.pos = offset if used else np.array([0.0, 0.0, -config.unused_offset])
        geom.quat = geom_turn
        geom.friction = [friction, config.object_torsional, 0.0001]
        geom.rgba = [0.3, 0.5, 0.8, 1.0] if used else [0.0, 0.0, 0.0, 0.0]


def compile_object_model(
    scene_or_template: Scene | mujoco.MjSpec,
    config: SceneConfig,
    asset: ObjectAsset | None,
) -> mujoco.MjModel:
    """Compile a copy of an assembled spec (a `Scene`'s, or one extended from it, e.g. with
    the native backend's sensors) with ``asset`` (None: the placeholder) in the object slot.

    Raises:
      SceneError: the asset does not fit the slot, or MuJoCo refuses the model.
    """
    template = scene_or_template.spec if isinstance(scene_or_template, Scene) else scene_or_template
    spec = template.copy()
    _fill_object(spec, asset, config)
    try:
        return spec.compile()
    except ValueError as e:
        name = asset.name if asset else "placeholder"
        raise SceneError(f"MuJoCo cannot compile the scene with object {name!r}: {e}") from e


def scene_errors(
    scene: Scene, assets: Sequence[ObjectAsset], progress: bool = False
) -> dict[int, str]:
    """The assets whose scene fails, by index, with the reason: each compiled alone in the
    slot of ``scene`` (one MuJoCo compile each), so that one object MuJoCo or the slot check
    refuses can be left out of a batch instead of failing it.

    Args:
      scene: any scene of the hand and settings (e.g. the placeholder's).
      assets: K objects.
      progress: a progress bar (worth it from a few hundred objects).
    """
    errors = {}
    bar = tqdm(assets, desc="scene check", unit="obj", disable=not progress, leave=False)
    for i, asset in enumerate(bar):
        try:
            compile_object_model(scene, scene.config, asset)
        except SceneError as e:
            errors[i] = str(e)
    return errors


def _compile(
    hand: HandSpec, config: SceneConfig, template: mujoco.MjSpec, asset: ObjectAsset | None
) -> Scene:
    m = compile_object_model(template, config, asset)
    return Scene(
        hand=hand,
        config=config,
        spec=template,
        mj_model=m,
        # This process's own device: MJX's default (jax.devices()[0]) belongs to process 0
        # in a multi-process (jax.distributed) run.
        mjx_model=mjx.put_model(m, device=jax.local_devices()[0], impl="jax"),
        index=build_index(m, hand, config.n_pieces),
        object_name=asset.name if asset else "placeholder",
    )
