"""Capsule, sphere, box and half-space distances against coal (an independent geometry library),
and their derivatives against finite differences: random pairs, parallel, collinear, touching and
crossing segments, spheres as capsules of no length, boxes turned and penetrated."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.collision.distance import capsule_box, capsule_capsule, capsule_halfspace

coal = pytest.importorskip("coal")


def request():
    r = coal.DistanceRequest()
    r.enable_signed_distance = True
    r.gjk_tolerance = 1e-15
    r.epa_tolerance = 1e-15
    r.gjk_max_iterations = 10_000
    r.epa_max_iterations = 10_000
    return r


def coal_capsule(a, b, r):
    """coal's shape and pose of the capsule (a b, r): its own is centred on z."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    L = np.linalg.norm(b - a)
    if L < 1e-15:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), a)
    z = (b - a) / L
    R, _ = Rotation.align_vectors([z], [[0, 0, 1]])
    return coal.Capsule(r, L), coal.Transform3s(R.as_matrix(), (a + b) / 2)


def coal_distance(s1, T1, s2, T2):
    return coal.distance(s1, T1, s2, T2, request(), coal.DistanceResult())


def ours(a1, b1, r1, a2, b2, r2):
    return float(capsule_capsule(*map(np.asarray, (a1, b1)), r1, *map(np.asarray, (a2, b2)), r2))


def random_pairs(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-0.5, 0.5, (4, 3)), rng.uniform(0.0, 0.2, 2)


def test_random_capsule_pairs_equal_coal():
    for P, r in random_pairs(400, 0):
        expected = coal_distance(*coal_capsule(P[0], P[1], r[0]), *coal_capsule(P[2], P[3], r[1]))
        assert ours(P[0], P[1], r[0], P[2], P[3], r[1]) == pytest.approx(expected, abs=1e-9)


def test_batched_numpy_equals_pair_by_pair():
    pairs = list(random_pairs(50, 1))
    P = np.array([p for p, _ in pairs])
    R = np.array([r for _, r in pairs])
    batch = capsule_capsule(P[:, 0], P[:, 1], R[:, 0], P[:, 2], P[:, 3], R[:, 1])
    single = [ours(p[0], p[1], r[0], p[2], p[3], r[1]) for p, r in pairs]
    np.testing.assert_allclose(batch, single, rtol=0, atol=0)


def special_pairs():
    """Parallel, collinear, touching, crossing, sphere and near-parallel segments."""
    z = np.zeros(3)
    yield "parallel side by side", ([0, 0, 0], [1, 0, 0], 0.1, [0.3, 0.5, 0], [1.4, 0.5, 0], 0.2)
    yield "parallel, no overlap", ([0, 0, 0], [1, 0, 0], 0.1, [1.5, 0.3, 0], [2.5, 0.3, 0], 0.1)
    yield "antiparallel", ([0, 0, 0], [1, 0, 0], 0.1, [0.8, 0.4, 0.1], [0.2, 0.4, 0.1], 0.05)
    yield "collinear overlapping", ([0, 0, 0], [1, 0, 0], 0.1, [0.5, 0, 0], [2, 0, 0], 0.1)
    yield "collinear apart", ([0, 0, 0], [1, 0, 0], 0.1, [1.5, 0, 0], [2, 0, 0], 0.1)
    yield "touching capsules", ([0, 0, 0], [1, 0, 0], 0.1, [0.5, 0.3, -0.5], [0.5, 0.3, 0.5], 0.2)
    yield "touching ends", ([0, 0, 0], [1, 0, 0], 0.1, [1.3, 0, 0], [2, 0, 0], 0.2)
    yield "crossing axes", ([-1, 0, 0], [1, 0, 0], 0.1, [0, -1, 0], [0, 1, 0], 0.1)
    yield "sphere and capsule", ([0.3, 0.2, 0.1], [0.3, 0.2, 0.1], 0.05, z, [1, 0, 0], 0.1)
    yield "two spheres", ([0, 0, 0], [0, 0, 0], 0.1, [0.3, 0.4, 0], [0.3, 0.4, 0], 0.2)
    yield "near parallel", ([0, 0, 0], [1, 0, 0], 0.1, [0.2, 0.3, 0], [1.2, 0.3, 1e-7], 0.1)
    yield "near parallel 1e-4", ([0, 0, 0], [1, 0, 0], 0.1, [0.2, 0.3, 0], [1.2, 0.3, 1e-4], 0.1)


@pytest.mark.parametrize(
    ("what", "pair"), list(special_pairs()), ids=[w for w, _ in special_pairs()]
)
def test_special_pairs_equal_coal(what, pair):
    a1, b1, r1, a2, b2, r2 = pair
    expected = coal_distance(*coal_capsule(a1, b1, r1), *coal_capsule(a2, b2, r2))
    assert ours(a1, b1, r1, a2, b2, r2) == pytest.approx(expected, abs=1e-9)


def symbolic_distance():
    """ca.Function of the 12 end-point coordinates and the radii."""
    x = ca.SX.sym("x", 12)
    r = ca.SX.sym("r", 2)
    d = capsule_capsule(x[0:3], x[3:6], r[0], x[6:9], x[9:12], r[1])
    return ca.Function("d", [x, r], [d, ca.gradient(d, x)])


def test_casadi_equals_numpy():
    f = symbolic_distance()
    for P, r in random_pairs(100, 2):
        d, _ = f(P.ravel(), r)
        assert float(d) == pytest.approx(ours(P[0], P[1], r[0], P[2], P[3], r[1]), abs=1e-14)


def central(fun, x, h=1e-6):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (fun(x + e) - fun(x - e)) / (2 * h)
    return g


def test_gradients_equal_finite_differences_on_random_and_touching_pairs():
    f = symbolic_distance()
    cases = [(P.ravel(), r) for P, r in random_pairs(60, 3)]
    touching = dict(special_pairs())["touching capsules"]
    cases.append((np.concatenate(touching[0:2] + touching[3:5]).astype(float), [0.1, 0.2]))
    for x, r in cases:
        _, g = f(x, r)
        fd = central(lambda y, r=r: float(f(y, r)[0]), x)
        np.testing.assert_allclose(np.asarray(g).ravel(), fd, atol=1e-6)


@pytest.mark.parametrize("what", ["parallel side by side", "antiparallel", "collinear apart"])
def test_parallel_pairs_are_differentiable_under_rigid_motion(what):
    """At exactly parallel segments the closest points are not unique and the distance has a kink
    along some end-point perturbations; along rigid translations it is smooth, and AD there must
    agree with finite differences."""
    f = symbolic_distance()
    a1, b1, r1, a2, b2, r2 = dict(special_pairs())[what]
    x = np.concatenate([a1, b1, a2, b2]).astype(float)
    for direction in np.eye(3):
        move = np.concatenate([np.zeros(6), direction, direction])  # translate segment 2
        _, g = f(x, [r1, r2])
        fd = (
            float(f(x + 1e-6 * move, [r1, r2])[0]) - float(f(x - 1e-6 * move, [r1, r2])[0])
        ) / 2e-6
        assert float(np.asarray(g).ravel() @ move) == pytest.approx(fd, abs=1e-6)


def test_random_capsules_and_spheres_against_turned_boxes_equal_coal():
    rng = np.random.default_rng(4)
    for k in range(200):
        half = rng.uniform(0.05, 0.4, 3)
        R = Rotation.random(random_state=k).as_matrix()
        c = rng.uniform(-0.2, 0.2, 3)
        a = rng.uniform(-0.7, 0.7, 3)
        b = a if k % 4 == 0 else rng.uniform(-0.7, 0.7, 3)  # every 4th a sphere
        r = rng.uniform(0.0, 0.15)
        expected = coal_distance(
            *coal_capsule(a, b, r), coal.Box(*(2 * half)), coal.Transform3s(R, c)
        )
        got = float(capsule_box(a, b, r, c, R, half))
        assert got == pytest.approx(expected, abs=1e-9), k


def test_box_distance_gradient_equals_finite_differences():
    x = ca.SX.sym("x", 6)
    half = [0.2, 0.1, 0.3]
    R = Rotation.from_euler("xyz", [0.3, -0.5, 0.9]).as_matrix()
    d = capsule_box(x[0:3], x[3:6], 0.05, ca.DM([0.1, 0, 0]), ca.DM(R), half)
    f = ca.Function("d", [x], [d, ca.gradient(d, x)])
    rng = np.random.default_rng(5)
    for _ in range(30):
        p = rng.uniform(-0.8, 0.8, 6)
        _, g = f(p)
        np.testing.assert_allclose(
            np.asarray(g).ravel(), central(lambda y: float(f(y)[0]), p), atol=1e-6
        )


def test_capsule_against_half_space_equals_coal():
    rng = np.random.default_rng(6)
    for _ in range(100):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        o = rng.uniform(-0.3, 0.3)
        a, b, r = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(0, 0.2)
        expected = coal_distance(*coal_capsule(a, b, r), coal.Halfspace(n, o), coal.Transform3s())
        assert float(capsule_halfspace(a, b, r, n, o)) == pytest.approx(expected, abs=1e-9)


def turned(pair, R, shift):
    """The pair (a₁, b₁, r₁, a₂, b₂, r₂) turned by R and moved by ``shift``."""
    a1, b1, r1, a2, b2, r2 = pair
    move = [R @ np.asarray(p, float) + shift for p in (a1, b1, a2, b2)]
    return move[0], move[1], r1, move[2], move[3], r2


@pytest.mark.parametrize("what", ["parallel side by side", "antiparallel", "collinear overlapping"])
def test_turned_parallel_pairs_equal_coal_and_their_derivatives_finite_differences(what):
    """Parallel segments off the coordinate axes, where d₁ × d₂ is rounding noise rather than 0:
    the value equals coal's and its derivative along rigid motions equals finite differences (the
    collinear pair, whose axes are 0 apart, needs the smoothed root for it)."""
    f = symbolic_distance()
    rng = np.random.default_rng(7)
    for k in range(20):
        a1, b1, r1, a2, b2, r2 = turned(
            dict(special_pairs())[what],
            Rotation.random(random_state=k).as_matrix(),
            rng.normal(size=3),
        )
        expected = coal_distance(*coal_capsule(a1, b1, r1), *coal_capsule(a2, b2, r2))
        assert ours(a1, b1, r1, a2, b2, r2) == pytest.approx(expected, abs=1e-9), k
        x = np.concatenate([a1, b1, a2, b2])
        _, g = f(x, [r1, r2])
        for direction in np.eye(3):
            move = np.concatenate([np.zeros(6), direction, direction])
            fd = float(f(x + 1e-6 * move, [r1, r2])[0]) - float(f(x - 1e-6 * move, [r1, r2])[0])
            assert float(np.asarray(g).ravel() @ move) == pytest.approx(fd / 2e-6, abs=1e-6), k


def test_gradients_are_finite_where_the_axes_meet():
    """Crossing axes and a sphere's centre on a segment: the distance of the axes is 0, where √
    has no derivative; the smoothed root keeps the gradient finite (an NLP step must not see NaN),
    and just beside that point AD still equals finite differences."""
    f = symbolic_distance()
    pairs = [
        ([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0]),  # crossing axes
        ([0.3, 0, 0], [0.3, 0, 0], [0, 0, 0], [1, 0, 0]),  # a sphere's centre on the segment
    ]
    for a1, b1, a2, b2 in pairs:
        x = np.concatenate([a1, b1, a2, b2]).astype(float)
        d, g = f(x, [0.1, 0.1])
        assert float(d) == pytest.approx(-0.2, abs=1e-9)
        assert np.all(np.isfinite(np.asarray(g)))
        beside = x + np.concatenate([np.zeros(6), [0, 0, 1e-3], [0, 0, 1e-3]])
        _, g = f(beside, [0.1, 0.1])
        fd = central(lambda y: float(f(y, [0.1, 0.1])[0]), beside)
        np.testing.assert_allclose(np.asarray(g).ravel(), fd, atol=1e-6)
