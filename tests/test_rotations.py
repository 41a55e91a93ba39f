"""Property tests of the rotation helpers against scipy and MuJoCo (float32 JAX).

Tolerances: 1e-5 on orthonormality, frames and quaternion matrices; 1e-4 rad on rotation
vectors away from pi; within 1.2e-3 rad of pi (axis sign ambiguous, float32 arccos
ill-conditioned) the rotation vectors are compared as rotations, to 5e-3.
Hypothesis runs derandomised (`SETTINGS`), so CI is repeatable.
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from graspxl_jax import rotations as rot

# Derandomised (examples seeded from each test's own hash) and no example database: every run,
# on CI or here, tries the same 150 examples, so a pass or a failure is repeatable.
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None)

_frame = jax.jit(rot.heading_roll_frame)
_roll = jax.jit(rot.roll_about)
_rotvec = jax.jit(rot.mat_to_rotvec)
_q2m = jax.jit(rot.quat_to_mat)
_perp = jax.jit(rot.perpendicular)
_wrap = jax.jit(rot.wrap_angle)

_coord = st.floats(-1.0, 1.0, allow_nan=False, width=32)
vectors = st.tuples(_coord, _coord, _coord).map(np.array).filter(lambda v: np.linalg.norm(v) > 0.1)
units = vectors.map(lambda v: v / np.linalg.norm(v))
quats = (
    st.tuples(_coord, _coord, _coord, _coord)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: q / np.linalg.norm(q))
)
angles = st.floats(-10.0, 10.0, allow_nan=False)
# Headings along (or near) world z take the perpendicular's other branch.
headings = st.one_of(
    units,
    st.sampled_from([np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]),
    st.tuples(_coord, _coord)
    .map(lambda xy: np.array([0.3 * xy[0], 0.3 * xy[1], 1.0]))
    .map(lambda v: v / np.linalg.norm(v)),
)


@SETTINGS
@given(headings, angles)
def test_heading_roll_frame_is_a_rotation_with_x_heading(h, roll):
    f = np.asarray(_frame(jnp.asarray(h, jnp.float32), jnp.float32(roll)), np.float64)
    np.testing.assert_allclose(f.T @ f, np.eye(3), atol=1e-5)
    assert abs(np.linalg.det(f) - 1.0) < 1e-5
    np.testing.assert_allclose(f[:, 0], h, atol=1e-6)


@SETTINGS
@given(headings, angles)
def test_roll_about_inverts_the_frame_roll(h, roll):
    h32 = jnp.asarray(h, jnp.float32)
    f = _frame(h32, jnp.float32(roll))
    back = float(_roll(h32, f[:, 1]))
    diff = (back - roll + np.pi) % (2 * np.pi) - np.pi
    assert abs(diff) < 1e-4
    assert -np.pi <= back <= np.pi


@SETTINGS
@given(headings)
def test_perpendicular_is_unit_and_orthogonal(h):
    p = np.asarray(_perp(jnp.asarray(h, jnp.float32)))
    assert abs(np.linalg.norm(p) - 1.0) < 1e-5
    assert abs(p @ h) < 1e-5


@SETTINGS
@given(angles)
def test_wrap_angle(a):
    w = float(_wrap(jnp.float32(a)))
    assert -np.pi - 1e-6 <= w <= np.pi + 1e-6
    assert abs(np.sin(w) - np.sin(a)) < 1e-5 and abs(np.cos(w) - np.cos(a)) < 1e-5


@SETTINGS
@given(quats)
def test_quat_to_mat_matches_mujoco(q):
    want = np.zeros(9)
    mujoco.mju_quat2Mat(want, q)
    got = np.asarray(_q2m(jnp.asarray(q, jnp.float32)))
    np.testing.assert_allclose(got, want.reshape(3, 3), atol=1e-6)


def _check_rotvec(r: Rotation):
    mat = r.as_matrix()
    got = np.asarray(_rotvec(jnp.asarray(mat, jnp.float32)), np.float64)
    want = r.as_rotvec()
    angle = np.linalg.norm(want)
    if angle < np.pi - 1.2e-3:
        np.testing.assert_allclose(got, want, atol=1e-4)
    else:  # near pi: +-axis*pi are the same rotation; compare rotations
        assert np.linalg.norm(got) <= np.pi + 1e-4
        np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(), mat, atol=5e-3)


@SETTINGS
@given(quats)
def test_mat_to_rotvec_matches_scipy(q):
    _check_rotvec(Rotation.from_quat(q, scalar_first=True))


@SETTINGS
@given(units, st.floats(0.0, 2e-3))
def test_mat_to_rotvec_near_pi(axis, eps):
    _check_rotvec(Rotation.from_rotvec((np.pi - eps) * axis))


@SETTINGS
@given(units, st.floats(0.0, 1e-3))
def test_mat_to_rotvec_near_identity(axis, angle):
    _check_rotvec(Rotation.from_rotvec(angle * axis))


def test_mat_to_rotvec_exact_cases():
    np.testing.assert_array_equal(np.asarray(_rotvec(jnp.eye(3))), 0.0)
    for axis in np.eye(3):
        _check_rotvec(Rotation.from_rotvec(np.pi * axis))
        _check_rotvec(Rotation.from_rotvec(0.5 * np.pi * axis))


_from_rotvec = jax.jit(rot.rotvec_to_mat)


@SETTINGS
@given(units, st.floats(0.0, 3.1))
def test_rotvec_to_mat_matches_scipy_and_inverts(axis, angle):
    v = np.float32(angle) * axis.astype(np.float32)
    got = np.asarray(_from_rotvec(jnp.asarray(v)))
    np.testing.assert_allclose(got, Rotation.from_rotvec(v).as_matrix(), atol=1e-5)
    np.testing.assert_allclose(np.asarray(_rotvec(jnp.asarray(got))), v, atol=1e-4)


def test_rotvec_to_mat_zero_is_identity():
    np.testing.assert_allclose(np.asarray(_from_rotvec(jnp.zeros(3))), np.eye(3), atol=1e-6)
