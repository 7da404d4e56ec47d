"""Motion paths Q(u): 3D curves through or around keyframe positions, u ∈ [0, 1].

Every path has ``value(u)`` and ``derivative(u)`` (dQ/du), vectorised over u of any shape
(result ``u.shape + (3,)``, metres and metres per unit u), and ``breaks``: the parameters where
its polynomial pieces meet, which the arc-length quadrature uses as segment boundaries.

Kinds (scipy.interpolate underneath):

* ``linear`` — straight segments between the points (for comparison), ``make_interp_spline(k=1)``.
* ``catmull-rom`` — a C¹ cubic through the points; knot spacing |P_{i+1} − P_i|^α with α = 0.5
  (``centripetal``, the default: no cusps or self-intersections within a segment), 0
  (``uniform``) or 1 (``chordal``).  The tangent at P_i is the derivative of the Barry–Goldman
  pyramid, m_i = (P_i − P_{i−1})/Δ_{i−1} − (P_{i+1} − P_{i−1})/(Δ_{i−1} + Δ_i)
  + (P_{i+1} − P_i)/Δ_i,
  and the segments are ``CubicHermiteSpline`` pieces.  Open ends use the reflected phantom points
  2P_0 − P_1 and 2P_{n−1} − P_{n−2}.
* ``bezier`` — piecewise cubic Bézier from 3m + 1 control points [P_0, C, C, P_1, C, C, P_2, ...]
  (``BPoly``); it passes through every third point.
* ``bspline`` — a uniform cubic B-spline of the control points (it passes near them): uniform
  knots; an open path is clamped (end knots repeated four times) so it starts at the first and
  ends at the last control point; a closed path is periodic.
* ``natural`` — the natural cubic spline through the points (``CubicSpline``, second derivative
  zero at the ends; periodic when closed), knots by ``parameterization`` (default chordal).

``closed = true`` (catmull-rom, bspline, natural) joins the last point back to the first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BPoly, BSpline, CubicHermiteSpline, CubicSpline, make_interp_spline

from nlpik.errors import MotionError, choices

PATH_KINDS: tuple[str, ...] = ("linear", "catmull-rom", "bezier", "bspline", "natural")
PARAMETERIZATIONS: dict[str, float] = {"uniform": 0.0, "centripetal": 0.5, "chordal": 1.0}
_DEFAULT_PARAM = {"linear": "uniform", "catmull-rom": "centripetal", "natural": "chordal"}
_CLOSABLE = ("catmull-rom", "bspline", "natural")


@dataclass(frozen=True, eq=False)
class MotionPath:
    """A 3D path Q(u), u ∈ [0, 1]; build with :func:`motion_path`.

    Attributes:
        kind: one of :data:`PATH_KINDS`.
        points: ``(n, 3)`` the keyframe positions or control points [m].
        parameterization: knot spacing of through-point kinds (``uniform``, ``centripetal``,
            ``chordal``); ``""`` for bezier and bspline.
        closed: whether the path returns to its first point.
        breaks: ``(m + 1,)`` parameters where the polynomial pieces meet, 0 … 1.
    """

    kind: str
    points: np.ndarray
    parameterization: str
    closed: bool
    breaks: np.ndarray
    _curve: object = field(repr=False)

    def value(self, u) -> np.ndarray:
        """Q(u) [m], shape ``u.shape + (3,)``; u is clipped to [0, 1]."""
        return np.asarray(self._curve(np.clip(np.asarray(u, dtype=float), 0.0, 1.0)), dtype=float)

    def derivative(self, u) -> np.ndarray:
        """dQ/du [m per unit u], shape ``u.shape + (3,)``."""
        return np.asarray(self._deriv(np.clip(np.asarray(u, dtype=float), 0.0, 1.0)), dtype=float)

    @property
    def _deriv(self):
        d = self.__dict__.get("_d")
        if d is None:
            d = self._curve.derivative()
            object.__setattr__(self, "_d", d)
        return d

    @property
    def n_segments(self) -> int:
        """Number of polynomial pieces."""
        return len(self.breaks) - 1


def _points(points, what: str, minimum: int) -> np.ndarray:
    try:
        P = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise MotionError(f"{what} must be an array of [x, y, z] points; got {points!r}") from None
    if P.ndim != 2 or P.shape[1] != 3:
        raise MotionError(f"{what} must be an array of [x, y, z] points; got shape {P.shape}")
    if len(P) < minimum:
        raise MotionError(f"{what} needs at least {minimum} points; got {len(P)}")
    if not np.all(np.isfinite(P)):
        raise MotionError(f"{what} must be finite")
    if np.max(np.ptp(P, axis=0)) <= 1e-12:
        raise MotionError(
            f"{what}: every point is the same, a zero-length path; give points that differ"
        )
    return P


def _knots(P: np.ndarray, alpha: float, what: str) -> np.ndarray:
    """Cumulative knot parameters for points P (consecutive points must differ)."""
    d = np.linalg.norm(np.diff(P, axis=0), axis=1)
    bad = np.flatnonzero(d <= 1e-12)
    if bad.size:
        i = int(bad[0])
        raise MotionError(
            f"{what}: points {i} and {i + 1} coincide (a zero-length segment); "
            "remove the repeated point"
        )
    return np.concatenate([[0.0], np.cumsum(d**alpha)])


def motion_path(
    kind: str, points, parameterization: str | None = None, closed: bool = False, what: str = "path"
) -> MotionPath:
    """A :class:`MotionPath` of ``kind`` (see the module docstring) through/around ``points``.

    Args:
        kind: ``linear``, ``catmull-rom``, ``bezier``, ``bspline`` or ``natural``.
        points: ``(n, 3)`` positions [m] (bezier: 3m + 1 control points; bspline: control points).
        parameterization: knot spacing for linear, catmull-rom and natural.
        closed: close the path (catmull-rom, bspline, natural).
        what: how error messages name the path (a config key path, for example).

    Raises:
        MotionError: unknown kind, too few or coincident points, a zero-length path.
    """
    if kind not in PATH_KINDS:
        raise MotionError(f"{what}: unknown path kind {kind!r}; valid: {choices(PATH_KINDS)}")
    if closed and kind not in _CLOSABLE:
        raise MotionError(
            f"{what}: a {kind} path cannot be closed; closed paths: {choices(_CLOSABLE)}"
        )
    if kind in ("bezier", "bspline"):
        if parameterization not in (None, ""):
            raise MotionError(
                f"{what}: parameterization applies to linear, catmull-rom and natural paths, "
                f"not {kind}"
            )
        param = ""
    else:
        param = parameterization or _DEFAULT_PARAM[kind]
        if param not in PARAMETERIZATIONS:
            raise MotionError(
                f"{what}: unknown parameterization {param!r}; valid: {choices(PARAMETERIZATIONS)}"
            )
    if kind == "bezier":
        P = _points(points, what, 4)
        if (len(P) - 1) % 3:
            raise MotionError(
                f"{what}: a cubic Bézier path needs 3m + 1 control points "
                f"(4, 7, 10, ...); got {len(P)}"
            )
        curve = _bezier(P)
    elif kind == "bspline":
        P = _points(points, what, 3 if closed else 4)
        curve = _bspline(P, closed)
    else:
        P = _points(points, what, 3 if closed else 2)
        alpha = PARAMETERIZATIONS[param]
        Q = np.vstack([P, P[:1]]) if closed else P
        if closed and np.linalg.norm(P[-1] - P[0]) <= 1e-12:
            raise MotionError(
                f"{what}: a closed path returns to its first point by itself; "
                "do not repeat the first point at the end"
            )
        t = _knots(Q, alpha, what)
        if kind == "linear":
            curve = make_interp_spline(t / t[-1], Q, k=1)
        elif kind == "natural":
            curve = CubicSpline(t / t[-1], Q, bc_type="periodic" if closed else "natural")
        else:
            curve = _catmull_rom(P, t, alpha, closed)
    breaks = _breaks(curve)
    return MotionPath(kind, P, param, bool(closed), breaks, curve)


def _catmull_rom(P: np.ndarray, t: np.ndarray, alpha: float, closed: bool) -> CubicHermiteSpline:
    """Non-uniform Catmull–Rom as Hermite segments; ``t``: knots of P (closed: of P + P_0)."""
    if closed:
        prev_pts = np.roll(P, 1, axis=0)
        next_pts = np.roll(P, -1, axis=0)
        d = np.diff(t)  # n spacings, the last from P_{n-1} back to P_0
        d_prev = np.roll(d, 1)
        d_next = d
    else:
        prev_pts = np.vstack([2 * P[0] - P[1], P[:-1]])
        next_pts = np.vstack([P[1:], 2 * P[-1] - P[-2]])
        d = np.diff(t)
        d_prev = np.concatenate([[d[0]], d])
        d_next = np.concatenate([d, [d[-1]]])
    dp, dn = d_prev[:, None], d_next[:, None]
    m = (P - prev_pts) / dp - (next_pts - prev_pts) / (dp + dn) + (next_pts - P) / dn
    total = t[-1]
    Y = np.vstack([P, P[:1]]) if closed else P
    M = np.vstack([m, m[:1]]) if closed else m
    return CubicHermiteSpline(t / total, Y, M * total)


def _bezier(P: np.ndarray) -> BPoly:
    m = (len(P) - 1) // 3
    c = np.stack([P[3 * np.arange(m) + k] for k in range(4)])  # (4, m, 3)
    return BPoly(c, np.linspace(0.0, 1.0, m + 1))


def _bspline(P: np.ndarray, closed: bool) -> BSpline:
    n = len(P)
    if closed:
        c = np.vstack([P, P[:3]])
        knots = (np.arange(n + 7) - 3.0) / n
    else:
        knots = np.concatenate([np.zeros(3), np.linspace(0.0, 1.0, n - 2), np.ones(3)])
        c = P
    return BSpline(knots, c, 3, extrapolate=False)


def _breaks(curve) -> np.ndarray:
    if isinstance(curve, BSpline):
        t = curve.t
        b = np.unique(t[(t >= 0.0) & (t <= 1.0)])
    else:
        b = np.asarray(curve.x, dtype=float)
    return b
