"""A success test on the stacked residual that compiled code can evaluate: the certificate.

:func:`nlpik.solvers.solve` judges success on recomputed FK with each goal's own error measures
(position [m], orientation [rad], aim [rad], distance [m]).  The compiled loop sees only the stacked
soft residual r = (√w₁ r₁, √w₂ r₂, ...), so it stops on a test that *implies* those measures are
within tolerance — never a weaker one, so that the judge always agrees with an early exit.

Per goal kind (w the goal's weight, τ the tolerance of its measure):

- position, line, box, plane, half-space: the error is |rᵢ| exactly (a point's distance to the
  target, the line, the box, the plane; the half-space residual is max(0, signed distance)):
  |√w rᵢ|² ≤ w τ².
- aim: rᵢ = a − d̂ for unit vectors, |a − d̂| = 2 sin(θ/2): |√w rᵢ|² ≤ w (2 sin(τ/2))².
- orientation (rows c_x(x_g − x_e), c_y(y_g − y_e)): for the rotation M = R_gᵀR_e by θ about a
  unit axis n, |M e_x − e_x|² + |M e_y − e_y|² = 2(1 − cos θ)(1 + n_z²) ≥ 4 sin²(θ/2), so
  S = |x_g − x_e|² + |y_g − y_e|² ≤ 4 sin²(τ/2) implies θ ≤ τ.  With the rows' scales this reads
  c_y²|r_x|² + c_x²|r_y|² ≤ w c_x² c_y² 4 sin²(τ/2), and needs c_x, c_y > 0.
- pose: the position test on rows 0–2 and the orientation test on rows 3–8.
- posture: no error measure, always met.

A goal of weight 0 has a zero residual whatever its error, so it is never certified; neither is a
goal kind not listed here (:func:`certificate` returns None: the caller judges such problems in
Python).  Tolerances are shrunk by ``MARGIN`` against round-off between the compiled residual and
the judge's numpy error measures.
"""

from __future__ import annotations

import casadi as ca

from nlpik.goals.base import GoalContext
from nlpik.measures import ERROR_UNITS
from nlpik.problem import Problem

#: The order of the tolerance vector the certificate takes.
MEASURES: tuple[str, ...] = tuple(ERROR_UNITS)
#: Relative shrink of every tolerance (round-off between compiled and numpy evaluation).
MARGIN = 1e-6

_DISTANCE_KINDS = {
    "position": "position",
    "line": "distance",
    "box": "distance",
    "plane": "distance",
    "halfspace": "distance",
}


def residual_rows(problem: Problem) -> list[int]:
    """The number of residual rows of every soft goal, in the order they are stacked."""
    q = ca.SX.sym("q", problem.dof)
    frame = (ca.SX.sym("R", 3, 3), ca.SX.sym("p", 3, 1))
    ctx = GoalContext(lambda site: frame, q)
    rows = []
    for b in problem.blocks:
        if not b.hard:
            v = ca.SX.sym("v", b.p_slice.stop - b.p_slice.start - 1)
            rows.append(int(b.goal.residual(ctx, v).shape[0]))
    return rows


def certificate(problem: Problem, r: ca.SX, p: ca.SX, tol: ca.SX) -> ca.SX | None:
    """The certificate: an SX expression, 1 where every soft goal is proved met, else 0.

    It is 1 where the residual ``r`` (m×1) at parameters ``p`` proves every soft goal met within
    the tolerances ``tol`` (one per :data:`MEASURES`); None when some goal kind cannot be
    certified from its residual (see the module docstring).
    """
    index = {m: i for i, m in enumerate(MEASURES)}
    tau = {m: tol[index[m]] * (1 - MARGIN) for m in MEASURES}
    chord = {m: 2 * ca.sin(tau[m] / 2) for m in ("orientation", "aim")}
    tests = []
    k = 0
    soft = [b for b in problem.blocks if not b.hard]
    for b, n in zip(soft, residual_rows(problem), strict=True):
        kind = b.goal.kind
        rb = r[k : k + n]
        k += n
        w = p[b.p_slice.start]
        v = p[b.p_slice.start + 1 : b.p_slice.stop]
        if kind == "posture":
            continue
        tests.append(w > 0)
        if kind in _DISTANCE_KINDS:
            tests.append(ca.sumsqr(rb) <= w * tau[_DISTANCE_KINDS[kind]] ** 2)
        elif kind == "aim":
            tests.append(ca.sumsqr(rb) <= w * chord["aim"] ** 2)
        elif kind == "orientation":
            tests += _orientation(rb, w, v[6], v[7], chord["orientation"])
        elif kind == "pose":
            tests.append(ca.sumsqr(rb[0:3]) <= w * tau["position"] ** 2)
            tests += _orientation(rb[3:9], w, v[9], v[10], chord["orientation"])
        else:
            return None
    met = ca.SX(1)
    for t in tests:
        met = ca.logic_and(met, t)
    return met


def _orientation(rb: ca.SX, w: ca.SX, cx: ca.SX, cy: ca.SX, chord: ca.SX) -> list:
    """The orientation test on the six rows (c_x(x_g − x_e), c_y(y_g − y_e)) of weight w."""
    lhs = cy**2 * ca.sumsqr(rb[0:3]) + cx**2 * ca.sumsqr(rb[3:6])
    return [cx > 0, cy > 0, lhs <= w * cx**2 * cy**2 * chord**2]
