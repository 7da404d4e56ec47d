"""The support polygon's signed distance against an independent one: scipy's convex hull and the
point-to-segment distances written out here."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from nlpik.collision.support import support_distance


def reference(c, pts):
    """Signed distance of c from the hull of pts (2D): scipy's hull, distances by hand."""
    pts = np.asarray(pts)[:, :2]
    c = np.asarray(c)[:2]

    def seg(p, a, b):
        d = b - a
        t = np.clip(np.dot(p - a, d) / max(np.dot(d, d), 1e-300), 0, 1)
        return np.linalg.norm(p - a - t * d)

    if len(pts) == 1:
        return np.linalg.norm(c - pts[0])
    try:
        hull = ConvexHull(pts)
    except Exception:  # collinear points: the hull is their extreme segment
        d = pts - pts[0]
        axis = d[np.argmax(np.linalg.norm(d, axis=1))]
        s = d @ axis
        return seg(c, pts[np.argmin(s)], pts[np.argmax(s)])
    v = pts[hull.vertices]
    edges = [(v[i], v[(i + 1) % len(v)]) for i in range(len(v))]
    dist = min(seg(c, a, b) for a, b in edges)
    inside = all(np.dot(eq[:2], c) + eq[2] < 0 for eq in hull.equations)
    return -dist if inside else dist


def lift(points):
    return [np.array([x, y, z]) for x, y, z in points]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6, 8])
def test_random_polygons_and_points_equal_the_reference(n):
    rng = np.random.default_rng(n)
    for _ in range(100):
        pts = rng.uniform(-0.3, 0.3, (n, 3))
        c = rng.uniform(-0.5, 0.5, 3)
        assert support_distance(c, list(pts)) == pytest.approx(reference(c, pts), abs=1e-9)


def test_collinear_sites_and_points_on_the_line_beyond_them():
    pts = lift([(0, 0, 0), (0.5, 0, 0), (1, 0, 0)])
    for c in [(2, 0, 0), (0.5, 0.2, 0), (-0.5, 0, 0), (0.3, 0, 0)]:
        c = np.array(c, float)
        assert support_distance(c, pts) == pytest.approx(reference(c, np.array(pts)), abs=1e-9)


def test_heights_do_not_count():
    pts = lift([(0, 0, 0.0), (1, 0, 0.3), (0, 1, -0.2)])
    assert support_distance(np.array([0.2, 0.2, 5.0]), pts) == pytest.approx(
        reference([0.2, 0.2], np.array(pts)), abs=1e-9
    )


def test_symbolic_equals_numeric_and_gradient_equals_finite_differences():
    x = ca.SX.sym("x", 3 + 5 * 3)
    pts = [x[3 + 3 * k : 6 + 3 * k] for k in range(5)]
    f = ca.Function(
        "s", [x], [support_distance(x[0:3], pts), ca.gradient(support_distance(x[0:3], pts), x)]
    )
    rng = np.random.default_rng(9)
    for _ in range(50):
        v = rng.uniform(-0.4, 0.4, 18)
        val, grad = f(v)
        num = support_distance(v[0:3], [v[3 + 3 * k : 6 + 3 * k] for k in range(5)])
        assert float(val) == pytest.approx(num, abs=1e-14)
        fd = np.array([(float(f(v + h)[0]) - float(f(v - h)[0])) / 2e-7 for h in np.eye(18) * 1e-7])
        np.testing.assert_allclose(np.asarray(grad).ravel(), fd, atol=1e-6)
