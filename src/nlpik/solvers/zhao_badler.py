"""``zhao-badler``: the paper's own method — a variable-metric (BFGS) active-set method for
linearly constrained problems.

Zhao & Badler, "Inverse Kinematics Positioning Using Nonlinear Programming for Highly
Articulated Figures", ACM TOG 13(4):313–336, 1994, minimise the weighted goal potential
G(θ) = Σ wᵢ Pᵢ(eᵢ(θ)) (plus joint "rigidity" terms) subject to *linear* constraints only — the
joint limits and linear relations A θ {≤, =} b between joint angles — and solve it with a
variable-metric method for linearly constrained problems.  This module is an implementation of
that class of method: the quasi-Newton step projected onto the active constraints (gradient
projection after Rosen 1960, in the variable metric as in Goldfarb 1969), not a transcription of
the Jack code.

* **Constraints** are rows nᵢᵀθ ≥ cᵢ: the finite joint limits and the finite sides of
  lb ≤ Aθ ≤ ub; a row with lb = ub (a coordinate with lower = upper) is an equality, always active.
* **Feasible start.**  q0 is clipped to the limits; if a linear row is still broken, q0 is
  projected onto {limits, rows} (min |θ − q0|², CasADi's ``qrqp``, built once per problem).
  The active set starts as the equalities and the inequalities with zero slack.
* **Direction.**  With H ≈ (∇²f)⁻¹ positive definite and the active rows N (k × n), the multiplier
  estimates are λ = (N H Nᵀ)⁻¹ N H g and the step is the quasi-Newton step projected onto the
  null space of N in the metric of H:  d = −H (g − Nᵀλ).  N d = 0, so active rows stay active;
  ‖g − Nᵀλ‖∞ (zero exactly when the projected gradient is) measures stationarity.
* **Release.**  A row whose multiplier has the wrong sign (λⱼ < 0: f wants to leave it) is
  dropped, the most negative first.  By default at once (Rosen's rule); with a finite
  ``release_ratio`` r only once ‖g − Nᵀλ‖∞ ≤ r|λⱼ| (closer to stationarity on the face, fewer
  zigzags; measured on the humanoid's five pose goals it found fewer solutions, 0/12 at r = 1
  against 6/12 at once).  A release that would not let the iterate leave the row is undone.
* **Ratio test.**  The step length is limited to α_max = min over inactive rows with nᵢᵀd < 0 of
  (nᵢᵀθ − cᵢ)/(−nᵢᵀd), so every iterate is feasible; the row that stops the step is added (a
  joint limit is then met exactly).
* **Line search.**  Backtracking (Armijo, safeguarded quadratic interpolation) on f from
  α = min(1, α_max).  The trial step is capped at ``max_step`` (0.5 rad; ``first_step`` while
  H has no curvature information yet), as quasi-Newton codes cap their steps: an uncapped BFGS
  step on the strongly nonlinear FK throws joints onto their limits, where the active set then
  holds them (measured on chain-7 pose goals: 6/12 solved uncapped, 11/12 capped).
* **BFGS** update of the inverse Hessian with s = Δθ, y = Δ∇f, skipped when sᵀy ≤ 0; the first
  update is preceded by the scaling H = (sᵀy / yᵀy) I.  H is kept for the whole space and the
  active set enters only through the projection, so it stays consistent as rows are added and
  released (every s lies on the current face).  A non-descent direction or a failed line search
  resets H to I once.
* **Stops:** f ≤ ``tol``; stationarity ≤ ``gtol`` with no wrong-sign multiplier (a KKT point);
  a step shorter than ``xtol``; ``max_iter``; ``time_limit``.

Like every active-set method it commits to the limits it meets: from a limit-bound start (the
humanoid's straight knees) it ends in a limit-bound local minimum more often than an interior
point method (measured: 4/12 against IPOPT's 12/12 on four position goals; L-BFGS-B, also active
set, 6/12).  Gradients come from CasADi AD through the buffered ``grad_fn``.  Nonlinear hard
goals are not part of the method (``takes = Takes(rows="linear")``):
:func:`~nlpik.solvers.solve` refuses them and names the back ends that take the problem.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError
from nlpik.problem.problem import Problem
from nlpik.solvers import loop as iteration_loop
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.goals_met import GoalsMet
from nlpik.solvers.loop import IterationLoop
from nlpik.solvers.projection import LinearProjection
from nlpik.solvers.residual import cap_step
from nlpik.solvers.result import RawResult, Recorder, Status


class LinearSet:
    """Rows nᵢᵀθ ≥ cᵢ from the joint limits and linear rows; ``eq[i]`` marks equalities and
    ``bound[i]`` the coordinate of a joint-limit row (−1 for a general row)."""

    def __init__(self, problem: Problem) -> None:
        n = problem.dof
        N, c, eq, bound = [], [], [], []
        eye = np.eye(n)
        for i in range(n):
            lo, hi = problem.lbx[i], problem.ubx[i]
            if np.isfinite(lo) and lo == hi:
                N.append(eye[i]), c.append(lo), eq.append(True), bound.append(i)
                continue
            if np.isfinite(lo):
                N.append(eye[i]), c.append(lo), eq.append(False), bound.append(i)
            if np.isfinite(hi):
                N.append(-eye[i]), c.append(-hi), eq.append(False), bound.append(i)
        lin = problem.linear
        if lin is not None:
            for a, lo, hi in zip(lin.A, lin.lb, lin.ub, strict=True):
                if np.isfinite(lo) and lo == hi:
                    N.append(a), c.append(lo), eq.append(True), bound.append(-1)
                    continue
                if np.isfinite(lo):
                    N.append(a), c.append(lo), eq.append(False), bound.append(-1)
                if np.isfinite(hi):
                    N.append(-a), c.append(-hi), eq.append(False), bound.append(-1)
        self.N = np.array(N, dtype=float).reshape(-1, n)
        self.c = np.array(c, dtype=float)
        self.eq = np.array(eq, dtype=bool)
        self.bound = np.array(bound, dtype=int)

    @property
    def m(self) -> int:
        """Number of rows."""
        return self.c.size

    def slack(self, x: np.ndarray) -> np.ndarray:
        """nᵢᵀx − cᵢ (≥ 0 when feasible)."""
        return self.N @ x - self.c


def _independent(N: np.ndarray, v: np.ndarray, tol: float = 1e-10) -> bool:
    """Whether row v is linearly independent of the rows of N."""
    if N.shape[0] == 0:
        return bool(np.linalg.norm(v) > tol)
    coef, *_ = np.linalg.lstsq(N.T, v, rcond=None)
    return bool(np.linalg.norm(N.T @ coef - v) > tol * max(1.0, np.linalg.norm(v)))


@register
class ZhaoBadlerSolver(Solver):
    """Zhao & Badler's BFGS method with gradient projection on the linear constraints."""

    name = "zhao-badler"
    description = (
        "the paper's method: BFGS variable metric, active-set gradient projection on limits and "
        "linear rows"
    )
    family = "paper"
    stops = iteration_loop.STOPS
    takes = Takes(rows="linear")  # joint limits and linear rows; hard (nonlinear) goals: no
    settings: ClassVar[dict[str, Any]] = {
        **iteration_loop.SETTINGS,  # no objective threshold: stop when the goals are met
        "max_iter": 1000,  # BFGS needs a few times n iterations: 200 is too few at 50 DoF
        "gtol": 1e-9,  # stationarity ‖g − Nᵀλ‖∞ at a KKT point
        "xtol": 1e-12,  # smallest step ‖Δθ‖∞ [rad or m] before stopping
        "armijo": 1e-4,  # sufficient-decrease constant c₁
        "max_backtracks": 30,
        "release_ratio": float("inf"),  # drop a row once ‖g − Nᵀλ‖∞ ≤ ratio · |λⱼ| (inf: at once)
        "active_tol": 1e-10,  # a row is active at the start when its slack is below this
        "first_step": 0.1,  # largest ‖Δθ‖∞ of a trial step while H is still the identity [rad or m]
        "max_step": 0.5,  # largest ‖Δθ‖∞ of any trial step [rad or m], None for none
    }
    setting_help: ClassVar[dict[str, str]] = {
        **iteration_loop.HELP,
        "gtol": "stop at a KKT point: stationarity ‖g − Nᵀλ‖∞ below this",
        "xtol": "stop when the step ‖Δθ‖∞ is below this [rad or m]",
        "armijo": "sufficient-decrease constant c₁ of the line search [-]",
        "max_backtracks": "step halvings of the line search before it fails [-]",
        "release_ratio": (
            "drop an active row once ‖g − Nᵀλ‖∞ ≤ ratio · |λⱼ| (inf: as soon as λⱼ has the wrong "
            "sign) [-]"
        ),
        "active_tol": "a limit or linear row is active at the start when its slack is below this",
        "first_step": (
            "largest ‖Δθ‖∞ of a trial step while the BFGS matrix is still the identity [rad or m]"
        ),
        "max_step": "largest ‖Δθ‖∞ of any trial step [rad or m]; null for none",
    }

    def prepare(self, problem: Problem, st: dict):
        """The limit and linear rows, and a projection onto the linear rows if there are any."""
        has_rows = problem.linear is not None and problem.linear.m > 0
        return {
            "rows": LinearSet(problem),
            "project": LinearProjection(problem) if has_rows else None,
        }

    # ---- feasible start --------------------------------------------------------------------
    def _feasible(self, problem: Problem, prep: dict, q0: np.ndarray) -> np.ndarray:
        x = np.clip(q0, problem.lbx, problem.ubx)
        lin = problem.linear
        if lin is None or lin.m == 0 or lin.violation(x) <= 1e-12:
            return x
        x = prep["project"](x)
        if lin.violation(x) > 1e-9:
            raise SolverError(
                f"zhao-badler: could not project the start onto the linear constraints "
                f"(violation {lin.violation(x):.3g} after qrqp)"
            )
        return x

    # ---- the method ------------------------------------------------------------------------
    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """The paper's method: variable-metric steps on the face of the active rows, releasing rows
        by their multipliers."""
        rows: LinearSet = prepared["rows"]
        grad = problem.fast("grad_fn")
        loop = IterationLoop(st, GoalsMet(problem, p))
        n = problem.dof
        x = self._feasible(problem, prepared, np.asarray(q0, dtype=float))

        def fg(z):
            f, g = grad(z, p)
            return float(f[0, 0]), g.ravel().copy()

        f, g = fg(x)
        n_f = 1
        # initial active set: equalities, then inequalities at their bound, kept independent
        active: list[int] = []
        slack = rows.slack(x)
        for i in list(np.flatnonzero(rows.eq)) + list(
            np.flatnonzero(~rows.eq & (slack <= st["active_tol"]))
        ):
            if _independent(rows.N[active], rows.N[i]):
                active.append(int(i))
        H = np.eye(n)
        scaled = False
        recorder.record(x, f, active=len(active), step=0.0, stationarity=np.nan)
        while loop.next(f, x):
            d, lam, stat = self._direction(H, g, rows.N[active])
            # release the row with the most negative multiplier (inequalities only)
            if active:
                lam_ineq = np.where(rows.eq[active], np.inf, lam)
                j = int(np.argmin(lam_ineq))
                lj = lam_ineq[j]
                if lj < -st["gtol"] and (
                    stat <= st["release_ratio"] * -lj or np.max(np.abs(d)) <= st["xtol"]
                ):
                    row = active.pop(j)
                    d2, lam2, stat2 = self._direction(H, g, rows.N[active])
                    if rows.N[row] @ d2 > 0:
                        d, lam, stat = d2, lam2, stat2
                    else:
                        active.insert(j, row)
                lam_ineq = np.where(rows.eq[active], np.inf, lam) if active else np.zeros(0)
                wrong = bool(lam_ineq.size and lam_ineq.min() < -st["gtol"])
            else:
                wrong = False
            if stat <= st["gtol"] and not wrong:
                loop.stop(
                    Status.SUCCESS, "KKT point (projected gradient below gtol)", counted=False
                )
                break
            if float(g @ d) >= 0:  # H has lost its descent property: restart the metric
                H, scaled = np.eye(n), False
                d, lam, stat = self._direction(H, g, rows.N[active])
            # short until H has curvature
            d = cap_step(d, st["first_step"] if not scaled else st["max_step"])
            slope = float(g @ d)
            if slope >= 0:  # even steepest descent on the face does not descend: stationary there
                if wrong:
                    loop.stop(
                        Status.LOCAL_MINIMUM,
                        "no descent direction on the active face",
                        counted=False,
                    )
                else:
                    loop.stop(
                        Status.SUCCESS,
                        "KKT point (no descent direction on the active face)",
                        counted=False,
                    )
                break
            # ratio test against the inactive rows
            nd = rows.N @ d
            inactive = np.ones(rows.m, bool)
            inactive[active] = False
            block = inactive & (nd < -1e-14)
            alpha_max, j_block = math.inf, -1
            if block.any():
                idx = np.flatnonzero(block)
                ratios = np.maximum(rows.slack(x)[idx], 0.0) / -nd[idx]
                k = int(np.argmin(ratios))
                alpha_max, j_block = float(ratios[k]), int(idx[k])
            alpha = min(1.0, alpha_max)
            if alpha <= 0.0:  # blocked at once: add the row, stay put
                active.append(j_block)
                recorder.record(x, f, active=len(active), step=0.0, stationarity=stat)
                continue
            # Armijo backtracking
            c1 = st["armijo"]
            for _ in range(int(st["max_backtracks"]) + 1):
                x_new = self._step(
                    x, alpha, d, rows, j_block if alpha == alpha_max else -1, problem
                )
                f_new, g_new = fg(x_new)
                n_f += 1
                if np.isfinite(f_new) and f_new <= f + c1 * alpha * slope:
                    break
                # safeguarded minimiser of the quadratic through f, slope and f_new
                denom = 2.0 * (f_new - f - alpha * slope)
                a_q = (
                    -slope * alpha * alpha / denom
                    if np.isfinite(f_new) and denom > 0
                    else 0.5 * alpha
                )
                alpha = float(np.clip(a_q, 0.1 * alpha, 0.5 * alpha))
            else:
                if not scaled and np.allclose(H, np.eye(n)):
                    loop.stop(Status.LOCAL_MINIMUM, "line search failed")
                    break
                H, scaled = np.eye(n), False
                recorder.record(x, f, active=len(active), step=0.0, stationarity=stat)
                continue
            hit = alpha == alpha_max
            if hit:
                active.append(j_block)
            s, y = x_new - x, g_new - g
            x, f, g = x_new, f_new, g_new
            sy = float(s @ y)
            if sy > 1e-12 * np.linalg.norm(s) * np.linalg.norm(y):
                if not scaled:
                    H = np.eye(n) * (sy / float(y @ y))
                    scaled = True
                Hy = H @ y
                rho = 1.0 / sy
                H = (
                    H
                    + (rho * rho * float(y @ Hy) + rho) * np.outer(s, s)
                    - rho * (np.outer(Hy, s) + np.outer(s, Hy))
                )
            step = float(np.max(np.abs(s)))
            recorder.record(x, f, active=len(active), step=alpha, stationarity=stat)
            if step <= st["xtol"] and not hit:
                loop.stop(Status.LOCAL_MINIMUM, "step below xtol")
                break
        return loop.result(
            x, n_f=n_f, n_grad=n_f, message=f"{loop.reason}; {len(active)} active rows at the end"
        )

    @staticmethod
    def _direction(H: np.ndarray, g: np.ndarray, N: np.ndarray):
        """(d, λ, stationarity): d = −H(g − Nᵀλ), λ = (N H Nᵀ)⁻¹ N H g, ‖g − Nᵀλ‖∞."""
        Hg = H @ g
        if N.shape[0] == 0:
            return -Hg, np.zeros(0), float(np.max(np.abs(g)))
        HN = H @ N.T
        M = N @ HN
        try:
            lam = np.linalg.solve(M, N @ Hg)
        except np.linalg.LinAlgError:
            lam = np.linalg.lstsq(M, N @ Hg, rcond=None)[0]
        r = g - N.T @ lam
        return -(Hg - HN @ lam), lam, float(np.max(np.abs(r)))

    @staticmethod
    def _step(x, alpha, d, rows: LinearSet, j_block: int, problem: Problem) -> np.ndarray:
        """The step x + αd, landing exactly on the blocking row when it is a joint limit, kept
        within limits."""
        z = x + alpha * d
        if j_block >= 0 and rows.bound[j_block] >= 0:
            i = rows.bound[j_block]
            z[i] = rows.c[j_block] if rows.N[j_block, i] > 0 else -rows.c[j_block]
        return np.clip(z, problem.lbx, problem.ubx)
