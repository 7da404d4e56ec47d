"""Quaternions (w, x, y, z) against scipy.spatial.transform.Rotation and the seed's formulas."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nlpik.errors import NlpikError
from nlpik.spatial import (
    axis_angle_matrix_sym,
    quat_add,
    quat_conjugate,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_from_rpy,
    quat_identity,
    quat_inverse,
    quat_multiply,
    quat_norm,
    quat_normalize,
    quat_rotate,
    quat_to_axis_angle,
    quat_to_matrix,
    quat_to_matrix4,
    quat_to_matrix_sym,
    rotation_angle_between,
)

SETTINGS = settings(max_examples=60, deadline=None)

# ---- strategies: random unit quaternions, near the identity, near 180° ------------------------
_unit_float = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def _normalised(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


_random_axis = (
    st.tuples(_unit_float, _unit_float, _unit_float)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(_normalised)
)
axes = st.one_of(st.sampled_from([np.eye(3)[i] for i in range(3)]), _random_axis)
_random_quat = (
    st.tuples(_unit_float, _unit_float, _unit_float, _unit_float)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(_normalised)
)


def _from_axis_angle(axis, angle) -> np.ndarray:
    """(cos θ/2, sin θ/2 n), written here independently of the code under test."""
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis)])


_near_identity = st.builds(
    lambda a, t, s: s * _from_axis_angle(a, t),
    axes,
    st.floats(0.0, 1e-6),
    st.sampled_from([1.0, -1.0]),
)
_near_half_turn = st.builds(
    lambda a, e, s: s * _from_axis_angle(a, np.pi - e),
    axes,
    st.floats(0.0, 1e-6),
    st.sampled_from([1.0, -1.0]),
)
unit_quats = st.one_of(_random_quat, _near_identity, _near_half_turn)
any_quats = st.tuples(unit_quats, st.floats(0.05, 20.0)).map(lambda qs: qs[0] * qs[1])
vectors = st.tuples(*[st.floats(-10.0, 10.0)] * 3).map(np.array)


def scipy_rot(q) -> Rotation:
    return Rotation.from_quat(np.asarray(q), scalar_first=True)


def assert_same_rotation(p, q, atol=1e-9):
    """p and q are the same rotation: equal up to the sign of the quaternion."""
    p, q = np.asarray(p), np.asarray(q)
    assert min(np.abs(p - q).max(), np.abs(p + q).max()) < atol, (p, q)


# ---- the seed's algebra ------------------------------------------------------------------------
_BASIS = {
    "1": np.array([1.0, 0, 0, 0]),
    "i": np.array([0, 1.0, 0, 0]),
    "j": np.array([0, 0, 1.0, 0]),
    "k": np.array([0, 0, 0, 1.0]),
}
# Hamilton's table: i² = j² = k² = ijk = −1, ij = k, jk = i, ki = j, ji = −k, kj = −i, ik = −j.
_TABLE = {
    ("1", "1"): (1, "1"),
    ("1", "i"): (1, "i"),
    ("1", "j"): (1, "j"),
    ("1", "k"): (1, "k"),
    ("i", "1"): (1, "i"),
    ("i", "i"): (-1, "1"),
    ("i", "j"): (1, "k"),
    ("i", "k"): (-1, "j"),
    ("j", "1"): (1, "j"),
    ("j", "i"): (-1, "k"),
    ("j", "j"): (-1, "1"),
    ("j", "k"): (1, "i"),
    ("k", "1"): (1, "k"),
    ("k", "i"): (1, "j"),
    ("k", "j"): (-1, "i"),
    ("k", "k"): (-1, "1"),
}


@pytest.mark.parametrize("a,b", list(_TABLE))
def test_product_of_basis_elements_follows_hamilton_table(a, b):
    sign, c = _TABLE[(a, b)]
    np.testing.assert_array_equal(quat_multiply(_BASIS[a], _BASIS[b]), sign * _BASIS[c])


@SETTINGS
@given(any_quats, any_quats)
def test_product_equals_bilinear_expansion_over_basis_table(p, q):
    expected = np.zeros(4)
    for ia, a in enumerate("1ijk"):
        for ib, b in enumerate("1ijk"):
            sign, c = _TABLE[(a, b)]
            expected += p[ia] * q[ib] * sign * _BASIS[c]
    np.testing.assert_allclose(
        quat_multiply(p, q), expected, atol=1e-12 * (1 + np.abs(expected).max())
    )


@SETTINGS
@given(unit_quats, unit_quats)
def test_product_matches_scipy_composition_elementwise(p, q):
    # scipy's composition of quaternions is the Hamilton product: p * q applies q first.
    expected = (scipy_rot(p) * scipy_rot(q)).as_quat(scalar_first=True)
    np.testing.assert_allclose(quat_multiply(p, q), expected, atol=1e-12)


@SETTINGS
@given(any_quats, any_quats)
def test_product_matches_seed_formula_written_out(p, q):
    theta, u = p[0], p[1:]
    phi, v = q[0], q[1:]
    w = theta * phi - (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])
    cross = np.array(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )
    xyz = theta * v + phi * u + cross
    np.testing.assert_allclose(
        quat_multiply(p, q), np.concatenate([[w], xyz]), rtol=1e-12, atol=1e-12
    )


def test_product_is_not_commutative():
    i, j = _BASIS["i"], _BASIS["j"]
    assert not np.allclose(quat_multiply(i, j), quat_multiply(j, i))


@SETTINGS
@given(unit_quats, unit_quats)
def test_product_of_unit_quaternions_has_unit_norm(p, q):
    assert abs(np.linalg.norm(quat_multiply(p, q)) - 1.0) < 1e-12


@SETTINGS
@given(any_quats, any_quats)
def test_norm_is_multiplicative(p, q):
    assert quat_norm(quat_multiply(p, q)) == pytest.approx(quat_norm(p) * quat_norm(q), rel=1e-12)


@SETTINGS
@given(any_quats)
def test_norm_matches_seed_formula(p):
    theta, u = p[0], p[1:]
    assert quat_norm(p) == pytest.approx(np.sqrt(theta * theta + u @ u), rel=1e-14)


@SETTINGS
@given(any_quats, any_quats)
def test_sum_matches_seed_formula(p, q):
    expected = [p[0] + q[0], p[1] + q[1], p[2] + q[2], p[3] + q[3]]
    np.testing.assert_array_equal(quat_add(p, q), expected)


@SETTINGS
@given(any_quats)
def test_normalize_gives_unit_norm_and_same_direction(q):
    n = quat_normalize(q)
    assert abs(np.sqrt(n @ n) - 1.0) < 1e-14
    assert n @ q > 0 and np.allclose(np.cross(n[1:], q[1:]), 0, atol=1e-9 * np.linalg.norm(q))


def test_normalize_rejects_zero_quaternion():
    with pytest.raises(NlpikError, match="zero quaternion"):
        quat_normalize([0.0, 0.0, 0.0, 0.0])


@SETTINGS
@given(any_quats)
def test_inverse_times_quaternion_is_identity_both_sides(q):
    inv = quat_inverse(q)
    np.testing.assert_allclose(quat_multiply(q, inv), [1, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(quat_multiply(inv, q), [1, 0, 0, 0], atol=1e-12)


@SETTINGS
@given(unit_quats)
def test_conjugate_of_unit_quaternion_is_scipy_inverse(q):
    np.testing.assert_allclose(
        quat_conjugate(q), scipy_rot(q).inv().as_quat(scalar_first=True), atol=1e-14
    )


def test_inverse_rejects_zero_quaternion():
    with pytest.raises(NlpikError):
        quat_inverse(np.zeros(4))


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 5))])
def test_wrong_last_axis_is_rejected(bad):
    with pytest.raises(NlpikError, match="length 4"):
        quat_multiply(bad, bad)


def test_identity_is_neutral_and_broadcasts():
    ident = quat_identity((2, 3))
    assert ident.shape == (2, 3, 4)
    q = _normalised([0.3, -0.2, 0.8, 0.1])
    np.testing.assert_allclose(quat_multiply(ident, q), np.broadcast_to(q, (2, 3, 4)))


# ---- matrices ----------------------------------------------------------------------------------
@SETTINGS
@given(unit_quats)
def test_matrix_matches_scipy(q):
    np.testing.assert_allclose(quat_to_matrix(q), scipy_rot(q).as_matrix(), atol=1e-12)


@SETTINGS
@given(unit_quats)
def test_matrix4_is_homogeneous_with_rotation_block(q):
    M = quat_to_matrix4(q)
    assert M.shape == (4, 4)
    np.testing.assert_allclose(M[:3, :3], scipy_rot(q).as_matrix(), atol=1e-12)
    np.testing.assert_array_equal(M[3], [0, 0, 0, 1])
    np.testing.assert_array_equal(M[:3, 3], [0, 0, 0])


@SETTINGS
@given(unit_quats, unit_quats)
def test_product_corresponds_to_matrix_product(p, q):
    np.testing.assert_allclose(
        quat_to_matrix(quat_multiply(p, q)), quat_to_matrix(p) @ quat_to_matrix(q), atol=1e-12
    )


@SETTINGS
@given(unit_quats)
def test_quat_matrix_quat_round_trip_up_to_sign(q):
    back = quat_from_matrix(quat_to_matrix(q))
    assert back[0] >= 0.0
    assert_same_rotation(back, q, atol=1e-8)


@SETTINGS
@given(unit_quats)
def test_from_matrix_matches_scipy_up_to_sign(q):
    M = scipy_rot(q).as_matrix()
    assert_same_rotation(
        quat_from_matrix(M), Rotation.from_matrix(M).as_quat(scalar_first=True), atol=1e-8
    )


@SETTINGS
@given(st.tuples(*[st.floats(-3.0, 3.0)] * 3).filter(lambda v: np.linalg.norm(v) < 1.0))
def test_from_matrix_seed_branch_formula_where_trace_is_large(rotvec):
    # For rotations under 1 rad the seed's formula is well conditioned; check it term by term.
    M = Rotation.from_rotvec(rotvec).as_matrix()
    M4 = np.eye(4)
    M4[:3, :3] = M
    s = np.sqrt(M4[0, 0] + M4[1, 1] + M4[2, 2] + M4[3, 3]) / 2
    expected = [
        s,
        (M4[2, 1] - M4[1, 2]) / (4 * s),
        (M4[0, 2] - M4[2, 0]) / (4 * s),
        (M4[1, 0] - M4[0, 1]) / (4 * s),
    ]
    np.testing.assert_allclose(quat_from_matrix(M4), expected, atol=1e-12)


_HALF_TURN_AXES = [
    np.eye(3)[0],
    np.eye(3)[1],
    np.eye(3)[2],
    _normalised([1, 1, 0]),
    _normalised([1, -2, 3]),
    _normalised([-0.3, 0.1, -0.9]),
]


@pytest.mark.parametrize("angle_offset", [0.0, 1e-9, 1e-6])
@pytest.mark.parametrize("axis", _HALF_TURN_AXES, ids=lambda a: np.array2string(a, precision=2))
def test_from_matrix_near_half_turn_is_finite_and_correct(axis, angle_offset):
    R = Rotation.from_rotvec(axis * (np.pi - angle_offset))
    M = R.as_matrix()
    assert np.trace(M) < -1 + 1e-5  # the seed's s = sqrt(trace + 1)/2 is ~0 here
    q = quat_from_matrix(M)
    assert np.all(np.isfinite(q))
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    assert_same_rotation(q, R.as_quat(scalar_first=True), atol=1e-8)
    np.testing.assert_allclose(Rotation.from_quat(q, scalar_first=True).as_matrix(), M, atol=1e-12)


def test_from_matrix_is_batched_and_accepts_homogeneous():
    R = Rotation.random(24, random_state=3)
    M = R.as_matrix().reshape(2, 3, 4, 3, 3)
    q = quat_from_matrix(M)
    assert q.shape == (2, 3, 4, 4)
    assert np.all(q[..., 0] >= 0)
    expected = R.as_quat(scalar_first=True, canonical=True).reshape(2, 3, 4, 4)
    np.testing.assert_allclose(q, expected, atol=1e-10)
    H = np.tile(np.eye(4), (24, 1, 1))
    H[:, :3, :3] = R.as_matrix()
    H[:, :3, 3] = 5.0  # the translation must not matter
    np.testing.assert_allclose(quat_from_matrix(H), expected.reshape(24, 4), atol=1e-10)


def test_from_matrix_rejects_wrong_shape():
    with pytest.raises(NlpikError, match="rotation matrix"):
        quat_from_matrix(np.eye(2))


# ---- rotating vectors, axis-angle, rpy ---------------------------------------------------------
@SETTINGS
@given(unit_quats, vectors)
def test_rotate_equals_matrix_times_vector(q, v):
    expected = scipy_rot(q).as_matrix() @ v
    np.testing.assert_allclose(quat_rotate(q, v), expected, atol=1e-11)
    np.testing.assert_allclose(quat_rotate(q, v), scipy_rot(q).apply(v), atol=1e-11)


def test_rotate_broadcasts_quaternions_against_vectors():
    R = Rotation.random(5, random_state=1)
    v = np.random.default_rng(1).normal(size=(7, 3))
    out = quat_rotate(R.as_quat(scalar_first=True)[:, None, :], v[None, :, :])
    assert out.shape == (5, 7, 3)
    for a in range(5):
        np.testing.assert_allclose(out[a], R[a].apply(v), atol=1e-12)


@SETTINGS
@given(axes, st.floats(-2 * np.pi, 2 * np.pi), st.floats(0.1, 5.0))
def test_from_axis_angle_matches_scipy_rotvec_for_any_axis_length(axis, angle, scale):
    q = quat_from_axis_angle(axis * scale, angle)
    np.testing.assert_allclose(
        q, Rotation.from_rotvec(axis * angle).as_quat(scalar_first=True), atol=1e-12
    )


@SETTINGS
@given(unit_quats)
def test_axis_angle_round_trip(q):
    axis, angle = quat_to_axis_angle(q)
    assert 0.0 <= angle <= np.pi + 1e-15
    assert abs(np.linalg.norm(axis) - 1.0) < 1e-12
    assert_same_rotation(quat_from_axis_angle(axis, angle), q, atol=1e-9)
    expected_angle = scipy_rot(q).magnitude()
    assert angle == pytest.approx(expected_angle, abs=1e-9)
    if 1e-6 < angle < np.pi - 1e-6:  # the axis is defined (and unique up to sign at π)
        np.testing.assert_allclose(axis * angle, scipy_rot(q).as_rotvec(), atol=1e-8)


def test_axis_angle_of_identity_is_zero_angle_with_unit_axis():
    axis, angle = quat_to_axis_angle([1.0, 0, 0, 0])
    assert angle == 0.0 and np.linalg.norm(axis) == pytest.approx(1.0)
    axis, angle = quat_to_axis_angle([-1.0, 0, 0, 0])
    assert angle == 0.0


def test_axis_angle_batched_shapes():
    axis = np.random.default_rng(0).normal(size=(4, 3))
    angle = np.linspace(0.1, 3.0, 4)
    q = quat_from_axis_angle(axis, angle)
    assert q.shape == (4, 4)
    a, t = quat_to_axis_angle(q)
    assert a.shape == (4, 3) and t.shape == (4,)
    np.testing.assert_allclose(t, angle, atol=1e-12)
    np.testing.assert_allclose(a, axis / np.linalg.norm(axis, axis=1, keepdims=True), atol=1e-12)
    # one axis, many angles
    assert quat_from_axis_angle([0, 0, 1], angle).shape == (4, 4)


def test_from_axis_angle_rejects_zero_axis():
    with pytest.raises(NlpikError, match="axis"):
        quat_from_axis_angle([0.0, 0.0, 0.0], 1.0)


@SETTINGS
@given(st.floats(-np.pi, np.pi), st.floats(-np.pi / 2, np.pi / 2), st.floats(-np.pi, np.pi))
def test_from_rpy_matches_scipy_extrinsic_xyz(roll, pitch, yaw):
    expected = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
    np.testing.assert_allclose(
        quat_to_matrix(quat_from_rpy(roll, pitch, yaw)), expected, atol=1e-12
    )


@SETTINGS
@given(unit_quats, unit_quats)
def test_rotation_angle_between_matches_scipy_relative_magnitude(p, q):
    expected = (scipy_rot(p).inv() * scipy_rot(q)).magnitude()
    # arccos near 1 loses about half the digits; 1e-7 rad is far below any goal tolerance.
    assert rotation_angle_between(p, q) == pytest.approx(expected, abs=1e-7)
    assert rotation_angle_between(p, -q) == pytest.approx(expected, abs=1e-7)


# ---- symbolic versions (CasADi) -----------------------------------------------------------------
@SETTINGS
@given(axes, st.floats(-2 * np.pi, 2 * np.pi))
def test_axis_angle_matrix_sym_matches_scipy(axis, angle):
    t = ca.SX.sym("t")
    f = ca.Function("R", [t], [axis_angle_matrix_sym(axis, t)])
    np.testing.assert_allclose(
        np.array(f(angle)), Rotation.from_rotvec(axis * angle).as_matrix(), atol=1e-12
    )


@pytest.mark.parametrize("i", range(3))
def test_axis_angle_matrix_sym_of_basis_axis_has_constant_zeros_off_the_elementary_rotation(i):
    t = ca.SX.sym("t")
    R = ca.SX(axis_angle_matrix_sym(np.eye(3)[i], t))
    others = [k for k in range(3) if k != i]
    assert float(ca.evalf(R[i, i])) == 1.0 and ca.depends_on(R[others[0], others[0]], t)
    for k in others:
        assert R[i, k].is_zero() and R[k, i].is_zero()
    f = ca.Function("R", [t], [R])
    np.testing.assert_allclose(
        np.array(f(0.7)), Rotation.from_rotvec(np.eye(3)[i] * 0.7).as_matrix(), atol=1e-14
    )


@SETTINGS
@given(unit_quats)
def test_quat_to_matrix_sym_matches_scipy(q):
    qs = ca.SX.sym("q", 4)
    f = ca.Function("M", [qs], [quat_to_matrix_sym(qs)])
    np.testing.assert_allclose(np.array(f(q)), scipy_rot(q).as_matrix(), atol=1e-12)


def test_axis_angle_matrix_is_scipys_rotation_vector():
    from nlpik.spatial import axis_angle_matrix, axis_angle_rows

    rng = np.random.default_rng(11)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        angle = rng.uniform(-4, 4)
        ref = Rotation.from_rotvec(n * angle).as_matrix()
        np.testing.assert_allclose(axis_angle_matrix(n, angle), ref, atol=1e-14)
        np.testing.assert_allclose(np.array(axis_angle_rows(n, angle)), ref, atol=1e-14)
