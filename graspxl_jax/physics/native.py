"""The native backend: MuJoCo's own C step on CPU threads, inside the jitted env step.

The env step stays a pure, jittable function of its State: the physics is a
``jax.pure_callback`` (``vmap_method="broadcast_all"``: one host call steps every world of the
batch) around ``mujoco.rollout``, which steps each world with its own ``MjModel`` (the object
compiled into the slot; all objects share one size signature, which rollout requires) on a
persistent pool of threads, each with one ``MjData``.

State and precision: the pipeline state (`NativeData`) carries MuJoCo's full physics state
(``mjSTATE_FULLPHYSICS``: time, qpos, qvel, act, ...) in float64, bit for bit (as uint32 pairs:
JAX runs in float32), so a saved and resumed trajectory is the uninterrupted one. The solver's
warm start is carried too, as the last substep's velocity change over its timestep:
``mujoco.rollout`` takes a warm start per world but returns none, and MuJoCo keeps whichever of
the warm start and the unconstrained acceleration costs less, so the estimate only speeds the
solver up. The env reads float32 copies of qpos / qvel and the sensors below.

Readout without a Python loop over worlds: model sensors, returned by rollout with the state,
give the link, wrist, site and object poses (frame sensors), the actuator lengths, the wrist
hinge angles (for the hinge axes), every hand body's contacts with the object (one contact
sensor per hand body: found, normal force, point; the `CONTACT_SLOTS` largest forces kept)
and the object-table contact. They are read in the last substep's forward pass, as MJX's
``mjx.step`` returns its kinematics and contacts (see `graspxl_jax.physics.readout`).
"""

from __future__ import annotations

import copy
import dataclasses
import os
import threading
import time
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from graspxl_jax import rotations as rot
from graspxl_jax.errors import SceneError
from graspxl_jax.objects.asset import ObjectAsset
from graspxl_jax.physics.draw import MASS_FIELDS, Draw, object_rows
from graspxl_jax.physics.readout import Readout, static_maps
from graspxl_jax.scene.build import Scene, compile_object_model
from graspxl_jax.scene.index import OBJECT_BODY, TABLE_GEOM

CONTACT_SLOTS = 4  # contacts reported per hand body (largest normal forces first)
# Hand-object contacts one world's readout holds (the sensors' found contacts, compacted in
# sensor order): the env labels each against every object point, so the cost grows with it.
# The MANO guidance grasp on 16 mixed objects peaked at 14 (p99 13; docs/design.md).
MAX_CONTACTS = 24
_CONTACT_DATA = 7  # found, force (3, contact frame: normal first), point (3)
_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def usable_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS
        return os.cpu_count() or 1


def _collision_bodies(scene: Scene) -> list[int]:
    """Ids of the hand bodies that carry colliding geoms, in id order."""
    m = scene.mj_model
    return sorted({int(m.geom_bodyid[g]) for g in scene.index.hand_geom_ids})


def _add_sensors(spec: mujoco.MjSpec, scene: Scene) -> None:
    """Add the readout sensors (named ``readout_*``) to an assembled scene spec."""
    m, idx = scene.mj_model, scene.index
    T, O = mujoco.mjtSensor, mujoco.mjtObj
    maps = static_maps(m, idx)

    def add(name, kind, objtype, objname, reftype=None, refname=None, intprm=None):
        s = spec.add_sensor(name=name, type=kind, objtype=objtype, objname=objname)
        if reftype is not None:
            s.reftype, s.refname = reftype, refname
        if intprm is not None:
            s.intprm[: len(intprm)] = intprm

    for i, b in enumerate(idx.link_body_ids):
        add(f"readout_link_{i}", T.mjSENS_FRAMEPOS, O.mjOBJ_XBODY, m.body(b).name)
    wrist = m.body(maps.wrist_body).name
    add("readout_wrist_pos", T.mjSENS_FRAMEPOS, O.mjOBJ_XBODY, wrist)
    add("readout_wrist_quat", T.mjSENS_FRAMEQUAT, O.mjOBJ_XBODY, wrist)
    for j, h in enumerate(maps.wrist_hinge_jnt):
        add(f"readout_hinge_{j}", T.mjSENS_JOINTPOS, O.mjOBJ_JOINT, m.joint(h).name)
    for j, s in enumerate(idx.midpoint_site_ids):
        add(f"readout_mid_{j}", T.mjSENS_FRAMEPOS, O.mjOBJ_SITE, m.site(s).name)
    add("readout_object_pos", T.mjSENS_FRAMEPOS, O.mjOBJ_XBODY, OBJECT_BODY)
    add("readout_object_quat", T.mjSENS_FRAMEQUAT, O.mjOBJ_XBODY, OBJECT_BODY)
    for a in range(m.nu):
        add(f"readout_act_{a}", T.mjSENS_ACTUATORPOS, O.mjOBJ_ACTUATOR, m.actuator(a).name)
    found, force, point = (
        1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND),
        1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE),
        1 << int(mujoco.mjtConDataField.mjCONDATA_POS),
    )
    maxforce = 2  # the contact sensor's "maxforce" reduction: largest normal forces first
    for b in _collision_bodies(scene):
        add(
            f"readout_contact_{b}",
            T.mjSENS_CONTACT,
            O.mjOBJ_BODY,
            m.body(b).name,
            O.mjOBJ_BODY,
            OBJECT_BODY,
            [found | force | point, maxforce, CONTACT_SLOTS],
        )
    add(
        "readout_table",
        T.mjSENS_CONTACT,
        O.mjOBJ_BODY,
        OBJECT_BODY,
        O.mjOBJ_GEOM,
        TABLE_GEOM,
        [found, 0, 1],
    )


@dataclasses.dataclass(frozen=True)
class SensorLayout:
    """Where each readout field sits in ``sensordata`` (numpy index arrays, constants).

    Attributes:
      link, wrist_pos, wrist_quat, hinge, mid, object_pos, object_quat, actuator: indices.
      contact: ``(B, CONTACT_SLOTS, 7)`` indices of the hand bodies' contact sensors.
      contact_link: ``(B,)`` link index of each of those bodies.
      table: index of the object-table contact count.
      hinge_local: ``(3, 3)`` rows: the wrist hinges' local axes; wrist_base: ``(3, 3)`` the
        wrist body's orientation before its joints (for the hinges' world axes).
    """

    link: np.ndarray
    wrist_pos: np.ndarray
    wrist_quat: np.ndarray
    hinge: np.ndarray
    mid: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    actuator: np.ndarray
    contact: np.ndarray
    contact_link: np.ndarray
    table: int
    hinge_local: np.ndarray
    wrist_base: np.ndarray


def _layout(m: mujoco.MjModel, scene: Scene) -> SensorLayout:
    def at(name: str) -> np.ndarray:
        s = m.sensor(name)
        return int(s.adr[0]) + np.arange(int(s.dim[0]))

    idx = scene.index
    maps = static_maps(scene.mj_model, idx)
    bodies = _collision_bodies(scene)
    body_link = []
    for b in bodies:
        g = next(g for g in idx.hand_geom_ids if int(scene.mj_model.geom_bodyid[g]) == b)
        body_link.append(int(maps.geom_link[g]))
    base = np.zeros(9)
    mujoco.mju_quat2Mat(base, m.body_quat[maps.wrist_body])
    return SensorLayout(
        link=np.stack([at(f"readout_link_{i}") for i in range(len(idx.link_body_ids))]),
        wrist_pos=at("readout_wrist_pos"),
        wrist_quat=at("readout_wrist_quat"),
        hinge=np.concatenate([at(f"readout_hinge_{j}") for j in range(3)]),
        mid=np.stack([at(f"readout_mid_{j}") for j in range(len(idx.midpoint_site_ids))]),
        object_pos=at("readout_object_pos"),
        object_quat=at("readout_object_quat"),
        actuator=np.concatenate([at(f"readout_act_{a}") for a in range(m.nu)]),
        contact=np.stack(
            [at(f"readout_contact_{b}").reshape(CONTACT_SLOTS, _CONTACT_DATA) for b in bodies]
        ),
        contact_link=np.asarray(body_link, np.int32),
        table=int(at("readout_table")[0]),
        hinge_local=np.asarray(m.jnt_axis[list(maps.wrist_hinge_jnt)], np.float64),
        wrist_base=base.reshape(3, 3),
    )


def _signature(m: mujoco.MjModel) -> tuple[int, ...]:
    return (mujoco.mj_stateSize(m, _FULL), m.nq, m.nv, m.nu, m.nsensordata, m.ngeom, m.nmesh)


def native_models(scene: Scene, assets: Sequence[ObjectAsset | None], impratio: float):
    """The K objects' native models with the readout sensors, at ``impratio``.

    MuJoCo's auto-reset on a bad acceleration is off, so a blow-up shows as NaN (the env's
    instability flag, as on MJX) instead of a silent jump back to the model's qpos0.

    Raises:
      SceneError: an object that does not fit the slot.
    """
    template = scene.spec.copy()
    _add_sensors(template, scene)
    models = []
    for asset in assets:
        m = compile_object_model(template, scene.config, asset)
        m.opt.impratio = float(impratio)
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        models.append(m)
    return models


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class NativeData:
    """The native backend's pipeline state of one world.

    Attributes:
      state: ``(2 * nstate,)`` uint32, MuJoCo's ``mjSTATE_FULLPHYSICS`` vector, float64 bits.
      warmstart: ``(2 * nv,)`` uint32, the solver warm start for the next step, float64 bits.
      qpos: ``(nq,)``, qvel: ``(nv,)`` float32 copies of the state's; ctrl: ``(nu,)`` targets.
      sensordata: ``(nsensordata,)`` float32, the readout sensors.
    """

    state: jax.Array
    warmstart: jax.Array
    qpos: jax.Array
    qvel: jax.Array
    ctrl: jax.Array
    sensordata: jax.Array


class NativePhysics:
    """``n_substeps`` native MuJoCo steps per control step, for the worlds of one batch.

    The world handle is the world's object index into ``models``.

    Args:
      scene: the compiled scene (indices, hand).
      models: the K objects' native models (`native_models`).
      n_substeps: physics steps per control step.
      threads: rollout threads; None: the usable cores.

    Raises:
      ValueError: ``threads`` < 1.
      SceneError: models whose sizes differ (rollout steps all worlds with one size
        signature; objects compiled into one scene's slot always share it).
    """

    name = "native"

    def __init__(
        self,
        scene: Scene,
        models: Sequence[mujoco.MjModel],
        n_substeps: int,
        threads: int | None = None,
    ):
        threads = usable_cores() if threads is None else int(threads)
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        self.threads = threads
        self._index = scene.index
        self._models = list(models)
        m = self._models[0]
        for k, other in enumerate(self._models[1:], start=1):
            if _signature(other) != _signature(m):
                raise SceneError(
                    f"native models 0 and {k} have different sizes {_signature(m)} vs "
                    f"{_signature(other)} (state, nq, nv, nu, nsensordata, ngeom, nmesh): "
                    "they cannot share one rollout; build them from one scene"
                )
        self._layout = _layout(m, scene)
        self._n_substeps = int(n_substeps)
        self._nstate = mujoco.mj_stateSize(m, _FULL)
        self._nq, self._nv, self._nu, self._ns = m.nq, m.nv, m.nu, m.nsensordata
        self._h = float(m.opt.timestep)
        self._datas = [mujoco.MjData(m) for _ in range(threads)]
        self._pool = mj_rollout.Rollout(nthread=threads if threads > 1 else 0)
        self._lock = threading.RLock()
        self._object_rows = object_rows(scene.index)
        # world slot: (shared model, the slot's copy, the draw its fields are set to)
        self._varied: dict[int, tuple[mujoco.MjModel, mujoco.MjModel, np.ndarray | None]] = {}
        o = self._index.object_qpos_adr
        self._obj_q = slice(1 + o, 1 + o + 7)  # in the state vector: time, qpos, qvel, ...
        v = self._index.object_dof_adr
        self._obj_v = slice(1 + m.nq + v, 1 + m.nq + v + 6)
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
        self.default_world = jnp.zeros((), jnp.int32)
        self.rollout_seconds = 0.0  # wall time spent inside mujoco.rollout (benchmarks read it)

    @property
    def models(self) -> tuple[mujoco.MjModel, ...]:
        return tuple(self._models)

    def use_models(self, models: Sequence[mujoco.MjModel]) -> None:
        """Step other objects from now on (a program compiled once, run on many batches).

        Raises:
          SceneError: models of another size signature than this physics' own.
        """
        models = list(models)
        for k, m in enumerate(models):
            if _signature(m) != _signature(self._models[0]):
                raise SceneError(
                    f"native model {k} has sizes {_signature(m)}, this physics "
                    f"{_signature(self._models[0])}: build the batch from the same scene"
                )
        with self._lock:
            self._models = models

    # -- jittable (one world; batched by vmap) ------------------------------------------
    def _shapes(self):
        u32, f32 = jnp.uint32, jnp.float32
        return NativeData(
            state=jax.ShapeDtypeStruct((2 * self._nstate,), u32),
            warmstart=jax.ShapeDtypeStruct((2 * self._nv,), u32),
            qpos=jax.ShapeDtypeStruct((self._nq,), f32),
            qvel=jax.ShapeDtypeStruct((self._nv,), f32),
            ctrl=jax.ShapeDtypeStruct((self._nu,), f32),
            sensordata=jax.ShapeDtypeStruct((self._ns,), f32),
        )

    def init(
        self, world: jax.Array, qpos: jax.Array, ctrl: jax.Array, draw: Draw | None = None
    ) -> NativeData:
        """The state at ``qpos`` ``(nq,)`` at rest with targets ``ctrl`` ``(nu,)``, after a
        forward pass (its sensors read). ``draw``: the episode's object changes (`Draw`), or
        None."""
        return jax.pure_callback(
            self._host_init,
            self._shapes(),
            jnp.asarray(world, jnp.int32),
            jnp.asarray(qpos, jnp.float32),
            jnp.asarray(ctrl, jnp.float32),
            *_draw_args(draw),
            vmap_method="broadcast_all",
        )

    def step(
        self, world: jax.Array, d: NativeData, ctrl: jax.Array, hold: bool, draw: Draw | None = None
    ) -> NativeData:
        """One control step with PD targets ``ctrl`` ``(nu,)``; ``hold``: the object stays at
        its pose of the step's start (phase `fixed`); ``draw``: as `init`."""
        fn = self._host_step_hold if hold else self._host_step
        return jax.pure_callback(
            fn,
            self._shapes(),
            jnp.asarray(world, jnp.int32),
            d.state,
            d.warmstart,
            jnp.asarray(ctrl, jnp.float32),
            *_draw_args(draw),
            vmap_method="broadcast_all",
        )

    def readout(self, d: NativeData) -> Readout:
        lay, sd = self._layout, d.sensordata
        con = sd[lay.contact]  # (B, S, 7)
        valid = (jnp.arange(CONTACT_SLOTS)[None] < con[:, :1, 0]).ravel()  # slot < found
        # Compact the found contacts into MAX_CONTACTS slots (any beyond are dropped).
        slot = jnp.where(valid, jnp.cumsum(valid) - 1, MAX_CONTACTS)
        link = jnp.broadcast_to(jnp.asarray(lay.contact_link)[:, None], con.shape[:2]).ravel()

        def compact(x, fill):
            out = jnp.full((MAX_CONTACTS + 1,) + x.shape[1:], fill, x.dtype)
            return out.at[slot].set(x, mode="drop")[:MAX_CONTACTS]

        wrist_quat, object_quat = sd[lay.wrist_quat], sd[lay.object_quat]
        return Readout(
            qpos=d.qpos,
            qvel=d.qvel,
            ctrl=d.ctrl,
            actuator_length=sd[lay.actuator],
            link_pos=sd[lay.link],
            wrist_pos=sd[lay.wrist_pos],
            wrist_quat=wrist_quat,
            wrist_mat=rot.quat_to_mat(rot.normalize(wrist_quat)),
            hinge_axes=self._hinge_axes(sd[lay.hinge]),
            midpoint_sites=sd[lay.mid],
            object_pos=sd[lay.object_pos],
            object_quat=object_quat,
            object_mat=rot.quat_to_mat(rot.normalize(object_quat)),
            contact_link=compact(link.astype(jnp.int32), -1),
            contact_pos=compact(con[..., 4:7].reshape(-1, 3), 0.0),
            contact_force=compact(con[..., 1].ravel(), 0.0),
            table_contact=(sd[lay.table] > 0).astype(jnp.float32),
        )

    def _hinge_axes(self, angles: jax.Array) -> jax.Array:
        """World axes ``(3, 3)`` (rows) of the wrist's hinges at ``angles`` ``(3,)``: MuJoCo
        turns a body's joints in order, each about its axis in the frame the previous left."""
        frame = jnp.asarray(self._layout.wrist_base, jnp.float32)
        rows = []
        for local, angle in zip(self._layout.hinge_local, angles, strict=True):
            axis = frame @ jnp.asarray(local, jnp.float32)
            rows.append(axis)
            frame = _axis_angle_mat(axis, angle) @ frame
        return jnp.stack(rows)

    def stage_seconds(self, world, d: NativeData) -> dict[str, float]:
        """Where one control step's physics time goes: MuJoCo's own stage timers (seconds,
        summed over the worlds) for ``n_substeps`` `mj_step`s of every world from its state in
        ``d`` (leaves ``(N, ...)``) with its targets, on one thread (benchmarks; host only).

        Keys: ``step`` (all of it), ``collision``, ``constraint`` (the solver), ``make``
        (the constraint rows), ``kinematics`` (+ ``inertia``: mass matrix and factorisation),
        ``velocity``, ``actuation``, ``advance`` (integration) and ``other`` (the rest:
        sensors, transmission, tendons, the solver's setup).
        """
        world = np.asarray(world, np.int64).reshape(-1)
        state = np.ascontiguousarray(np.asarray(d.state, np.uint32)).reshape(len(world), -1)
        warm = np.ascontiguousarray(np.asarray(d.warmstart, np.uint32)).reshape(len(world), -1)
        ctrl = np.asarray(d.ctrl, np.float64).reshape(len(world), -1)
        T = mujoco.mjtTimer
        stages = dict(
            step=T.mjTIMER_STEP,
            collision=T.mjTIMER_POS_COLLISION,
            constraint=T.mjTIMER_CONSTRAINT,
            make=T.mjTIMER_POS_MAKE,
            kinematics=T.mjTIMER_POS_KINEMATICS,
            inertia=T.mjTIMER_POS_INERTIA,
            velocity=T.mjTIMER_VELOCITY,
            actuation=T.mjTIMER_ACTUATION,
            advance=T.mjTIMER_ADVANCE,
        )
        out = dict.fromkeys(stages, 0.0)
        data = mujoco.MjData(self._models[0])
        for w, m in enumerate(self._models_of(world)):
            mujoco.mj_setState(m, data, state[w].view(np.float64), _FULL)
            data.qacc_warmstart[:] = warm[w].view(np.float64)
            data.ctrl[:] = ctrl[w]
            for t in data.timer:
                t.duration, t.number = 0.0, 0
            for _ in range(self._n_substeps):
                mujoco.mj_step(m, data)
            for key, timer in stages.items():
                out[key] += data.timer[int(timer)].duration
        out["other"] = out["step"] - sum(v for k, v in out.items() if k != "step")
        return out

    # -- host ----------------------------------------------------------------------------
    def _models_of(self, world: np.ndarray, draw=None) -> list[mujoco.MjModel]:
        """The models of the worlds' object indices ``world`` ``(N,)``; with ``draw`` ``(N, 2)``
        (mass and friction scales), each world's own copy with its draw applied."""
        if world.size and (world.min() < 0 or world.max() >= len(self._models)):
            raise SceneError(f"object index out of range [0, {len(self._models)}): {world}")
        models = [self._models[k] for k in world]
        if draw is None:
            return models
        body, geoms, dofs = self._object_rows
        rows = dict(body=body, dofs=dofs)
        draw = np.asarray(draw, np.float64).reshape(len(models), 2)
        out = []
        for w, (base, scales) in enumerate(zip(models, draw, strict=True)):
            kept = self._varied.get(w)
            if kept is None or kept[0] is not base:  # this slot's copy, made once per object
                kept = (base, copy.copy(base), None)
            m = kept[1]
            if kept[2] is None or (kept[2] != scales).any():  # a draw changes only at a reset
                for name, at, power in MASS_FIELDS:
                    getattr(m, name)[rows[at]] = getattr(base, name)[rows[at]] * scales[0] ** power
                m.geom_friction[geoms, 0] = base.geom_friction[geoms, 0] * scales[1]
                kept = (base, m, scales.copy())
            self._varied[w] = kept
            out.append(m)
        return out

    def _out(self, lead, state, warm, ctrl, sens) -> NativeData:
        state = np.ascontiguousarray(state, np.float64)
        warm = np.ascontiguousarray(warm, np.float64)
        return NativeData(
            state=state.view(np.uint32).reshape(*lead, -1),
            warmstart=warm.view(np.uint32).reshape(*lead, -1),
            qpos=state[:, self._qpos].astype(np.float32).reshape(*lead, -1),
            qvel=state[:, self._qvel].astype(np.float32).reshape(*lead, -1),
            ctrl=np.asarray(ctrl, np.float32).reshape(*lead, -1),
            sensordata=np.asarray(sens, np.float32).reshape(*lead, -1),
        )

    def _host_init(self, world, qpos, ctrl, draw=None) -> NativeData:
        world = np.asarray(world, np.int64)
        lead = world.shape
        world = world.reshape(-1)
        qpos = np.asarray(qpos, np.float64).reshape(len(world), -1)
        ctrl = np.asarray(ctrl, np.float64).reshape(len(world), -1)
        state = np.empty((len(world), self._nstate))
        sens = np.empty((len(world), self._ns))
        d = self._datas[0]
        with self._lock:
            for w, m in enumerate(self._models_of(world, draw)):  # a reset, not the hot path
                mujoco.mj_resetData(m, d)
                d.qpos[:], d.ctrl[:] = qpos[w], ctrl[w]
                mujoco.mj_forward(m, d)
                mujoco.mj_getState(m, d, state[w], _FULL)
                sens[w] = d.sensordata
        return self._out(lead, state, np.zeros((len(world), self._nv)), ctrl, sens)

    def _inputs(self, world, state, warm, ctrl, draw):
        world = np.asarray(world, np.int64)
        lead = world.shape
        n = world.size
        state = np.ascontiguousarray(state, np.uint32).reshape(n, -1).view(np.float64)
        warm = np.ascontiguousarray(warm, np.uint32).reshape(n, -1).view(np.float64)
        ctrl = np.asarray(ctrl, np.float32).reshape(n, -1)
        return lead, self._models_of(world.reshape(-1), draw), state, warm, ctrl

    def _roll(self, models, state, warm, control, nstep):
        """``nstep`` steps of every world: states ``(N, nstep, nstate)``, sensors of the last."""
        n = len(models)
        out = np.empty((n, nstep, self._nstate))
        sens = np.empty((n, nstep, self._ns))
        with self._lock:
            start = time.perf_counter()
            self._pool.rollout(
                models,
                self._datas,
                np.ascontiguousarray(state),
                np.ascontiguousarray(np.broadcast_to(control[:, None], (n, nstep, self._nu))),
                nstep=nstep,
                initial_warmstart=np.ascontiguousarray(warm),
                state=out,
                sensordata=sens,
            )
            self.rollout_seconds += time.perf_counter() - start
        return out, sens[:, -1]

    def _host_step(self, world, state, warm, ctrl, draw=None) -> NativeData:
        with self._lock:  # the worlds' varied models stay as set until the rollout is done
            lead, models, state, warm, ctrl = self._inputs(world, state, warm, ctrl, draw)
            out, sens = self._roll(models, state, warm, ctrl.astype(np.float64), self._n_substeps)
        before = out[:, -2] if self._n_substeps > 1 else state
        warm = (out[:, -1, self._qvel] - before[:, self._qvel]) / self._h
        return self._out(lead, out[:, -1], warm, ctrl, sens)

    def _host_step_hold(self, world, state, warm, ctrl, draw=None) -> NativeData:
        with self._lock:
            return self._step_hold(world, state, warm, ctrl, draw)

    def _step_hold(self, world, state, warm, ctrl, draw) -> NativeData:
        lead, models, state, warm, ctrl = self._inputs(world, state, warm, ctrl, draw)
        held = state[:, self._obj_q].copy()
        control = ctrl.astype(np.float64)
        for _ in range(self._n_substeps):
            out, sens = self._roll(models, state, warm, control, 1)
            new = out[:, -1]
            new[:, self._obj_q], new[:, self._obj_v] = held, 0.0
            warm = (new[:, self._qvel] - state[:, self._qvel]) / self._h
            state = new
        return self._out(lead, state, warm, ctrl, sens)


def _draw_args(draw: Draw | None) -> tuple:
    """The host call's extra argument for ``draw``: none, or its ``(2,)`` float32 scales."""
    if draw is None:
        return ()
    return (jnp.stack([draw.mass_scale, draw.friction_scale]).astype(jnp.float32),)


def _axis_angle_mat(axis: jax.Array, angle: jax.Array) -> jax.Array:
    """Rotation ``(3, 3)`` by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = jnp.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return jnp.eye(3) + jnp.sin(angle) * k + (1.0 - jnp.cos(angle)) * (k @ k)
