"""``jacobian-transpose``: Δθ = −α Jᵀr on the stacked soft residual (Wolovich & Elliott 1984;
Balestrino et al. 1984), with the limits imposed by clipping.

With r(θ) the stacked residual (f = |r|²) and J = ∂r/∂θ, −Jᵀr is the steepest-descent direction
of f/2.  The step length is the standard choice that minimises the linearised residual along it,

    α = ⟨r, JJᵀr⟩ / ⟨JJᵀr, JJᵀr⟩,

so no tuning is needed.  Because clipping at the limits (and the nonlinearity) can make that
step increase f, a step that does is halved up to ``backtracks`` times (0: take every step
as the classical method does).  ``max_step`` caps ‖Δθ‖∞.  Works on every soft goal kind; hard
goals and linear constraints are not handled (``Takes(rows="none")``: :func:`~nlpik.solvers.solve`
refuses them and names back ends that take the problem).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from nlpik.solvers import loop as iteration_loop
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.goals_met import GoalsMet
from nlpik.solvers.loop import IterationLoop
from nlpik.solvers.residual import Residual, cap_step
from nlpik.solvers.result import RawResult, Recorder, Status


@register
class JacobianTransposeSolver(Solver):
    """The Jacobian-transpose method with the ⟨r, JJᵀr⟩/|JJᵀr|² step."""

    name = "jacobian-transpose"
    description = "Jacobian transpose, step <r,JJ'r>/|JJ'r|^2, limits by clipping"
    family = "baseline"
    stops = iteration_loop.STOPS
    takes = Takes(rows="none")
    settings: ClassVar[dict[str, Any]] = {
        **iteration_loop.SETTINGS,  # no objective threshold: stop when the goals are met
        "backtracks": 8,  # halvings of a step that increases f (0: never)
        "max_step": 0.5,  # cap on ‖Δθ‖∞ per step [rad or m], None for none
        "xtol": 1e-12,  # smallest step ‖Δθ‖∞ before stopping
    }
    setting_help: ClassVar[dict[str, str]] = {
        **iteration_loop.HELP,
        "backtracks": "halvings of a step that increases f before giving up on it (0: never) [-]",
        "max_step": "cap on ‖Δθ‖∞ per step [rad or m]; null for none",
        "xtol": "stop when the step ‖Δθ‖∞ is below this [rad or m]",
    }

    def prepare(self, problem, st):
        """Build the buffered residual and its Jacobian (counted as setup)."""
        # build (r, ∂r/∂θ) here, so it counts as setup, not as the first solve
        problem.fast("residual_fn")

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Steps Δθ = −α Jᵀr, α minimising the linearised residual, halved until f drops."""
        residual = Residual(problem, p)
        lo, hi = problem.lbx, problem.ubx
        loop = IterationLoop(st, GoalsMet(problem, p))
        q = np.clip(np.asarray(q0, dtype=float), lo, hi)
        r, J, f = residual(q)
        recorder.record(q, f, alpha=0.0, step=0.0)
        while loop.next(f, q, r):
            g = J.T @ r
            Jg = J @ g
            denom = float(Jg @ Jg)
            if denom <= 0.0:
                loop.stop(Status.LOCAL_MINIMUM, "zero gradient")
                break
            alpha = float(r @ Jg) / denom
            dq = cap_step(-alpha * g, st["max_step"])
            for _ in range(int(st["backtracks"]) + 1):
                q_new = np.clip(q + dq, lo, hi)
                r_new, J_new, f_new = residual(q_new)
                if f_new < f:
                    break
                dq *= 0.5
            step = float(np.max(np.abs(q_new - q)))
            if f_new >= f and st["backtracks"] > 0:
                loop.stop(Status.LOCAL_MINIMUM, "no decrease along -J'r within the limits")
                break
            q, r, J, f = q_new, r_new, J_new, f_new
            recorder.record(q, f, alpha=alpha, step=step)
            if step <= st["xtol"]:
                loop.stop(Status.LOCAL_MINIMUM, "step below xtol")
                break
        return loop.result(q, n_f=residual.n, n_grad=residual.n)
