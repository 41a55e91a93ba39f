"""The app's MP4: each world at 640 x 480 or more, lit, on a floor, the camera following the
object (the rollout CLI's video keeps one fixed camera per world).

Frames come from `mujoco.Renderer` (offscreen, EGL or OSMesa) with the rollout's brighter
headlight (`graspxl_jax.rollout.video.lit`); the MP4 goes through
`graspxl_jax.rollout.video.write_mp4`, which falls back to the ``imageio-ffmpeg`` binary when
no ``ffmpeg`` is on the PATH.
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspxl_jax.rollout.motion import held_frames
from graspxl_jax.rollout.video import lit, motion_camera

MIN_SIZE = (640, 480)
FLOOR_RGBA = (0.82, 0.84, 0.86, 1.0)


def add_floor(scene: mujoco.MjvScene, z: float = 0.0, half: float = 3.0) -> None:
    """Append a floor plane at height ``z`` to a scene already filled by ``update_scene``."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=np.array([half, half, 0.05]),
        pos=np.array([0.0, 0.0, z]),
        mat=np.eye(3).reshape(-1),
        rgba=np.asarray(FLOOR_RGBA, np.float32),
    )
    scene.ngeom += 1


def render_following(
    model: mujoco.MjModel, motion: dict, width: int = 640, height: int = 480, stride: int = 1
) -> np.ndarray:
    """Frames of every world, tiled like the rollout's video, each camera following its object.

    The camera keeps the distance and angles of the rollout's framing camera
    (`graspxl_jax.rollout.video.motion_camera`) and looks, in every frame, at the midpoint of
    the object and the hand midpoint, so that hand and object stay in view through the lift.

    Args:
      model: a native model of the scene with the motion's object.
      motion: the motion arrays (``qpos (K, F, nq)``, ``object_pos``, ``midpoint``).
      width, height: one world's tile, at least `MIN_SIZE`.
      stride: every ``stride``-th frame.

    Returns:
      ``(F', rows * height, cols * width, 3)`` uint8.
    """
    width, height = max(width, MIN_SIZE[0]), max(height, MIN_SIZE[1])
    model = lit(model)
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    motion = held_frames(motion)
    k = len(motion["qpos"])
    cols = int(np.ceil(np.sqrt(k)))
    rows = int(np.ceil(k / cols))
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height=height, width=width)
    tiles = []
    try:
        for w in range(k):
            cam = motion_camera(motion, w)
            look = 0.5 * (motion["object_pos"][w] + motion["midpoint"][w])
            look = np.where(np.isfinite(look), look, motion["object_pos"][w, :1])
            frames = []
            for f in range(0, len(motion["qpos"][w]), stride):
                data.qpos[:] = np.nan_to_num(motion["qpos"][w, f])
                mujoco.mj_forward(model, data)
                cam.lookat[:] = look[f]
                renderer.update_scene(data, camera=cam)
                add_floor(renderer.scene)
                frames.append(renderer.render().copy())
            tiles.append(np.stack(frames))
    finally:
        renderer.close()
    tiles += [np.zeros_like(tiles[0])] * (rows * cols - k)
    grid = [np.concatenate(tiles[r * cols : (r + 1) * cols], axis=2) for r in range(rows)]
    return np.concatenate(grid, axis=1)
