"""Videos of a motion: offscreen frames (`graspxl_jax.render`), an MP4 and a GIF.

The MP4 goes through mediapy and ffmpeg: the ``ffmpeg`` on the PATH, else the binary of the
``imageio-ffmpeg`` package when it is installed. The GIF is written by Pillow (no ffmpeg).
"""

from __future__ import annotations

import copy
import pathlib
import shutil

import mujoco
import numpy as np
from PIL import Image
from scipy.spatial.transform import Rotation

from graspxl_jax.render import framing_camera, render_frames
from graspxl_jax.rollout.motion import held_frames

FPS = 50
"""Playback rate of the videos: half speed for the env's 10 ms control steps."""


def motion_camera(motion: dict, w: int) -> mujoco.MjvCamera:
    """A fixed camera framing world ``w``'s object and hand: every link from a third of the
    motion on (the approach starts 30 cm away; framing all of it leaves the grasp small).
    ``motion`` must be finite (`held_frames` of a world that blew up)."""
    links = motion["link_pos"][w][len(motion["link_pos"][w]) // 3 :].reshape(-1, 3)
    pts = motion["object_points"]
    obj = []
    for f in (0, -1):
        r = Rotation.from_quat(motion["object_quat"][w, f][[1, 2, 3, 0]]).as_matrix()
        obj.append(pts @ r.T + motion["object_pos"][w, f])
    points = np.concatenate([links, *obj])
    points = points[np.isfinite(points).all(axis=1)]
    return framing_camera(points, azimuth=135.0, elevation=-20.0)


def lit(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with a brighter headlight (the scenes define no lights)."""
    out = copy.deepcopy(model)
    out.vis.headlight.ambient[:] = 0.35
    out.vis.headlight.diffuse[:] = 0.75
    out.vis.headlight.specular[:] = 0.2
    return out


def render_motion(
    model: mujoco.MjModel, motion: dict, width: int = 480, height: int = 360, stride: int = 1
) -> np.ndarray:
    """Frames of every world, tiled in a grid when there are several.

    Args:
      model: a native model of the scene with the motion's object.
      motion: the motion arrays (``qpos (K, F, nq)``); a world that blew up shows its last
        finite frame from then on (`held_frames`).
      width, height: size of one world's tile (px).
      stride: render every ``stride``-th frame.

    Returns:
      ``(F', rows * height, cols * width, 3)`` uint8 with ``cols = ceil(sqrt(K))``.
    """
    model = lit(model)
    motion = held_frames(motion)
    k = len(motion["qpos"])
    cols = int(np.ceil(np.sqrt(k)))
    rows = int(np.ceil(k / cols))
    tiles = []
    for w in range(k):
        qpos = np.nan_to_num(motion["qpos"][w][::stride])
        tiles.append(render_frames(model, qpos, width, height, motion_camera(motion, w)))
    blank = np.zeros_like(tiles[0])
    tiles += [blank] * (rows * cols - k)
    grid = [np.concatenate(tiles[r * cols : (r + 1) * cols], axis=2) for r in range(rows)]
    return np.concatenate(grid, axis=1)


def ffmpeg_path() -> str | None:
    """An ffmpeg binary: the PATH's, else imageio-ffmpeg's, else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # not installed, or no binary for this platform
        return None


def write_mp4(path: str | pathlib.Path, frames: np.ndarray, fps: float = FPS) -> pathlib.Path:
    """Write ``frames`` ``(T, H, W, 3)`` uint8 as H.264 MP4.

    Raises:
      RuntimeError: no ffmpeg (install it: ``apt-get install ffmpeg``, or
        ``pip install imageio-ffmpeg``).
    """
    exe = ffmpeg_path()
    if exe is None:
        raise RuntimeError(
            "no ffmpeg for the MP4: install it (apt-get install ffmpeg, or pip install "
            "imageio-ffmpeg)"
        )
    import mediapy  # imports IPython: only when an MP4 is written

    mediapy.set_ffmpeg(exe)
    path = pathlib.Path(path)
    # H.264 wants even sizes.
    h, w = frames.shape[1] // 2 * 2, frames.shape[2] // 2 * 2
    mediapy.write_video(path, frames[:, :h, :w], fps=fps)
    return path


def write_gif(
    path: str | pathlib.Path, frames: np.ndarray, fps: float = FPS, stride: int = 2, scale=0.5
) -> pathlib.Path:
    """Write every ``stride``-th frame, shrunk by ``scale``, as a looping GIF (Pillow)."""
    path = pathlib.Path(path)
    images = [Image.fromarray(f) for f in frames[::stride]]
    if scale != 1:
        size = (max(1, int(images[0].width * scale)), max(1, int(images[0].height * scale)))
        images = [im.resize(size, Image.BILINEAR) for im in images]
    duration = int(round(1000 * stride / fps))
    images[0].save(path, save_all=True, append_images=images[1:], duration=duration, loop=0)
    return path
