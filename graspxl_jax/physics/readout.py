"""`Readout`: what the env reads of one world's physics after a control step, either backend.

The env never touches an ``mjx.Data`` or an ``MjData``: each backend turns its own state into
this pytree (`graspxl_jax.physics.mjx_backend` from the MJX data, `graspxl_jax.physics.native`
from MuJoCo sensors), and features, guidance and metrics read only it.

Timing, the same on both backends: ``qpos`` and ``qvel`` are the state after the last physics
substep; every other field (poses, actuator lengths, contacts) comes from that substep's
forward pass, i.e. the state just before its integration (MJX's ``mjx.step`` returns the
kinematics and contacts of its forward pass; MuJoCo computes sensors in it).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import mujoco
import numpy as np

from graspxl_jax.scene.index import SceneIndex


class StaticMaps(NamedTuple):
    """Index arrays built once from the compiled scene (numpy; constants in jitted code).

    Attributes:
      geom_link: ``(ngeom,)`` link index of each hand geom's body, -1 for other geoms.
      geom_object: ``(ngeom,)`` True for object piece geoms.
      fingertip_link: ``(L,)`` True for links that hold a fingertip site.
      wrist_body: body id of the wrist.
      wrist_hinge_jnt: ``(3,)`` joint ids of the wrist hinges (for their world axes).
      pyramidal: contact cone (decides how MJX normal forces are read).
    """

    geom_link: np.ndarray
    geom_object: np.ndarray
    fingertip_link: np.ndarray
    wrist_body: int
    wrist_hinge_jnt: tuple[int, int, int]
    pyramidal: bool


def static_maps(model: mujoco.MjModel, index: SceneIndex) -> StaticMaps:
    """Build `StaticMaps` from the native scene model and its index."""
    link_of_body = {b: i for i, b in enumerate(index.link_body_ids)}
    # Geoms on bodies below a link (e.g. a fingertip body without its own link) map to it.
    geom_link = np.full(model.ngeom, -1, np.int32)
    for g in index.hand_geom_ids:
        b = int(model.geom_bodyid[g])
        while b > 0 and b not in link_of_body:
            b = int(model.body_parentid[b])
        geom_link[g] = link_of_body.get(b, 0)
    geom_object = np.zeros(model.ngeom, bool)
    geom_object[list(index.piece_geom_ids)] = True
    tip_bodies = {int(model.site_bodyid[s]) for s in index.fingertip_site_ids}
    fingertip = np.array([b in tip_bodies for b in index.link_body_ids])
    wrist_jnt = [int(np.flatnonzero(model.jnt_qposadr == a)[0]) for a in index.wrist_qpos_adr]
    return StaticMaps(
        geom_link=geom_link,
        geom_object=geom_object,
        fingertip_link=fingertip,
        wrist_body=int(model.jnt_bodyid[wrist_jnt[0]]),
        wrist_hinge_jnt=tuple(wrist_jnt[3:]),
        pyramidal=model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL,
    )


class Readout(NamedTuple):
    """One world's physics as the env reads it (world frame). L links, C contact slots.

    Attributes:
      qpos: ``(nq,)``; qvel: ``(nv,)``; ctrl: ``(nu,)`` the PD targets applied.
      actuator_length: ``(nu,)``.
      link_pos: ``(L, 3)`` body-frame origins of the hand's links.
      wrist_pos: ``(3,)``; wrist_quat: ``(4,)`` w,x,y,z; wrist_mat: ``(3, 3)`` hand frame.
      hinge_axes: ``(3, 3)`` rows: world axes of the wrist's x, y, z hinges.
      midpoint_sites: ``(2, 3)`` the hand's two midpoint sites.
      object_pos: ``(3,)``; object_quat: ``(4,)``; object_mat: ``(3, 3)`` object frame.
      contact_link: ``(C,)`` int32, the link of a hand-object contact in this slot, -1 when the
        slot holds no hand-object contact.
      contact_pos: ``(C, 3)`` contact points; contact_force: ``(C,)`` normal forces (N).
      table_contact: ``()`` 1.0 when the object touches the table.
    """

    qpos: jax.Array
    qvel: jax.Array
    ctrl: jax.Array
    actuator_length: jax.Array
    link_pos: jax.Array
    wrist_pos: jax.Array
    wrist_quat: jax.Array
    wrist_mat: jax.Array
    hinge_axes: jax.Array
    midpoint_sites: jax.Array
    object_pos: jax.Array
    object_quat: jax.Array
    object_mat: jax.Array
    contact_link: jax.Array
    contact_pos: jax.Array
    contact_force: jax.Array
    table_contact: jax.Array
