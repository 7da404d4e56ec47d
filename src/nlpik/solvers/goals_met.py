"""Whether the goals are met at a point, cheaply, for back ends that stop on the tolerances.

A back end with its own loop (the paper's method, DLS, the Jacobian transpose, CCD, FABRIK) stops
when every goal is met within the problem's tolerances — the tolerance set the user asked for
(``nlpik solve --tolerance``, a config's ``tolerances``, ``build_problem(tolerances=...)``) —
rather than on an objective threshold of its own, so that a tighter tolerance is honoured and a
looser one is not overshot.

:class:`GoalsMet` asks each goal kind's certificate (:meth:`~nlpik.goals.base.Goal.certificate`,
the verdict the compiled fast path stops on) on the stacked residual: exact wherever it decides,
a few microseconds in CasADi's virtual machine; where it cannot tell (a weight of 0, a value
within round-off of a bound, a kind without a certificate), and to confirm the joint limits and
the constraint rows, it asks the judge itself (:meth:`~nlpik.problem.Problem.success`).  A
problem with a goal that has no error measure (a posture: a preference, not a task) is never
"met" early: the back end minimises it to its own convergence test.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.goals.verdict import MET, UNDECIDED
from nlpik.problem.problem import Problem


def _verdict_function(problem: Problem) -> ca.Function:
    """verdict(r, p): the certificate at the problem's own tolerances (constants)."""
    from nlpik.solvers.fastpath.certificate import MEASURES, certificate_function

    r = ca.SX.sym("r", problem.residual.shape[0])
    tol = ca.DM([problem.tolerances.get(m, np.inf) for m in MEASURES])
    fn = certificate_function(problem)
    v = ca.SX(UNDECIDED) if fn is None else fn(r, problem.p, tol)
    return ca.Function("verdict", [r, problem.p], [v])


class GoalsMet:
    """``met(q, r=None)``: whether the goals are met at joints q (r: the stacked residual there,
    when the caller has it; else it is evaluated), judged as :func:`nlpik.solvers.solve` judges."""

    def __init__(self, problem: Problem, p: np.ndarray) -> None:
        self.problem, self.p = problem, p
        self.verdict = problem.cache.buffered("verdict", lambda: _verdict_function(problem))
        self.residual = problem.cache.buffered(
            "residual_only", lambda: ca.Function("r", [problem.x, problem.p], [problem.residual])
        )
        self.constrained = problem.n_g > 0
        # a goal with no error measure (posture) is a preference, not a task: the back end
        # minimises it to convergence instead of stopping when the tasks are met
        self.tasks = all(e for e in problem.goal_errors(problem.figure.rest))

    def __call__(self, q: np.ndarray, r: np.ndarray | None = None) -> bool:
        """Whether every goal is met at q (and no limit or constraint row is violated); False
        when a goal is a preference without an error measure (posture)."""
        if not self.tasks:
            return False
        if r is None:
            r = self.residual(q, self.p)[0]
        v = float(self.verdict(r, self.p)[0].item())
        if v == MET and not self.constrained:
            pr, tol = self.problem, self.problem.tolerances["constraint"]
            return bool(np.all(q >= pr.lbx - tol) and np.all(q <= pr.ubx + tol))
        if v in (MET, UNDECIDED):
            return self.problem.success(q, self.p)
        return False
