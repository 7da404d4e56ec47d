"""Arc length against closed forms and a reference; the inverse u(s).

Arc length against closed forms (line, circle, helix, parabola) and a high-resolution scipy
quadrature; the inverse u(s) to 1e-9 of the length.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from nlpik.errors import MotionError
from nlpik.motion.arclength import arc_length_table, fixed_rule_length
from nlpik.motion.paths import motion_path


class Curve:
    """A parametric test curve Q(u), u in [0, 1], with an analytic derivative."""

    def __init__(self, f, df, pieces=1):  # noqa: D107
        self.f, self.df = f, df
        self.breaks = np.linspace(0, 1, pieces + 1)

    def value(self, u):  # noqa: D102
        return self.f(np.asarray(u, dtype=float))

    def derivative(self, u):  # noqa: D102
        return self.df(np.asarray(u, dtype=float))


def helix(r, c, turns):
    w = 2 * np.pi * turns
    return Curve(
        lambda u: np.stack([r * np.cos(w * u), r * np.sin(w * u), c * u], -1),
        lambda u: np.stack(
            [-r * w * np.sin(w * u), r * w * np.cos(w * u), c * np.ones_like(u)], -1
        ),
    )


def test_line_length_is_the_sum_of_its_segments():
    P = np.array([[0, 0, 0], [3, 4, 0], [3, 4, 12], [0, 0, 12.0]])
    table = arc_length_table(motion_path("linear", P))
    assert table.length == pytest.approx(5 + 12 + 5, rel=1e-14)
    assert np.allclose(table.distance([1 / 3, 2 / 3]), [5, 17], rtol=1e-13)


def test_circle_and_helix_lengths_are_closed_form():
    circle = arc_length_table(helix(0.7, 0.0, 1))
    assert circle.length == pytest.approx(2 * np.pi * 0.7, rel=1e-14)
    h = arc_length_table(helix(0.5, 0.3, 3))
    assert h.length == pytest.approx(np.hypot(2 * np.pi * 3 * 0.5, 0.3), rel=1e-14)
    s = np.linspace(0, h.length, 101)
    assert np.allclose(h.parameter(s), s / h.length, atol=1e-12)  # constant speed: u = s / L


def test_parabola_length_is_closed_form():
    # Q(u) = (u, u^2, 0): L = [u sqrt(1 + 4u^2)/2 + asinh(2u)/4] from 0 to 1
    par = Curve(
        lambda u: np.stack([u, u * u, 0 * u], -1), lambda u: np.stack([1 + 0 * u, 2 * u, 0 * u], -1)
    )
    exact = np.sqrt(5) / 2 + np.arcsinh(2) / 4
    t = arc_length_table(par)
    assert t.length == pytest.approx(exact, rel=1e-13)
    u = np.linspace(0, 1, 21)
    s_exact = u * np.sqrt(1 + 4 * u * u) / 2 + np.arcsinh(2 * u) / 4
    assert np.allclose(t.distance(u), s_exact, rtol=0, atol=1e-13)


@pytest.mark.parametrize("kind", ["catmull-rom", "natural", "bspline", "bezier"])
def test_spline_length_matches_high_resolution_quadrature_and_inverts_to_1e9(kind):
    P = np.array(
        [
            [0, 0, 0],
            [1, 0.2, 0],
            [1.5, 1, 0.3],
            [0.5, 1.6, 0.8],
            [-0.4, 1, 1],
            [0, 0, 0.4],
            [0.3, -0.5, 0],
        ]
    )
    path = motion_path(kind, P)
    table = arc_length_table(path)
    ref = sum(
        quad(
            lambda x: np.linalg.norm(path.derivative(x)),
            a,
            b,
            epsabs=1e-13,
            epsrel=1e-13,
            limit=500,
        )[0]
        for a, b in zip(path.breaks[:-1], path.breaks[1:], strict=False)
    )
    assert table.length == pytest.approx(ref, rel=1e-12)
    s = np.linspace(0, table.length, 2001)
    u = table.parameter(s)
    assert np.all(np.diff(u) > 0)
    assert np.max(np.abs(table.distance(u) - s)) <= 1e-9 * table.length
    # and against the independent quadrature at a few points
    for uk in u[::400]:
        ref_s = quad(
            lambda x: np.linalg.norm(path.derivative(x)),
            0,
            uk,
            epsabs=1e-13,
            limit=500,
            points=path.breaks,
        )[0]
        assert table.distance(uk) == pytest.approx(ref_s, abs=1e-10)


def test_inverse_converges_where_the_speed_vanishes():
    # a clamped B-spline with a doubled end control point has zero speed at u = 0
    P = np.array([[0, 0, 0], [0, 0, 0], [1, 1, 0], [2, 0, 0], [3, 1, 1]], float)
    table = arc_length_table(motion_path("bspline", P))
    s = np.linspace(0, table.length, 501)
    assert np.max(np.abs(table.distance(table.parameter(s)) - s)) <= 1e-9 * table.length


def test_fixed_rules_converge_to_the_adaptive_length():
    path = motion_path("catmull-rom", [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1]])
    exact = arc_length_table(path).length
    errs = [abs(fixed_rule_length(path, 3, n)[0] - exact) for n in (1, 4, 16)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-8
    assert fixed_rule_length(path, 3, 4)[1] == 3 * 4 * path.n_segments


def test_bad_settings_are_errors():
    path = motion_path("linear", [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(MotionError, match="order"):
        arc_length_table(path, order=1)
    with pytest.raises(MotionError, match="tol"):
        arc_length_table(path, tol=0)


class Counted:
    """A path whose derivative counts its calls (each call evaluates |Q'| at an array of u)."""

    def __init__(self, path):  # noqa: D107
        self.path, self.breaks, self.calls = path, path.breaks, 0

    def derivative(self, u):  # noqa: D102
        self.calls += 1
        return self.path.derivative(u)


def test_the_inverse_converges_in_a_few_newton_steps():
    # Newton's method on s(u) - s converges quadratically from the table's linear guess: a few
    # iterations, each one rule (1 call) and one speed (1 call) for all the distances at once.
    # A step of the wrong sign leaves the bracket every time and bisection takes 30+ steps.
    path = Counted(motion_path("catmull-rom", [[0, 0, 0], [1, 0, 0], [1.5, 1, 0.3], [0, 1, 1]]))
    table = arc_length_table(path)
    path.calls = 0
    s = np.linspace(0, table.length, 501)
    u = table.parameter(s)
    assert np.max(np.abs(table.distance(u) - s)) <= 1e-12 * table.length
    assert path.calls - 1 <= 2 * 5, path.calls  # at most 5 Newton iterations (less the check)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # quad's round-off note
def test_a_varying_spline_length_at_1e12_against_a_fine_reference():
    # low order, so each interval's error is not far below its halves test: the accepted
    # intervals' errors add up, and each must stay within its share of tol x length
    P = np.array([[0, 0, 0], [0.05, 0, 0], [2, 0.1, 0], [2.05, 1.5, 0.2], [-1, 1.6, 0.4]])
    path = motion_path("catmull-rom", P)
    ref = sum(
        quad(
            lambda x: np.linalg.norm(path.derivative(x)),
            a,
            b,
            epsabs=1e-15,
            epsrel=1e-15,
            limit=800,
        )[0]
        for a, b in zip(path.breaks[:-1], path.breaks[1:], strict=False)
    )
    for order in (2, 3):
        table = arc_length_table(path, tol=1e-12, order=order)
        assert abs(table.length - ref) <= 1e-12 * ref, (order, table.length - ref)
