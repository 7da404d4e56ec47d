"""Where each soft goal's rows sit in the stacked residual, and what the goals say about them.

The fast path works on the stacked soft residual r = (√w₁ r₁, √w₂ r₂, ...) and knows nothing of
goal kinds: each kind's module says what its rows mean through the hooks of
:class:`~nlpik.goals.base.Goal` (its certificate, :meth:`~nlpik.goals.base.Goal.certificate`,
and the scales it lets the continuation relax, :meth:`~nlpik.goals.base.Goal.relaxed_scales`).
This module maps those per-goal answers onto the stacked residual and the parameter vector p.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from nlpik.goals.base import GoalContext
from nlpik.problem import Problem
from nlpik.problem.problem import GoalBlock


def soft_rows(problem: Problem) -> list[tuple[GoalBlock, slice]]:
    """Every soft goal's block and its rows of the stacked residual, in stacking order."""
    q = ca.SX.sym("q", problem.dof)
    frame = (ca.SX.sym("R", 3, 3), ca.SX.sym("p", 3, 1))
    ctx = GoalContext(lambda site: frame, q, problem.kinematics)
    out, k = [], 0
    for b in problem.blocks:
        if not b.hard:
            v = ca.SX.sym("v", b.p_slice.stop - b.p_slice.start - 1)
            n = int(b.goal.residual(ctx, v).shape[0])
            out.append((b, slice(k, k + n)))
            k += n
    return out


def relaxed_scales(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """(where in p, which residual rows): the values the goals let the continuation relax
    (:meth:`~nlpik.goals.base.Goal.relaxed_scales`) and the stacked rows they multiply."""
    where, rows = [], []
    for b, sl in soft_rows(problem):
        for index, goal_rows in b.goal.relaxed_scales():
            where.append(b.p_slice.start + 1 + index)  # p holds the weight, then the values
            rows += [sl.start + i for i in goal_rows]
    return np.array(where, dtype=int), np.array(rows, dtype=int)
