"""Independent references for the problem tests: finite differences and a direct IPOPT call."""

from __future__ import annotations

import casadi as ca
import numpy as np


def second_differences(f, x: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """∇²f from function values only (four-point mixed differences)."""
    n = x.size
    H = np.zeros((n, n))
    E = np.eye(n) * h
    for i in range(n):
        for j in range(i, n):
            H[i, j] = H[j, i] = (
                f(x + E[i] + E[j]) - f(x + E[i] - E[j]) - f(x - E[i] + E[j]) + f(x - E[i] - E[j])
            ) / (4 * h * h)
    return H


def ipopt(problem, x0: np.ndarray, p: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Solve ``problem`` with casadi.nlpsol('ipopt') directly (not through nlpik's back ends):
    (x, f)."""
    opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": 1e-12,
        "ipopt.max_iter": 500,
    }
    S = ca.nlpsol("s", "ipopt", problem.nlp(), opts)
    r = S(
        x0=x0,
        p=problem.p0 if p is None else p,
        lbx=problem.lbx,
        ubx=problem.ubx,
        lbg=problem.lbg,
        ubg=problem.ubg,
    )
    assert S.stats()["success"], S.stats()["return_status"]
    return np.asarray(r["x"]).ravel(), float(r["f"])
