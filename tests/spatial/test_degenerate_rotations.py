"""Slerp at Ω → π and the angle between nearly equal or nearly opposite rotations.

Against closed forms and scipy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from nlpik.spatial import rotation_angle_between, slerp

SETTINGS = settings(max_examples=40, deadline=None)
_f = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
unit_quats = (
    st.tuples(_f, _f, _f, _f)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: np.asarray(v) / np.linalg.norm(v))
)
axes = (
    st.tuples(_f, _f, _f)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: np.asarray(v) / np.linalg.norm(v))
)


def compose(p, axis, angle) -> np.ndarray:
    """P ⊗ (cos(angle/2), sin(angle/2) axis), by scipy (independent of the code under test)."""
    r = Rotation.from_quat(p, scalar_first=True) * Rotation.from_rotvec(np.asarray(axis) * angle)
    q = r.as_quat(scalar_first=True)
    # the sign on p's hemisphere, so angle <= π stays angle/2 on S³
    return q if np.dot(q, p) >= 0 else -q


def sphere_angle(a, b) -> float:
    """Angle between unit 4-vectors, atan2 form."""
    return math.atan2(np.linalg.norm(b - np.dot(a, b) * a), np.dot(a, b))


# ---- slerp(p, -p) and near it ----------------------------------------------------------------
@SETTINGS
@given(unit_quats)
def test_slerp_to_the_antipode_is_a_unit_great_circle_half_turn(p):
    u = np.linspace(0.0, 1.0, 11)
    out = slerp(p, -p, u, shortest=False)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(out[0], p, atol=1e-15)
    np.testing.assert_allclose(out[-1], -p, atol=1e-14)
    # a great circle at constant speed: angle πu from p, in one plane through p
    np.testing.assert_allclose([sphere_angle(p, o) for o in out], np.pi * u, atol=1e-12)
    r = out[5]  # the quarter point is orthogonal to p and spans the plane with it
    np.testing.assert_allclose(np.dot(r, p), 0.0, atol=1e-14)
    np.testing.assert_allclose(
        out, np.outer(np.cos(np.pi * u), p) + np.outer(np.sin(np.pi * u), r), atol=1e-13
    )


@SETTINGS
@given(unit_quats, st.floats(0.0, 1.0))
def test_slerp_to_the_antipode_turns_once_about_the_body_x_axis_like_scipy(p, u):
    out = slerp(p, -p, u, shortest=False)
    expected = Rotation.from_quat(p, scalar_first=True) * Rotation.from_rotvec(
        [2 * np.pi * u, 0.0, 0.0]
    )
    np.testing.assert_allclose(
        Rotation.from_quat(out, scalar_first=True).as_matrix(), expected.as_matrix(), atol=1e-12
    )


@SETTINGS
@given(unit_quats, axes, st.sampled_from([1e-3, 1e-6, 1e-8, 1e-11, 1e-14]))
def test_slerp_near_the_antipode_is_finite_unit_and_uniform(p, axis, eps):
    # q = −(p ⊗ a small turn ε): Ω = π − ε/2, and the great circle through p and q is well defined
    q = -compose(p, axis, eps)
    omega = math.pi - eps / 2
    u = np.linspace(0.0, 1.0, 9)
    out = slerp(p, q, u, shortest=False)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(out[-1], q, atol=1e-9)
    np.testing.assert_allclose([sphere_angle(p, o) for o in out], omega * u, atol=1e-9)
    # and the shortest path from p to q is the tiny turn itself (scipy's Slerp)
    short = slerp(p, q, 0.5)
    expected = Rotation.from_quat(p, scalar_first=True) * Rotation.from_rotvec(axis * eps / 2)
    np.testing.assert_allclose(
        Rotation.from_quat(short, scalar_first=True).as_matrix(), expected.as_matrix(), atol=1e-12
    )


# ---- the angle between two rotations ---------------------------------------------------------
@pytest.mark.parametrize("angle", [1e-7, 3e-8, 1e-8, 1e-9, 1e-12])
def test_rotation_angle_between_is_exact_for_tiny_angles(angle):
    rng = np.random.default_rng(int(-math.log10(angle) * 10))
    for _ in range(20):
        p = rng.normal(size=4)
        p /= np.linalg.norm(p)
        axis = rng.normal(size=3)
        q = compose(p, axis / np.linalg.norm(axis), angle)
        # q's components are rounded to 1e-16, which moves the angle by at most ~4e-16 rad
        assert abs(rotation_angle_between(p, q) - angle) <= 1e-15 + 1e-6 * angle


@pytest.mark.parametrize("delta", [1e-3, 1e-7, 1e-9, 0.0])
def test_rotation_angle_between_is_exact_near_a_half_turn(delta):
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.normal(size=4)
        p /= np.linalg.norm(p)
        axis = rng.normal(size=3)
        q = compose(p, axis / np.linalg.norm(axis), math.pi - delta)
        assert abs(rotation_angle_between(p, q) - (math.pi - delta)) <= 2e-15
        # q and −q: one rotation
        assert abs(rotation_angle_between(p, -q) - (math.pi - delta)) <= 2e-15


@SETTINGS
@given(unit_quats, unit_quats)
def test_rotation_angle_between_matches_scipy_everywhere(p, q):
    rel = Rotation.from_quat(p, scalar_first=True).inv() * Rotation.from_quat(q, scalar_first=True)
    assert rotation_angle_between(p, q) == pytest.approx(rel.magnitude(), abs=1e-12)
