"""A success test on the stacked residual that compiled code can evaluate: the certificate.

:func:`nlpik.solvers.solve` judges success on recomputed FK with each goal's own error measures
(position [m], orientation [rad], aim [rad], distance [m]).  The compiled loop sees only the
stacked soft residual r = (√w₁ r₁, √w₂ r₂, ...), so each goal kind gives a *verdict* on its own
rows (:meth:`~nlpik.goals.base.Goal.certificate`, built from :mod:`nlpik.goals.verdict`): met,
unmet, or undecided where the rows cannot tell (a weight or scale of 0, a value within round-off
of its bound).  Each verdict agrees with the judge wherever it decides, so the certificate
accepts exactly what the judge accepts: the loop stops when every goal is met, and asks the
judge in Python (:meth:`~nlpik.problem.Problem.success`) when the others are undecided.

A problem with a goal kind that gives no verdict has no certificate (:func:`certificate` returns
None): the fast path judges each of its attempts in Python.
"""

from __future__ import annotations

import casadi as ca

from nlpik.goals import verdict
from nlpik.measures import ERROR_UNITS
from nlpik.problem import Problem
from nlpik.solvers.fastpath.goal_rows import soft_rows

#: The order of the tolerance vector the certificate takes.
MEASURES: tuple[str, ...] = tuple(ERROR_UNITS)


def certificate_function(problem: Problem) -> ca.Function | None:
    """verdict(r, p, tol): :func:`certificate` as a Function, built once per problem; None
    when some goal kind gives no verdict."""

    def make():
        r = ca.SX.sym("r", problem.residual.shape[0])
        tol = ca.SX.sym("tol", len(MEASURES))
        v = certificate(problem, r, problem.p, tol)
        return None if v is None else ca.Function("cert", [r, problem.p, tol], [v])

    return problem.cache.prepared(("certificate",), make)


def certificate(problem: Problem, r: ca.SX, p: ca.SX, tol: ca.SX) -> ca.SX | None:
    """The verdict (:mod:`nlpik.goals.verdict`) on every soft goal at once, an SX expression.

    ``r`` (m×1) is the stacked residual at parameters ``p``, ``tol`` the tolerances (one per
    :data:`MEASURES`).  None when some goal kind gives no verdict.
    """
    tau = {m: tol[i] for i, m in enumerate(MEASURES)}
    verdicts = []
    for b, rows in soft_rows(problem):
        start = b.p_slice.start
        v = b.goal.certificate(r[rows], p[start + 1 : b.p_slice.stop], p[start], tau)
        if v is None:
            return None
        verdicts.append(v)
    return verdict.combine(verdicts)
