"""The MANO-topology capsule hand fitted to a MANO model file (``MANO_RIGHT.pkl``).

MANO's data is not redistributable; users point ``build_mano_from_pkl`` at their own copy. The
file gives the rest-pose joint centres (``J_regressor @ (v_template + shapedirs @ betas)``), and
the vertices each joint skins (``weights`` argmax) give the capsule radii (median distance to the
link's bone), the fingertips (farthest skinned point along the distal bone) and the palm box.
The result is rotated into the canonical hand frame (origin at the wrist joint, +z toward the
middle knuckle, +y toward the index knuckle, orthogonalised, +x = y x z out of the palm), which
holds for the right-hand file only; everything else (joints, ranges, actuators, contact bits,
sites) is ``graspxl_jax.hands.mano``'s.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import mujoco
import numpy as np

from graspxl_jax.errors import HandError
from graspxl_jax.hands.mano import FINGERS, ManoGeometry, build_mano_from_geometry

N_JOINTS = 16
MANO_PARENTS = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
RADIUS_BOUNDS = (0.004, 0.015)  # m, clip of the fitted capsule radii
PALM_PERCENTILES = (5.0, 95.0)  # palm box from these percentiles of the palm's vertices
_REQUIRED = ("v_template", "J_regressor", "weights", "shapedirs", "kintree_table")


def build_mano_from_pkl(mano_pkl: str | Path, betas: np.ndarray | None = None) -> mujoco.MjSpec:
    """Bare MANO-topology right hand shaped like a MANO model file.

    Args:
      mano_pkl: path to a MANO right-hand pickle (``MANO_RIGHT.pkl``).
      betas: (<= n_shape,) shape coefficients; None means the template shape.

    Returns:
      A bare hand spec with ``build_mano``'s topology and names.

    Raises:
      HandError: the file is missing, not a pickle, lacks a key, has a wrong shape or
        kinematic tree, or needs ``chumpy`` to be read.
    """
    return build_mano_from_geometry(geometry_from_mano(load_mano_pkl(mano_pkl), betas))


def load_mano_pkl(mano_pkl: str | Path) -> dict[str, np.ndarray]:
    """Read and check the arrays of a MANO pickle.

    Args:
      mano_pkl: path to the pickle.

    Returns:
      ``v_template`` (V, 3), ``J_regressor`` (16, V) dense, ``weights`` (V, 16), ``shapedirs``
      (V, 3, B) and ``kintree_table`` (2, 16), as float / int numpy arrays.

    Raises:
      HandError: see ``build_mano_from_pkl``.
    """
    path = Path(mano_pkl)
    if not path.is_file():
        raise HandError(f"MANO file not found: {path}")
    try:
        with path.open("rb") as f:
            raw = pickle.load(f, encoding="latin1")
    except ModuleNotFoundError as e:
        raise HandError(
            f"{path} holds {e.name} objects; install chumpy or re-save the file with plain numpy"
        ) from e
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, TypeError) as e:
        raise HandError(f"{path} is not a readable MANO pickle: {e}") from e
    if not isinstance(raw, dict):
        raise HandError(f"{path}: expected a dict of MANO arrays, got {type(raw).__name__}")
    missing = [k for k in _REQUIRED if k not in raw]
    if missing:
        raise HandError(f"{path}: missing MANO keys {missing}")
    arrays = {k: _to_array(raw[k], k, path) for k in _REQUIRED}
    _check_shapes(arrays, path)
    return arrays


def geometry_from_mano(arrays: dict[str, np.ndarray], betas: np.ndarray | None) -> ManoGeometry:
    """Rest geometry of the capsule hand from checked MANO arrays.

    Args:
      arrays: the output of ``load_mano_pkl``.
      betas: (<= B,) shape coefficients or None.

    Returns:
      The geometry in the canonical frame.

    Raises:
      HandError: too many betas, or a joint that skins no vertex.
    """
    shapedirs = arrays["shapedirs"]
    b = np.zeros(shapedirs.shape[2]) if betas is None else np.asarray(betas, float).ravel()
    if b.size > shapedirs.shape[2]:
        raise HandError(f"got {b.size} betas, the MANO file has {shapedirs.shape[2]} shape dirs")
    verts = arrays["v_template"] + shapedirs[:, :, : b.size] @ b
    joints = arrays["J_regressor"] @ verts
    rot = canonical_rotation(joints)
    verts = (verts - joints[0]) @ rot
    joints = (joints - joints[0]) @ rot
    owner = np.argmax(arrays["weights"], axis=1)
    groups = [verts[owner == j] for j in range(N_JOINTS)]
    empty = [j for j, g in enumerate(groups) if len(g) == 0]
    if empty:
        raise HandError(f"MANO joints {empty} skin no vertex (weights argmax)")
    tips = np.stack([_tip(joints, groups, i) for i in range(len(FINGERS))])
    radii = np.array([_radius(joints, tips, groups, j) for j in range(1, N_JOINTS)])
    lo, hi = np.percentile(groups[0], PALM_PERCENTILES, axis=0)
    hi[2] = min(hi[2], joints[1:13:3, 2].max())
    return ManoGeometry(joints, tips, radii, (lo + hi) / 2, (hi - lo) / 2)


def canonical_rotation(joints: np.ndarray) -> np.ndarray:
    """Rotation from MANO's frame to the canonical hand frame.

    Args:
      joints: (16, 3) MANO joint centres.

    Returns:
      (3, 3) matrix whose columns are the canonical x, y, z axes in MANO coordinates
      (z: wrist to middle knuckle; y: little knuckle to index knuckle, orthogonalised).
    """
    z = _unit(joints[4] - joints[0])
    across = joints[1] - joints[7]
    y = _unit(across - np.dot(across, z) * z)
    return np.stack([np.cross(y, z), y, z], axis=1)


def _tip(joints: np.ndarray, groups: list[np.ndarray], finger: int) -> np.ndarray:
    """Farthest point skinned by a finger's distal joint, projected on its distal bone."""
    mid, distal = 2 + 3 * finger, 3 + 3 * finger
    direction = _unit(joints[distal] - joints[mid])
    reach = np.max((groups[distal] - joints[distal]) @ direction)
    return joints[distal] + max(reach, 1e-3) * direction


def _radius(joints: np.ndarray, tips: np.ndarray, groups: list[np.ndarray], j: int) -> float:
    """Median distance of joint ``j``'s vertices to its bone, clipped to ``RADIUS_BOUNDS``."""
    end = tips[(j - 1) // 3] if j % 3 == 0 else joints[j + 1]
    start = joints[j]
    seg = end - start
    t = np.clip((groups[j] - start) @ seg / np.dot(seg, seg), 0.0, 1.0)
    dist = np.linalg.norm(groups[j] - (start + t[:, None] * seg), axis=1)
    return float(np.clip(np.median(dist), *RADIUS_BOUNDS))


def _to_array(value: object, key: str, path: Path) -> np.ndarray:
    """A numpy array from a numpy, scipy-sparse or chumpy value."""
    if hasattr(value, "toarray"):
        value = value.toarray()
    elif hasattr(value, "r"):
        value = value.r
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise HandError(f"{path}: {key} is not numeric ({type(value).__name__})") from e


def _check_shapes(arrays: dict[str, np.ndarray], path: Path) -> None:
    """Raise HandError unless the arrays have MANO's shapes and kinematic tree."""
    n_verts = arrays["v_template"].shape[0]
    want = {
        "v_template": (n_verts, 3),
        "J_regressor": (N_JOINTS, n_verts),
        "weights": (n_verts, N_JOINTS),
        "kintree_table": (2, N_JOINTS),
    }
    for key, shape in want.items():
        if arrays[key].shape != shape:
            raise HandError(f"{path}: {key} has shape {arrays[key].shape}, expected {shape}")
    shapedirs = arrays["shapedirs"]
    if shapedirs.ndim != 3 or shapedirs.shape[:2] != (n_verts, 3):
        raise HandError(f"{path}: shapedirs has shape {shapedirs.shape}, want ({n_verts}, 3, B)")
    parents = arrays["kintree_table"][0].astype(np.int64)
    parents[0] = -1  # MANO stores the root's parent as 2**32 - 1
    if tuple(parents) != MANO_PARENTS:
        raise HandError(f"{path}: kinematic tree {tuple(parents)} is not MANO's {MANO_PARENTS}")
    for key, value in arrays.items():
        if not np.all(np.isfinite(value)):
            raise HandError(f"{path}: {key} has non-finite values")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)
