"""Arc length of a motion path: s(u) = ∫₀ᵘ |Q'(v)| dv, its table, and the inverse u(s).

After Guenter & Parent, "Computing the arc length of parametric curves" (IEEE CG&A 1990):

* s(u) by Gauss–Legendre quadrature (``numpy.polynomial.legendre.leggauss``) over each
  polynomial piece of the path, with adaptive subdivision: an interval is accepted when its
  n-point rule and the sum of the rules on its two halves agree to within the interval's share
  of ``tol`` × (path length); otherwise both halves are refined in turn.
* The accepted interval ends form the (u, s) table; s at any u is the table entry below plus one
  Gauss–Legendre rule over the remainder of that interval (where the integrand is smooth).
* u(s) by Newton's method on s(u) − s = 0 (the derivative is |Q'(u)|), safeguarded by bisection
  inside the table interval that brackets s, so it converges where the speed is small too.

Accuracy: with the default ``tol`` (1e-12) the table's length matches closed forms to ~1e-13
relative and |s(u(s)) − s| ≤ 1e-12 × length (the issue asks for 1e-9).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nlpik.errors import MotionError


@dataclass(frozen=True, eq=False)
class ArcLengthTable:
    """The (u, s) table of a path and s(u), u(s) on it; build with :func:`arc_length_table`.

    Attributes:
        u: ``(K + 1,)`` accepted interval ends, increasing from the path's first break to its last.
        s: ``(K + 1,)`` arc length at ``u`` [m]; ``s[-1]`` is the path length.
        order: Gauss–Legendre points per interval.
        tol: the relative tolerance it was built to.
        evaluations: how many times |Q'| was evaluated to build it (cost).
    """

    path: object
    u: np.ndarray
    s: np.ndarray
    order: int
    tol: float
    evaluations: int
    _nodes: np.ndarray = field(repr=False)
    _weights: np.ndarray = field(repr=False)

    @property
    def length(self) -> float:
        """Length of the whole path [m]."""
        return float(self.s[-1])

    def _speed(self, u: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.path.derivative(u), axis=-1)

    def _rule(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """n-point Gauss–Legendre ∫_a^b |Q'| for arrays a, b of equal shape."""
        half = 0.5 * (b - a)
        x = (0.5 * (a + b))[..., None] + half[..., None] * self._nodes
        return half * np.sum(self._weights * self._speed(x), axis=-1)

    def distance(self, u) -> np.ndarray:
        """s(u) [m] for u of any shape (clipped to the path's parameter range)."""
        u = np.clip(np.asarray(u, dtype=float), self.u[0], self.u[-1])
        k = np.clip(np.searchsorted(self.u, u, side="right") - 1, 0, len(self.u) - 2)
        return self.s[k] + self._rule(self.u[k], u)

    def speed(self, u) -> np.ndarray:
        """ds/du = |Q'(u)| [m per unit u]."""
        return self._speed(np.asarray(u, dtype=float))

    def parameter(self, s, tol: float = 1e-13, max_iter: int = 60) -> np.ndarray:
        """u(s): the parameter at arc length s [m] (clipped to [0, length]), any shape.

        Newton's method from the table's linear guess, kept inside the bracketing table interval;
        a step that leaves the bracket (or a speed near zero) is replaced by bisection.  Stops when
        |s(u) − s| ≤ ``tol`` × length.
        """
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        shape = s.shape
        s = s.ravel()
        k = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.u) - 2)
        lo, hi = self.u[k].copy(), self.u[k + 1].copy()
        s_lo, s_hi = self.s[k], self.s[k + 1]
        span = np.where(s_hi > s_lo, s_hi - s_lo, 1.0)
        u = lo + (hi - lo) * np.clip((s - s_lo) / span, 0.0, 1.0)
        goal = tol * self.length
        active = np.ones(s.size, bool)
        for _ in range(max_iter):
            if not active.any():
                break
            i = np.flatnonzero(active)
            f = self.s[k[i]] + self._rule(self.u[k[i]], u[i]) - s[i]
            done = np.abs(f) <= goal
            active[i[done]] = False
            i, f = i[~done], f[~done]
            if not i.size:
                break
            hi[i] = np.where(f > 0, u[i], hi[i])
            lo[i] = np.where(f < 0, u[i], lo[i])
            fp = self._speed(u[i])
            with np.errstate(divide="ignore", invalid="ignore"):
                step = u[i] - f / fp
            bad = ~np.isfinite(step) | (step <= lo[i]) | (step >= hi[i])
            u[i] = np.where(bad, 0.5 * (lo[i] + hi[i]), step)
            flat = hi[i] - lo[i] <= 4 * np.finfo(float).eps * np.maximum(1.0, np.abs(u[i]))
            active[i[flat]] = False
        return u.reshape(shape)


def arc_length_table(
    path, tol: float = 1e-12, order: int = 5, max_depth: int = 40, min_intervals: int = 1
) -> ArcLengthTable:
    """Build the adaptive (u, s) table of ``path`` (anything with ``breaks`` and ``derivative``).

    Args:
        path: a :class:`~nlpik.motion.paths.MotionPath` or an object with the same two members.
        tol: relative tolerance on the length: the halves test of every accepted interval is
            within (its u-width / the path's u-width) × tol × (estimated length).
        order: Gauss–Legendre points per interval (2 … 20).
        max_depth: limit on halvings of one piece (a MotionError if it is not enough).
        min_intervals: start each piece split into this many equal intervals.

    Raises:
        MotionError: bad settings, or a path of zero length.
    """
    if not (isinstance(order, (int, np.integer)) and 2 <= order <= 20):
        raise MotionError(f"arc length: order must be an integer from 2 to 20; got {order!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise MotionError(f"arc length: tol must be a positive number; got {tol!r}")
    nodes, weights = np.polynomial.legendre.leggauss(int(order))
    breaks = np.asarray(path.breaks, dtype=float)
    edges = np.unique(
        np.concatenate(
            [
                np.linspace(a, b, min_intervals + 1)
                for a, b in zip(breaks[:-1], breaks[1:], strict=False)
            ]
        )
    )
    probe = ArcLengthTable(
        path, edges, np.zeros_like(edges), int(order), float(tol), 0, nodes, weights
    )
    evals = 0
    first = probe._rule(edges[:-1], edges[1:])
    evals += first.size * order
    estimate = float(np.sum(first))
    if not estimate > 0:
        raise MotionError("arc length: the path has zero length; give points that differ")
    width = edges[-1] - edges[0]
    # depth-first refinement with an explicit stack (intervals kept in order)
    u_out, ds_out = [edges[0]], []
    stack = [
        (a, b, w, 0)
        for a, b, w in zip(edges[:-1][::-1], edges[1:][::-1], first[::-1], strict=False)
    ]
    while stack:
        a, b, whole, depth = stack.pop()
        m = 0.5 * (a + b)
        halves = probe._rule(np.array([a, m]), np.array([m, b]))
        evals += 2 * order
        if abs(halves.sum() - whole) <= tol * estimate * (b - a) / width:
            u_out += [m, b]
            ds_out += [halves[0], halves[1]]
            continue
        if depth >= max_depth:
            raise MotionError(
                f"arc length: no convergence on u in [{a:.6g}, {b:.6g}] after {max_depth} "
                "halvings; the path may have a cusp there (raise tol or remove the cusp)"
            )
        stack.append((m, b, halves[1], depth + 1))
        stack.append((a, m, halves[0], depth + 1))
    u = np.array(u_out)
    s = np.concatenate([[0.0], np.cumsum(ds_out)])
    return ArcLengthTable(path, u, s, int(order), float(tol), evals, nodes, weights)


def fixed_rule_length(path, order: int, subdivisions: int) -> tuple[float, int]:
    """Length by one fixed Gauss–Legendre rule: (length [m], |Q'| evaluations).

    One ``order``-point rule on each of ``subdivisions`` equal parts of every piece, no
    adaptivity; for accuracy-against-cost studies.
    """
    nodes, weights = np.polynomial.legendre.leggauss(int(order))
    breaks = np.asarray(path.breaks, dtype=float)
    edges = np.unique(
        np.concatenate(
            [
                np.linspace(a, b, subdivisions + 1)
                for a, b in zip(breaks[:-1], breaks[1:], strict=False)
            ]
        )
    )
    a, b = edges[:-1], edges[1:]
    half = 0.5 * (b - a)
    x = (0.5 * (a + b))[:, None] + half[:, None] * nodes
    speed = np.linalg.norm(path.derivative(x), axis=-1)
    return float(np.sum(half * np.sum(weights * speed, axis=-1))), int(x.size)
