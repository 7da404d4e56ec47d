"""The nearest feasible start on the linear rows, for methods whose iterates stay feasible
(zhao-badler, sqp-trust-region)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.problem.problem import Problem


class LinearProjection:
    """min ½|θ − q|² within the joint limits and the linear rows of ``problem``: the nearest
    feasible start for methods whose iterates stay feasible (one small QP, CasADi's ``qrqp``,
    built once per problem)."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.H, self.A = ca.DM.eye(problem.dof), ca.DM(problem.linear.A)
        opts = {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
        }
        self.qp = ca.conic(
            "nlpik_project_start", "qrqp", {"h": self.H.sparsity(), "a": self.A.sparsity()}, opts
        )

    def __call__(self, q: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """The projection of ``q``, clipped into the limits (qrqp starts from ``x0``, default 0)."""
        pr, lin = self.problem, self.problem.linear
        start = {} if x0 is None else {"x0": x0}
        sol = self.qp(
            h=self.H, g=-q, a=self.A, lba=lin.lb, uba=lin.ub, lbx=pr.lbx, ubx=pr.ubx, **start
        )
        return np.clip(np.asarray(sol["x"]).ravel(), pr.lbx, pr.ubx)
