"""Orientation inbetweening: slerp, squad and the comparisons.

Orientation inbetweening: slerp against scipy's Slerp and at constant angular velocity,
degenerate inputs, squad through its keys and C1, the labelled comparisons.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from nlpik.motion.orientation import (
    angular_speed,
    euler_lerp,
    interpolate_keys,
    key_parameter,
    matrix_lerp,
)
from nlpik.motion.velocity import velocity_curve
from nlpik.spatial import quat_to_matrix, slerp, squad


def wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat()
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def rot(q) -> Rotation:
    q = np.asarray(q)
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def test_slerp_matches_scipy_and_turns_at_constant_angular_velocity():
    keys = Rotation.random(4, random_state=1)
    q = wxyz(keys)
    kappa = np.linspace(0, 3, 301)
    ours = interpolate_keys(q, kappa, "slerp")
    ref = Slerp([0, 1, 2, 3], keys)(kappa)
    assert np.allclose(np.abs(np.sum(ours * wxyz(ref), axis=1)), 1.0, atol=1e-12)
    w = angular_speed(quat_to_matrix(ours[:101]), 0.01)  # first segment
    assert np.allclose(w, w.mean(), rtol=1e-6)


@pytest.mark.parametrize("eps", [0.0, 1e-9, 1e-7, 1e-5])
def test_slerp_near_identical_and_antipodal_inputs_stay_finite_and_unit(eps):
    p = wxyz(Rotation.random(random_state=3))
    q = wxyz(rot(p) * Rotation.from_rotvec([eps, 0, 0]))
    u = np.linspace(0, 1, 11)
    for a, b in ((p, q), (p, -q)):  # -q: the same rotation, antipodal quaternion
        out = slerp(a, b, u)
        assert np.all(np.isfinite(out)) and np.allclose(
            np.linalg.norm(out, axis=1), 1.0, atol=1e-15
        )
        assert np.allclose(
            rot(out).magnitude() * 0 + (rot(out) * rot(p).inv()).magnitude(), u * eps, atol=1e-9
        )


def test_slerp_half_turn_is_finite_and_unit():
    p = np.array([1.0, 0, 0, 0])
    q = np.array([0.0, 0, 0, 1])  # pi about z: p.q = 0
    out = slerp(p, q, np.linspace(0, 1, 5))
    assert np.all(np.isfinite(out)) and np.allclose(np.linalg.norm(out, axis=1), 1.0)
    assert np.allclose(rot(out).magnitude(), np.linspace(0, np.pi, 5))


def test_squad_passes_through_its_keys_and_is_c1():
    keys = wxyz(Rotation.random(5, random_state=7))
    assert np.allclose(
        np.abs(np.sum(interpolate_keys(keys, np.arange(5.0)) * keys, axis=1)), 1.0, atol=1e-12
    )
    h = 1e-6
    for k in (1, 2, 3):  # angular velocity just before and just after each interior key
        a = rot(squad(keys, np.array([k - 2 * h, k - h])))
        b = rot(squad(keys, np.array([k + h, k + 2 * h])))
        w_before = (a[1] * a[0].inv()).as_rotvec() / h
        w_after = (b[1] * b[0].inv()).as_rotvec() / h
        assert np.allclose(w_before, w_after, atol=1e-4 * max(1.0, np.linalg.norm(w_after)))
    # slerp, by contrast, has a kink at the keys
    s = interpolate_keys(keys, np.array([2 - 2 * h, 2 - h, 2 + h, 2 + 2 * h]), "slerp")
    w1 = (rot(s[1]) * rot(s[0]).inv()).as_rotvec() / h
    w2 = (rot(s[3]) * rot(s[2]).inv()).as_rotvec() / h
    assert np.linalg.norm(w1 - w2) > 1e-2


def test_key_parameter_hits_keys_at_their_times_and_eases_between():
    kt = np.array([0.0, 1.0, 3.0])
    v = velocity_curve("sine")
    assert np.array_equal(key_parameter(kt, kt, v), [0.0, 1.0, 2.0])
    assert key_parameter(kt, 2.0, v) == pytest.approx(1.5)
    assert key_parameter(kt, 1.5, v) == pytest.approx(1 + (1 - np.cos(np.pi * 0.25)) / 2)
    assert np.array_equal(key_parameter(kt, [-1.0, 5.0], v), [0.0, 2.0])


def test_comparisons_matrix_lerp_shrinks_and_euler_lerp_turns_unevenly():
    a = Rotation.identity()
    b = Rotation.from_euler("ZYX", [2.0, 1.0, 0.5])
    keys = wxyz(Rotation.concatenate([a, b]))
    kappa = np.linspace(0, 1, 201)
    M = matrix_lerp(keys, kappa)
    det = np.linalg.det(M)
    assert det[0] == pytest.approx(1) and det[-1] == pytest.approx(1) and det.min() < 0.6
    E = euler_lerp(keys, kappa)
    assert np.allclose(np.linalg.norm(E, axis=1), 1.0)
    assert np.allclose(np.abs(np.sum(E[[0, -1]] * keys, axis=1)), 1.0, atol=1e-12)
    w = angular_speed(quat_to_matrix(E), 1 / 200)
    assert w.max() / w.min() > 1.05  # slerp's is constant (tested above)
