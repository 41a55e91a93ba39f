"""The MJX backend: ``mjx.step`` (jax impl) inside the jitted env step; any JAX device.

The world handle is the world's ``mjx.Model`` (`graspxl_jax.env.WorldBatch` gathers each
world's object rows into it); the pipeline state is an ``mjx.Data``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from graspxl_jax.physics.draw import MASS_FIELDS, Draw, object_rows
from graspxl_jax.physics.readout import Readout, StaticMaps, static_maps
from graspxl_jax.scene.build import Scene


def normal_forces(d: mjx.Data, pyramidal: bool) -> jax.Array:
    """Normal force of every contact slot: ``(C,)`` (0 for inactive slots)."""
    con = d._impl.contact
    adr = np.asarray(con.efc_address)
    dim = np.asarray(con.dim)
    efc = d._impl.efc_force
    if pyramidal:
        rows = np.maximum(2 * (dim - 1), 1)
        width = int(rows.max()) if rows.size else 1
        idx = adr[:, None] + np.arange(width)[None]
        take = np.arange(width)[None] < rows[:, None]
        f = jnp.where(take, efc[np.clip(idx, 0, max(efc.shape[0] - 1, 0))], 0.0).sum(-1)
    else:
        f = efc[np.clip(adr, 0, max(efc.shape[0] - 1, 0))]
    return jnp.where((adr >= 0) & (con.dist < 0), f, 0.0)


class MjxPhysics:
    """``n_substeps`` MJX steps per control step at ``impratio``, for one world.

    Args:
      scene: the compiled scene (indices, native model for the static maps).
      impratio: MuJoCo ``impratio`` of the stepped model (the env's, whatever the scene's).
      n_substeps: physics steps per control step.
    """

    name = "mjx"

    def __init__(self, scene: Scene, impratio: float, n_substeps: int):
        self._index = scene.index
        self._maps: StaticMaps = static_maps(scene.mj_model, scene.index)
        self._impratio = float(impratio)
        self._n_substeps = int(n_substeps)
        self.default_world = scene.mjx_model
        self._object_rows = object_rows(scene.index)

    def _varied(self, m: mjx.Model, draw: Draw | None) -> mjx.Model:
        """``m`` with ``draw`` applied to the object (None: ``m``)."""
        if draw is None:
            return m
        body, geoms, dofs = self._object_rows
        rows = dict(body=body, dofs=dofs)
        changed = {
            name: getattr(m, name).at[rows[at]].multiply(draw.mass_scale**power)
            for name, at, power in MASS_FIELDS
        }
        friction = m.geom_friction.at[geoms, 0].multiply(draw.friction_scale)
        return m.replace(geom_friction=friction, **changed)

    def init(
        self, m: mjx.Model, qpos: jax.Array, ctrl: jax.Array, draw: Draw | None = None
    ) -> mjx.Data:
        """Data at ``qpos`` / ``ctrl`` at rest: positions only (no collision, no dynamics), so
        the reset's compile holds no second copy of the collision and solver code. ``draw``:
        the episode's object changes (`Draw`), or None."""
        m = self._varied(m, draw)
        data = mjx.make_data(m).replace(qpos=qpos, ctrl=ctrl)
        return mjx.transmission(m, mjx.tendon(m, mjx.com_pos(m, mjx.kinematics(m, data))))

    def step(
        self, m: mjx.Model, d: mjx.Data, ctrl: jax.Array, hold: bool, draw: Draw | None = None
    ) -> mjx.Data:
        """One control step with PD targets ``ctrl`` ``(nu,)``; ``hold``: the object stays at
        its pose of the step's start (phase `fixed`); ``draw``: as `init`."""
        o, v = self._index.object_qpos_adr, self._index.object_dof_adr
        m = self._varied(m, draw).tree_replace(
            {"opt.impratio": jnp.asarray(self._impratio, jnp.float32)}
        )
        obj_q = d.qpos[o : o + 7]

        def sub(data, _):
            data = mjx.step(m, data)
            if hold:
                data = data.replace(
                    qpos=data.qpos.at[o : o + 7].set(obj_q), qvel=data.qvel.at[v : v + 6].set(0)
                )
            return data, None

        d, _ = jax.lax.scan(sub, d.replace(ctrl=ctrl), None, length=self._n_substeps)
        return d

    def readout(self, d: mjx.Data) -> Readout:
        idx, maps = self._index, self._maps
        con = d._impl.contact
        g1, g2 = con.geom[:, 0], con.geom[:, 1]
        active = con.dist < 0
        geom_link, geom_object = jnp.asarray(maps.geom_link), jnp.asarray(maps.geom_object)
        link1, link2 = geom_link[g1], geom_link[g2]
        obj1, obj2 = geom_object[g1], geom_object[g2]
        link = jnp.where(link1 >= 0, link1, link2)
        hand_obj = active & (((link1 >= 0) & obj2) | ((link2 >= 0) & obj1))
        table = idx.table_geom_id
        obj_table = active & (((g1 == table) & obj2) | ((g2 == table) & obj1))
        b, w = idx.object_body_id, maps.wrist_body
        return Readout(
            qpos=d.qpos,
            qvel=d.qvel,
            ctrl=d.ctrl,
            actuator_length=d.actuator_length,
            link_pos=d.xpos[np.asarray(idx.link_body_ids)],
            wrist_pos=d.xpos[w],
            wrist_quat=d.xquat[w],
            wrist_mat=d.xmat[w],
            hinge_axes=d.xaxis[np.asarray(maps.wrist_hinge_jnt)],
            midpoint_sites=d.site_xpos[np.asarray(idx.midpoint_site_ids)],
            object_pos=d.xpos[b],
            object_quat=d.xquat[b],
            object_mat=d.xmat[b],
            contact_link=jnp.where(hand_obj, link, -1).astype(jnp.int32),
            contact_pos=con.pos,
            contact_force=normal_forces(d, maps.pyramidal),
            table_contact=obj_table.any().astype(jnp.float32),
        )
