"""Damped least squares: ``dls`` (Levenberg–Marquardt, adaptive damping) and ``dls-fixed``
(constant damping, Wampler 1986 / Nakamura & Hanafusa 1986).

On the stacked soft residual r(θ) (so f = |r|², every goal kind contributes rows) with its
Jacobian J = ∂r/∂θ, the step is

    Δθ = −(JᵀJ + λ²I)⁻¹ Jᵀ r     (= −Jᵀ(JJᵀ + λ²I)⁻¹ r, the smaller system is solved),

and the joint limits are imposed by projection: θ ← clip(θ + Δθ, lower, upper).

``dls`` accepts a step only if f decreases, then divides λ by ``damping_down``; a rejected step
multiplies λ by ``damping_up`` (Levenberg's rule).  With ``freeze_limits`` (on for ``dls``) the
coordinates that sit at a limit with the gradient pushing them outward are left out of the
system for that step, so the others are not dragged by a step that clipping would cancel.
``dls-fixed`` is the classical method: constant λ = ``damping``, every step taken, plain
clipping.  Both cap ‖Δθ‖∞ at ``max_step`` (0.2 rad): a Gauss–Newton step from a singular pose
(a straight arm) is huge, and clipping it slams every joint against a limit — measured on a
5-link planar arm, the cap raised success from 5/10 to 10/10.  Neither handles hard goals or linear
constraints (``Takes(rows="none")``: :func:`~nlpik.solvers.solve` refuses them, naming the back ends
that take the problem).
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


def damped_step(J: np.ndarray, r: np.ndarray, lam: float) -> np.ndarray:
    """−(JᵀJ + λ²I)⁻¹Jᵀr, through whichever of the two normal systems is smaller."""
    m, n = J.shape
    try:
        if m < n:
            return -J.T @ np.linalg.solve(J @ J.T + lam * lam * np.eye(m), r)
        return -np.linalg.solve(J.T @ J + lam * lam * np.eye(n), J.T @ r)
    except np.linalg.LinAlgError:
        return -np.linalg.lstsq(J, r, rcond=None)[0]


class _DLS(Solver):
    family = "baseline"
    stops = iteration_loop.STOPS
    takes = Takes(rows="none")
    adaptive = True
    settings: ClassVar[dict[str, Any]] = {
        **iteration_loop.SETTINGS,  # no objective threshold: stop when the goals are met
        "damping": 0.1,  # λ (initial for dls, constant for dls-fixed) [residual units per rad]
        "damping_up": 4.0,
        "damping_down": 2.0,
        "damping_min": 1e-6,
        "damping_max": 1e8,  # dls stops when λ exceeds this (no decrease possible)
        "xtol": 1e-12,  # smallest accepted step ‖Δθ‖∞ before stopping
        "max_step": 0.2,  # cap on ‖Δθ‖∞ per step [rad or m], None for none
        "freeze_limits": True,  # leave coordinates pushed against a limit out of the step
    }
    setting_help: ClassVar[dict[str, str]] = {
        **iteration_loop.HELP,
        "damping": (
            "λ of the damped step (JᵀJ + λ²I)Δθ = −Jᵀr: the initial λ (dls), the constant λ "
            "(dls-fixed) [residual units per rad]"
        ),
        "damping_up": "factor λ grows by after a step that does not lower f (dls) [-]",
        "damping_down": "factor λ shrinks by after a step that lowers f (dls) [-]",
        "damping_min": "smallest λ (dls)",
        "damping_max": "largest λ: dls stops when λ would exceed it (no decrease possible)",
        "xtol": "stop when the accepted step ‖Δθ‖∞ is below this [rad or m]",
        "max_step": "cap on ‖Δθ‖∞ per step [rad or m]; null for none",
        "freeze_limits": "leave coordinates pushed against a limit out of the step",
    }

    def prepare(self, problem, st):
        # build (r, ∂r/∂θ) here, so it counts as setup, not as the first solve
        problem.fast("residual_fn")

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        residual = Residual(problem, p)
        lo, hi = problem.lbx, problem.ubx
        loop = IterationLoop(st, GoalsMet(problem, p))
        q = np.clip(np.asarray(q0, dtype=float), lo, hi)
        r, J, f = residual(q)
        lam = float(st["damping"])
        recorder.record(q, f, damping=lam, step=0.0)
        while loop.next(f, q, r):
            Jw = J
            if st["freeze_limits"]:
                grad = J.T @ r
                held = ((q <= lo) & (grad > 0)) | ((q >= hi) & (grad < 0))
                Jw = J * ~held
            dq = cap_step(damped_step(Jw, r, lam), st["max_step"])
            q_new = np.clip(q + dq, lo, hi)
            r_new, J_new, f_new = residual(q_new)
            step = float(np.max(np.abs(q_new - q)))
            if not self.adaptive or f_new < f:
                q, r, J, f = q_new, r_new, J_new, f_new
                if self.adaptive:
                    lam = max(lam / st["damping_down"], st["damping_min"])
                recorder.record(q, f, damping=lam, step=step)
                if step <= st["xtol"]:
                    loop.stop(Status.LOCAL_MINIMUM, "step below xtol")
                    break
            else:
                lam *= st["damping_up"]
                recorder.record(q, f, damping=lam, step=0.0)
                if lam > st["damping_max"]:
                    loop.stop(Status.LOCAL_MINIMUM, "damping above damping_max (no decrease)")
                    break
        return loop.result(
            q, n_f=residual.n, n_grad=residual.n, message=f"{loop.reason}; final damping {lam:.3g}"
        )


@register
class DLSSolver(_DLS):
    """Levenberg–Marquardt damped least squares with adaptive damping and clipping at the limits."""

    name = "dls"
    description = "damped least squares / Levenberg–Marquardt, adaptive damping, limits by clipping"


@register
class FixedDLSSolver(_DLS):
    """Classical damped least squares with constant damping (every step taken)."""

    name = "dls-fixed"
    description = "damped least squares with constant damping, limits by clipping"
    adaptive = False
    settings: ClassVar[dict[str, Any]] = {**_DLS.settings, "damping": 0.05, "freeze_limits": False}
