"""Offscreen rendering with `mujoco.Renderer` (EGL or OSMesa; no display needed).

``MUJOCO_GL`` defaults to ``egl`` (set in ``graspxl_jax/__init__``). Host-side only: takes
native `mujoco.MjModel` / `mujoco.MjData`.
"""

from __future__ import annotations

import mujoco
import numpy as np


def framing_camera(points: np.ndarray, azimuth: float = 135.0, elevation: float = -25.0):
    """A free camera looking at the bounding sphere of ``points`` ``(n, 3)``."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    lo, hi = points.min(axis=0), points.max(axis=0)
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = max(1.6 * float(np.linalg.norm(hi - lo)), 0.15)
    cam.azimuth, cam.elevation = azimuth, elevation
    return cam


def render_frames(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    width: int = 480,
    height: int = 360,
    camera: mujoco.MjvCamera | None = None,
) -> np.ndarray:
    """Render one image per row of ``qpos`` ``(T, nq)``; returns ``(T, height, width, 3)`` uint8.

    The camera, when not given, frames the bodies at the first frame.
    """
    qpos = np.atleast_2d(qpos)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        frames = []
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            if camera is None:
                camera = framing_camera(data.xpos[1:])
            renderer.update_scene(data, camera=camera)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return np.stack(frames)
