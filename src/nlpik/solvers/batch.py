"""Build once, solve many: one built problem re-targeted for a batch of goal sets.

Goal targets and weights are NLP parameters (:meth:`~nlpik.problem.Problem.pack`), so a problem
built and compiled once solves any number of targets of the same structure — the same goal kinds
on the same sites, in the same order.  :func:`solve_many` loops :func:`~nlpik.solvers.solve`
over them, each from ``q0`` or, with ``warm_start``, from the previous solution (a goal dragged
in small steps).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from nlpik.errors import SolverError
from nlpik.solvers.base import solve
from nlpik.solvers.result import SolveResult


def target_parameters(problem, target) -> np.ndarray:
    """The parameter vector p of ``target``: a list of soft goals, a (soft goals, hard goals) pair,
    or p itself (a 1-D array of ``problem.p0``'s size)."""
    if isinstance(target, np.ndarray):
        return target
    if (
        isinstance(target, tuple)
        and len(target) == 2
        and all(isinstance(t, (list, tuple)) for t in target)
    ):
        return problem.pack(*target)
    if isinstance(target, (list, tuple)):
        return problem.pack(list(target))
    raise SolverError(
        f"a target is a list of goals, a (soft, hard) pair of goal lists or a parameter vector; "
        f"got {type(target).__name__}"
    )


def solve_many(
    problem,
    targets: Iterable,
    solver: str = "ipopt",
    settings: dict | None = None,
    q0: np.ndarray | None = None,
    warm_start: bool = False,
) -> list[SolveResult]:
    """Solve ``problem`` once per target, reusing everything it compiled.

    Args:
        problem: built with goals of the targets' structure (:func:`~nlpik.problem.build_problem`).
        targets: each a list of soft goals, a (soft, hard) pair, or a parameter vector p.
        solver: back-end name, as for :func:`~nlpik.solvers.solve`.
        settings: back-end settings, as for :func:`~nlpik.solvers.solve`; the back end is prepared
            once for all targets.
        q0: start of every solve (default: the rest pose), or of the first with ``warm_start``.
        warm_start: start each solve from the previous one's joints (when finite).

    Returns:
        One :class:`~nlpik.solvers.SolveResult` per target, in order.
    """
    results = []
    q = q0
    for target in targets:
        r = solve(problem, solver, settings, q0=q, p=target_parameters(problem, target))
        results.append(r)
        if warm_start and np.all(np.isfinite(r.q)):
            q = r.q
    return results
