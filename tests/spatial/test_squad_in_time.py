"""Squad through keys at uneven times: the angular velocity is continuous in time across every key
and matches scipy's ``RotationSpline`` (an independent C² rotation spline) at the keys; evenly
spaced keys give Shoemake's squad unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, RotationSpline

from nlpik.errors import SpatialError
from nlpik.spatial import squad, squad_control_points, squad_tangent_controls


def rot(q) -> Rotation:
    return Rotation.from_quat(np.asarray(q), scalar_first=True)


def keys_of(seed: int, n: int, step: float = 1.0) -> np.ndarray:
    """n keys, each turned from the last by up to ``step`` rad about a random axis."""
    rng = np.random.default_rng(seed)
    r = [Rotation.random(random_state=seed)]
    for _ in range(n - 1):
        axis = rng.normal(size=3)
        r.append(r[-1] * Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0.3, step)))
    return Rotation.concatenate(r).as_quat(scalar_first=True)


def omega(curve, t: float, side: int, h: float = 1e-6) -> np.ndarray:
    """World-frame angular velocity [rad/s] by a one-sided difference: rotvec(R(b) R(a)⁻¹)/h."""
    a, b = (t - h, t) if side < 0 else (t, t + h)
    return (rot(curve(b)) * rot(curve(a)).inv()).as_rotvec() / h


TIMES = np.array([0.0, 1.0, 4.0])


@pytest.mark.parametrize("seed", range(6))
def test_angular_velocity_either_side_of_an_uneven_key_agrees_within_1_percent(seed):
    q = keys_of(seed, 3)

    def curve(t):
        return squad(q, t, TIMES)

    left, right = omega(curve, 1.0, -1), omega(curve, 1.0, +1)
    assert np.linalg.norm(left) > 0.05
    assert np.linalg.norm(left - right) <= 0.01 * np.linalg.norm(right), (left, right)
    # squad in its spline parameter (keys taken as evenly spaced, then stretched to the times)
    # jumps there by the ratio of the intervals: what the check above guards against
    kappa = np.interp
    stretched = lambda t: squad(q, kappa(t, TIMES, [0.0, 1.0, 2.0]))  # noqa: E731
    l2, r2 = omega(stretched, 1.0, -1), omega(stretched, 1.0, +1)
    assert np.linalg.norm(l2) / np.linalg.norm(r2) == pytest.approx(3.0, rel=0.01)


@pytest.mark.parametrize("seed", range(6))
def test_rates_at_the_keys_agree_with_scipys_rotation_spline_within_5_percent(seed):
    q = keys_of(seed, 3)
    spline = RotationSpline(TIMES, rot(q))

    def curve(t):
        return squad(q, t, TIMES)

    for t, side in ((0.0, +1), (1.0, +1), (1.0, -1), (4.0, -1)):
        mine = omega(curve, t, side)
        ref = omega(lambda x: spline(x).as_quat(scalar_first=True), t, side)
        assert np.linalg.norm(mine - ref) <= 0.05 * np.linalg.norm(ref), (t, mine, ref)


@pytest.mark.parametrize("seed", range(4))
def test_evenly_spaced_times_give_shoemakes_squad(seed):
    q = keys_of(seed, 5)
    t = np.linspace(0, 4, 57)
    np.testing.assert_allclose(squad(q, 2.5 * t, 2.5 * np.arange(5)), squad(q, t), atol=1e-12)
    a, b = squad_tangent_controls(q, [0, 1, 2, 3, 4])
    np.testing.assert_allclose(a, b, atol=1e-14)
    # Shoemake's formula by hand at the middle key, with scipy's log (rotation vectors)
    r = rot(q)
    s2 = r[2] * Rotation.from_rotvec(
        -((r[2].inv() * r[3]).as_rotvec() + (r[2].inv() * r[1]).as_rotvec()) / 4
    )
    assert (rot(squad_control_points(q)[2]).inv() * s2).magnitude() < 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_uneven_squad_passes_through_its_keys_at_their_times(seed):
    q = keys_of(seed, 5)
    times = np.cumsum(np.random.default_rng(seed).uniform(0.2, 3.0, 5))
    for tk, qk in zip(times, q, strict=True):
        assert (rot(squad(q, tk, times)).inv() * rot(qk)).magnitude() < 1e-12
    # continuous and C¹ across every interior key, whatever the spacing
    for tk in times[1:-1]:
        left = omega(lambda t: squad(q, t, times), tk, -1)
        right = omega(lambda t: squad(q, t, times), tk, +1)
        assert np.linalg.norm(left - right) <= 0.01 * np.linalg.norm(right)


def test_key_times_must_be_increasing_and_one_per_key():
    q = keys_of(0, 3)
    with pytest.raises(SpatialError, match="increasing"):
        squad(q, 0.5, [0.0, 1.0, 1.0])
    with pytest.raises(SpatialError, match="3 key times"):
        squad(q, 0.5, [0.0, 1.0])
