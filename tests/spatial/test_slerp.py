"""Slerp (the seed's formula) and Shoemake's squad, against scipy's Rotation and Slerp."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from nlpik.spatial import slerp, squad, squad_control_points

SETTINGS = settings(max_examples=60, deadline=None)

# ---- strategies (as in test_quaternion.py) ------------------------------------------------------
_unit_float = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def _normalised(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _from_axis_angle(axis, angle) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis)])


axes = (
    st.tuples(_unit_float, _unit_float, _unit_float)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(_normalised)
)
unit_quats = (
    st.tuples(_unit_float, _unit_float, _unit_float, _unit_float)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(_normalised)
)
fractions = st.floats(0.0, 1.0)
# a pair (p, q) whose rotations differ by a tiny angle, with q on either hemisphere of p
close_pairs = st.builds(
    lambda p, a, t, s: (p, s * _mul(p, _from_axis_angle(a, t))),
    unit_quats,
    axes,
    st.sampled_from([0.0, 1e-12, 1e-9, 1e-7, 1e-5]),
    st.sampled_from([1.0, -1.0]),
)


def _mul(p, q):
    """Hamilton product via scipy (independent of the code under test)."""
    return (
        Rotation.from_quat(p, scalar_first=True) * Rotation.from_quat(q, scalar_first=True)
    ).as_quat(scalar_first=True)


def rot(q) -> Rotation:
    return Rotation.from_quat(np.asarray(q), scalar_first=True)


def assert_same_rotation(p, q, atol=1e-9):
    p, q = np.asarray(p), np.asarray(q)
    assert min(np.abs(p - q).max(), np.abs(p + q).max()) < atol, (p, q)


# ---- slerp -------------------------------------------------------------------------------------
@SETTINGS
@given(unit_quats, unit_quats)
def test_slerp_endpoints_are_the_inputs(p, q):
    np.testing.assert_allclose(slerp(p, q, 0.0), p, atol=1e-12)
    assert_same_rotation(slerp(p, q, 1.0), q, atol=1e-12)
    np.testing.assert_allclose(slerp(p, q, 1.0, shortest=False), q, atol=1e-9)


@SETTINGS
@given(unit_quats, unit_quats, fractions)
def test_slerp_result_has_unit_norm(p, q, u):
    assert abs(np.linalg.norm(slerp(p, q, u)) - 1.0) < 1e-12


@SETTINGS
@given(unit_quats, unit_quats, fractions)
def test_slerp_has_constant_angular_velocity_along_shortest_arc(p, q, u):
    # p⁻¹ slerp(p, q, u) = exp(u log(p⁻¹ q)): the relative rotation vector scales linearly in u.
    rel = (rot(p).inv() * rot(q)).as_rotvec()  # scipy picks the arc of angle <= π
    step = (rot(p).inv() * rot(slerp(p, q, u))).as_rotvec()
    np.testing.assert_allclose(step, u * rel, atol=1e-9)


@SETTINGS
@given(unit_quats, unit_quats)
def test_slerp_angle_grows_linearly_in_u(p, q):
    us = np.linspace(0.0, 1.0, 11)
    path = slerp(p, q, us)
    angles = (rot(p).inv() * rot(path)).magnitude()
    total = (rot(p).inv() * rot(q)).magnitude()
    np.testing.assert_allclose(angles, us * total, atol=1e-8)


@SETTINGS
@given(unit_quats, unit_quats, fractions)
def test_slerp_of_q_and_minus_q_give_the_same_path(p, q, u):
    assert_same_rotation(slerp(p, q, u), slerp(p, -q, u), atol=1e-12)
    assert_same_rotation(slerp(p, q, u), slerp(-p, q, u), atol=1e-12)


@SETTINGS
@given(unit_quats, unit_quats, fractions)
def test_slerp_matches_seed_formula_on_the_near_hemisphere(p, q, u):
    if p @ q < 0:
        q = -q
    omega = np.arccos(np.clip(p @ q, -1, 1))
    if omega < 1e-3:  # the seed's formula is 0/0 there; covered by the near-identical tests
        return
    expected = p * np.sin((1 - u) * omega) / np.sin(omega) + q * np.sin(omega * u) / np.sin(omega)
    np.testing.assert_allclose(slerp(p, q, u), expected, atol=1e-11)


@SETTINGS
@given(unit_quats, unit_quats, fractions)
def test_slerp_matches_scipy_slerp(p, q, u):
    ref = Slerp([0.0, 1.0], Rotation.concatenate([rot(p), rot(q)]))([u])[0]
    assert_same_rotation(slerp(p, q, u), ref.as_quat(scalar_first=True), atol=1e-9)


@SETTINGS
@given(unit_quats, unit_quats)
def test_slerp_without_shortest_follows_the_great_circle_through_q(p, q):
    # The midpoint of the great-circle arc from p to q (not flipped) is (p + q)/|p + q|.
    if np.linalg.norm(p + q) < 1e-3:
        return
    np.testing.assert_allclose(
        slerp(p, q, 0.5, shortest=False), (p + q) / np.linalg.norm(p + q), atol=1e-10
    )
    s = p if p @ q >= 0 else -p  # the shortest arc flips q when p·q < 0: midpoint ±(p − q)/|p − q|
    flipped = s + q
    assert_same_rotation(slerp(p, q, 0.5), flipped / np.linalg.norm(flipped), atol=1e-10)


@SETTINGS
@given(unit_quats, fractions)
def test_slerp_of_identical_and_antipodal_inputs_is_the_input_without_nan(p, u):
    for q in (p, -p):
        out = slerp(p, q, u)
        assert np.all(np.isfinite(out))
        assert_same_rotation(out, p, atol=1e-12)


@SETTINGS
@given(close_pairs, fractions)
def test_slerp_of_near_identical_or_near_antipodal_inputs_is_finite_and_between(pair, u):
    p, q = pair
    out = slerp(p, q, u)
    assert np.all(np.isfinite(out))
    assert abs(np.linalg.norm(out) - 1.0) < 1e-12
    total = (rot(p).inv() * rot(q)).magnitude()
    to_p = (rot(p).inv() * rot(out)).magnitude()
    to_q = (rot(out).inv() * rot(q)).magnitude()
    assert to_p <= total + 1e-7 and to_q <= total + 1e-7


def test_slerp_broadcasts_batched_shapes():
    R = Rotation.random(6, random_state=5).as_quat(scalar_first=True)
    p, q = R[:3], R[3:]
    u = np.linspace(0, 1, 5)
    assert slerp(p[0], q[0], u).shape == (5, 4)  # one pair, many u
    assert slerp(p, q, 0.3).shape == (3, 4)  # many pairs, one u
    grid = slerp(p[:, None, :], q[:, None, :], u[None, :])
    assert grid.shape == (3, 5, 4)
    for a in range(3):
        for b in range(5):
            np.testing.assert_allclose(grid[a, b], slerp(p[a], q[a], u[b]), atol=1e-14)


# ---- squad -------------------------------------------------------------------------------------
def _random_keys(seed: int, n: int, max_step: float = 1.5) -> np.ndarray:
    """Keys q_0..q_{n-1} with relative turns up to ``max_step`` rad and random signs."""
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed)
    keys = [R]
    for _ in range(n - 1):
        axis = _normalised(rng.normal(size=3))
        keys.append(keys[-1] * Rotation.from_rotvec(axis * rng.uniform(0.2, max_step)))
    q = Rotation.concatenate(keys).as_quat(scalar_first=True)
    return q * rng.choice([-1.0, 1.0], size=(n, 1))


def _body_angular_velocity(curve, t: float, h: float, side: int) -> np.ndarray:
    """One-sided finite difference ω ≈ rotvec(R(t)⁻¹ R(t ± h)) / ±h of a quaternion curve
    [rad/unit t]."""
    a, b = (t - h, t) if side < 0 else (t, t + h)
    return (rot(curve(a)).inv() * rot(curve(b))).as_rotvec() / h


@pytest.mark.parametrize("seed", range(4))
def test_squad_passes_through_its_keys(seed):
    keys = _random_keys(seed, 5)
    for i, k in enumerate(keys):
        assert_same_rotation(squad(keys, float(i)), k, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_squad_is_continuous_across_keys(seed):
    keys = _random_keys(seed, 5)
    for i in range(1, 4):
        before, after = squad(keys, i - 1e-9), squad(keys, i + 1e-9)
        assert (rot(before).inv() * rot(after)).magnitude() < 1e-7


@pytest.mark.parametrize("seed", range(4))
def test_squad_angular_velocity_is_continuous_across_interior_keys(seed):
    keys = _random_keys(seed, 5)
    h = 1e-5

    def curve(t):
        return squad(keys, t)

    for i in range(1, 4):
        left = _body_angular_velocity(curve, i, h, -1)
        right = _body_angular_velocity(curve, i, h, +1)
        assert np.linalg.norm(left) > 0.05  # it moves through the key
        assert np.linalg.norm(left - right) < 1e-3 * (1 + np.linalg.norm(left)), (i, left, right)


@pytest.mark.parametrize("seed", range(4))
def test_piecewise_slerp_fails_the_angular_velocity_check_that_squad_passes(seed):
    # The check above has power: plain slerp between keys has a velocity jump at each key.
    keys = _random_keys(seed, 5)
    h = 1e-5

    def curve(t):
        i = min(int(np.floor(t)), len(keys) - 2)
        return slerp(keys[i], keys[i + 1], t - i)

    jumps = [
        np.linalg.norm(
            _body_angular_velocity(curve, i, h, -1) - _body_angular_velocity(curve, i, h, +1)
        )
        for i in range(1, 4)
    ]
    assert max(jumps) > 0.05


def test_squad_control_points_match_shoemakes_formula():
    keys = _random_keys(7, 5)
    s = squad_control_points(keys)
    assert s.shape == keys.shape
    R = rot(keys)
    assert_same_rotation(s[0], keys[0], atol=1e-14)
    assert_same_rotation(s[-1], keys[-1], atol=1e-14)
    for i in range(1, len(keys) - 1):
        # log of a unit quaternion is half its rotation vector; exp of a pure quaternion v is the
        # rotation by 2v, so s_i = q_i · Rot(−(rotvec(q_i⁻¹q_{i+1}) + rotvec(q_i⁻¹q_{i−1})) / 4).
        a = (R[i].inv() * R[i + 1]).as_rotvec()
        b = (R[i].inv() * R[i - 1]).as_rotvec()
        expected = R[i] * Rotation.from_rotvec(-(a + b) / 4.0)
        assert_same_rotation(s[i], expected.as_quat(scalar_first=True), atol=1e-12)


def test_squad_with_two_keys_is_slerp():
    keys = _random_keys(3, 2)
    t = np.linspace(0, 1, 9)
    for a, b in zip(squad(keys, t), slerp(keys[0], keys[1], t), strict=True):
        assert_same_rotation(a, b, atol=1e-12)


def test_squad_does_not_depend_on_key_signs():
    keys = _random_keys(11, 4)
    flipped = keys * np.array([[1.0], [-1.0], [1.0], [-1.0]])
    t = np.linspace(0, 3, 31)
    for a, b in zip(squad(keys, t), squad(flipped, t), strict=True):
        assert_same_rotation(a, b, atol=1e-12)


def test_squad_broadcasts_over_parameter_shape():
    keys = _random_keys(2, 4)
    t = np.array([[0.0, 0.5, 1.0], [1.5, 2.25, 3.0]])
    out = squad(keys, t)
    assert out.shape == (2, 3, 4)
    for a in range(2):
        for b in range(3):
            np.testing.assert_allclose(out[a, b], squad(keys, t[a, b]), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-12)


def test_squad_needs_two_keys():
    with pytest.raises(ValueError, match="two keys"):
        squad(_random_keys(0, 1), 0.0)
