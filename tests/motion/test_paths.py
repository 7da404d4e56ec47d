"""Motion paths: through their points, derivatives, independent constructions.

Through their points, derivatives against finite differences, independent
constructions of Catmull-Rom (Barry-Goldman pyramid) and the uniform B-spline (basis matrix).
"""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import MotionError
from nlpik.motion.paths import PATH_KINDS, motion_path

PTS = np.array(
    [[0.0, 0.0, 0.0], [1.0, 0.2, 0.0], [1.5, 1.0, 0.3], [0.5, 1.6, 0.8], [-0.4, 1.0, 1.0]]
)


def _build(kind, closed=False):
    if kind == "bezier":
        return motion_path(kind, np.vstack([PTS, PTS[:2] + 0.1]))  # 7 control points: two pieces
    return motion_path(kind, PTS, closed=closed)


@pytest.mark.parametrize("kind", PATH_KINDS)
def test_derivative_matches_finite_differences(kind):
    path = _build(kind)
    u = np.linspace(0.01, 0.99, 37)
    # off the joins (linear kinks)
    u = u[np.min(np.abs(u[:, None] - path.breaks[None]), axis=1) > 1e-3]
    h = 1e-6
    fd = (path.value(u + h) - path.value(u - h)) / (2 * h)
    assert np.allclose(path.derivative(u), fd, atol=1e-5)
    assert path.value(u).shape == (len(u), 3)
    assert path.value(np.zeros((2, 3))).shape == (2, 3, 3)


@pytest.mark.parametrize("kind", ["linear", "catmull-rom", "natural"])
@pytest.mark.parametrize("param", ["uniform", "centripetal", "chordal"])
def test_interpolating_paths_pass_through_their_points_at_the_breaks(kind, param):
    path = motion_path(kind, PTS, param)
    assert np.allclose(path.value(path.breaks), PTS, atol=1e-12)


def test_bezier_passes_through_every_third_point_and_is_cubic_bernstein():
    P = np.vstack([PTS, PTS[:2] + 0.1])
    path = motion_path("bezier", P)
    assert np.allclose(path.value(path.breaks), P[::3], atol=1e-12)
    s = np.linspace(0, 1, 9)  # first piece: the Bernstein form by hand
    b = np.stack([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s), s**3], 1)
    assert np.allclose(path.value(0.5 * s), b @ P[:4], atol=1e-12)


def _barry_goldman(P0, P1, P2, P3, t0, t1, t2, t3, t):
    """Catmull-Rom point by the pyramid of linear interpolations (an independent form)."""

    def lerp(a, b, ta, tb):
        return ((tb - t) / (tb - ta))[:, None] * a + ((t - ta) / (tb - ta))[:, None] * b

    A1, A2, A3 = lerp(P0, P1, t0, t1), lerp(P1, P2, t1, t2), lerp(P2, P3, t2, t3)
    B1, B2 = lerp(A1, A2, t0, t2), lerp(A2, A3, t1, t3)
    return lerp(B1, B2, t1, t2)


@pytest.mark.parametrize("alpha,name", [(0.0, "uniform"), (0.5, "centripetal"), (1.0, "chordal")])
def test_catmull_rom_matches_the_barry_goldman_pyramid(alpha, name):
    path = motion_path("catmull-rom", PTS, name)
    d = np.linalg.norm(np.diff(PTS, axis=0), axis=1) ** alpha
    t = np.concatenate([[0], np.cumsum(d)])
    for i in (1, 2):  # interior segments P_i -> P_{i+1} (real neighbours on both sides)
        s = np.linspace(t[i], t[i + 1], 11)
        ref = _barry_goldman(PTS[i - 1], PTS[i], PTS[i + 1], PTS[i + 2], *t[i - 1 : i + 3], s)
        assert np.allclose(path.value(s / t[-1]), ref, atol=1e-12)


def test_uniform_bspline_closed_matches_the_basis_matrix():
    path = motion_path("bspline", PTS, closed=True)
    n = len(PTS)
    M = np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]]) / 6.0
    for i in range(n):
        s = np.linspace(0, 1, 7)
        G = PTS[[(i + k) % n for k in range(4)]]
        ref = np.stack([s**3, s**2, s, np.ones_like(s)], 1) @ M @ G
        assert np.allclose(path.value((i + s) / n), ref, atol=1e-12)


def test_open_bspline_starts_and_ends_at_its_end_control_points():
    path = motion_path("bspline", PTS)
    assert np.allclose(path.value([0.0, 1.0]), PTS[[0, -1]], atol=1e-12)
    assert path.n_segments == len(PTS) - 3


@pytest.mark.parametrize("kind", ["catmull-rom", "natural", "bspline"])
def test_closed_paths_join_smoothly(kind):
    path = motion_path(kind, PTS, closed=True)
    assert np.allclose(path.value(0.0), path.value(1.0), atol=1e-12)
    assert np.allclose(path.derivative(0.0), path.derivative(1.0), atol=1e-9)


def test_natural_spline_has_zero_curvature_at_the_ends():
    path = motion_path("natural", PTS)
    h = 1e-6
    d2 = np.array(
        [
            (path.derivative(h) - path.derivative(0.0)) / h,
            (path.derivative(1.0) - path.derivative(1.0 - h)) / h,
        ]
    )
    interior = (path.derivative(0.5 + h) - path.derivative(0.5)) / h
    assert np.max(np.abs(d2)) < 1e-3 * np.max(np.abs(interior))


@pytest.mark.parametrize(
    "kind,points,closed,needle",
    [
        ("catmull-rom", [[1, 2, 3]] * 4, False, "zero-length path"),
        ("linear", [[0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 0, 0]], False, "points 1 and 2 coincide"),
        (
            "bezier",
            [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0], [4, 0, 0]],
            False,
            "3m + 1 control points",
        ),
        ("bspline", [[0, 0, 0], [1, 0, 0], [2, 1, 0]], False, "at least 4 points"),
        ("bezier", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0]], True, "cannot be closed"),
        ("spiral", [[0, 0, 0], [1, 0, 0]], False, "valid: 'linear'"),
        ("linear", [[0, 0], [1, 0]], False, "[x, y, z]"),
    ],
)
def test_bad_paths_are_refused_in_one_line(kind, points, closed, needle):
    with pytest.raises(MotionError) as e:
        motion_path(kind, points, closed=closed, what="cfg.toml: root.path")
    msg = str(e.value)
    assert needle in msg and msg.startswith("cfg.toml: root.path") and "\n" not in msg
