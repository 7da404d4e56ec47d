"""NLopt's local, derivative-free, augmented-Lagrangian and multi-start algorithms.

The objective and its gradient come from the problem's compiled CasADi functions through the
allocation-free buffered path (``problem.fast("grad_fn")``; ``fast("f_fn")`` when no gradient is
asked for); constraint rows through ``fast("jac_g_fn")`` / ``fast("g_fn")``.

Constraints.  Hard goals and linear rows (lbg ≤ g ≤ ubg) become NLopt vector constraints: rows
with lbg = ubg are equalities g − lbg = 0, the others inequalities g − ubg ≤ 0 and lbg − g ≤ 0
(each finite side), all with tolerance ``constraint_tol``.  SLSQP, COBYLA and AUGLAG take both
kinds (``Takes(rows="all")``).  MMA and CCSAQ take inequalities only
(``Takes(rows="inequality")``): hard region goals (half-space,
box), inequality linear rows, hard goals with a ``hard_tolerance`` (a two-sided row; a narrow one
behaves like an equality and converges slowly).  Given as a slab of width 2·ctol, equality rows
left them stuck (0/6 on chain-7 with two equal-coordinate rows, 0.2–0.5 s), so they refuse
equality rows.  The other algorithms refuse any constraint row.  The refusals come from those
class attributes, checked by :func:`~nlpik.solvers.solve` before ``prepare``: an ``ERROR`` result
whose message names the rows and the back ends that take the problem (``strict=True`` raises
the :class:`~nlpik.errors.SolverError`).

Bounds.  Joint limits are NLopt's bounds; unlimited joints are passed as ±inf (NLopt's
HUGE_VAL), except for the global ``nlopt-mlsl``, which samples the box and needs it finite: it
uses ±π for an unlimited joint (right for revolute joints; give finite limits to an unlimited
prismatic joint).  A start outside the limits is clipped into them (NLopt refuses it otherwise).

Iterations.  NLopt has no iteration callback.  Here an *iteration* is an objective evaluation
that improves on the best point so far — a lower f, or with constraints a lower f among points
within ``constraint_tol`` of feasible, or before the first such point a lower violation — so
the history is the best-so-far curve.  For the gradient methods that is about one per accepted
line-search or outer step; for the derivative-free ones one per improving trial point; for
MLSL one per improvement of the global best.  ``iterations`` counts them after the first
evaluation (the start), ``n_f`` counts every evaluation and ``n_grad`` those that asked for the
gradient.

Stopping.  ``max_iter`` caps those iterations: the objective callback stops NLopt
(``force_stop``) at the ``max_iter``-th improvement, reported as ``MAX_ITER``.  NLopt's own
``maxeval`` caps the evaluations besides (None: ``max_iter`` × ``evals_per_iter``, which is 5
for the gradient methods — MMA's and CCSAQ's inner iterations and TNEWTON's inner CG steps take
several evaluations per improvement; measured on the humanoid, MMA needs about 350 evaluations
and CCSAQ about 590 where L-BFGS needs 84 —, dof + 1 for the derivative-free ones, one simplex's
or model's worth of trial points, and 10 × (dof + 1) for MLSL, whose local searches each take
many evaluations).  ``time_limit`` → NLopt's ``maxtime``; ``tol`` → ``ftol_abs`` (f is a sum of
squares, so 1e-10 means a residual change of about 1e-5) unless ``ftol_abs`` is given;
``xtol_rel`` (1e-8) and the optional ``ftol_rel``, ``xtol_abs``, ``stopval`` as NLopt defines
them.  MLSL stops only at maxeval, maxtime or stopval, so its ``stopval`` defaults to 1e-12.

Measured (chain-7 with a 9D pose goal from rest, 10 seeds; the 50-DoF humanoid with pose goals
on both hands, positions on both feet and an eye aim, 6 seeds, from mid-range and from rest;
medians, 2 shared cores): L-BFGS chain 9/10 in 0.7 ms, humanoid 6/6 from mid in 5.5 ms (78
iterations), 2/6 from rest; AUGLAG without constraints behaves as its L-BFGS; TNEWTON 8/10,
6/6 in 7.4 ms, 2/6; VAR2 9/10, 6/6 in 10 ms, 1/6; SLSQP 7/10 in 1.9 ms, 6/6 in 61 ms, 3/6.
MMA and CCSAQ improve f by many small steps: with 5000 evaluations MMA solved chain 9/10
(22 ms) and the humanoid 6/6 from mid (28 ms, ~350 evaluations), CCSAQ 3/10 and 4/6; at the
default ``max_iter`` of 200 they stop early (MMA 3/10 and 5/6), so give them 1000–3000.  On
the chain (6 seeds, from rest) BOBYQA solved 4–5/6 in ~320 evaluations (10 ms), COBYLA 0/6 at
the default budget and 4/6 with 20000 evaluations, Sbplx 0/6 and 3/6; MLSL 5–6/6 in 2 ms
(its first local L-BFGS search usually reaches ``stopval``).  As for the SQPs, the humanoid's
rest pose (straight knees on their limit) stalls the bound-projecting methods.

Result codes: SUCCESS, STOPVAL_REACHED, FTOL_REACHED and XTOL_REACHED → ``SUCCESS`` (the back
end says it converged; :func:`solve` still judges by FK); MAXEVAL_REACHED → ``MAX_ITER``;
MAXTIME_REACHED → ``TIME_LIMIT``; ROUNDOFF_LIMITED → ``LOCAL_MINIMUM`` (stalled); FAILURE →
``ERROR`` with NLopt's message; FORCED_STOP other than the iteration cap → ``ERROR`` (an
exception in a callback is re-raised and :func:`solve` reports it).  After an exception the
best point seen is returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError, choices
from nlpik.problem.problem import Problem
from nlpik.solvers.base import Solver, Takes, register, scaled_tol
from nlpik.solvers.result import RawResult, Recorder, Status

try:
    import nlopt
except ImportError:  # pragma: no cover - nlopt is a dependency, but keep the registry importable
    nlopt = None

#: Local optimisers AUGLAG and MLSL may use (NLopt names without the prefix module).
LOCAL_ALGORITHMS = (
    "LD_LBFGS",
    "LD_SLSQP",
    "LD_MMA",
    "LD_CCSAQ",
    "LD_TNEWTON_PRECOND_RESTART",
    "LD_VAR2",
    "LN_BOBYQA",
    "LN_COBYLA",
    "LN_SBPLX",
    "LN_NELDERMEAD",
)
_CONVERGED = ("SUCCESS", "STOPVAL_REACHED", "FTOL_REACHED", "XTOL_REACHED")


def _code_name(code: int) -> str:
    for name in (
        "SUCCESS",
        "STOPVAL_REACHED",
        "FTOL_REACHED",
        "XTOL_REACHED",
        "MAXEVAL_REACHED",
        "MAXTIME_REACHED",
        "FAILURE",
        "INVALID_ARGS",
        "OUT_OF_MEMORY",
        "ROUNDOFF_LIMITED",
        "FORCED_STOP",
    ):
        if getattr(nlopt, name) == code:
            return name
    return f"code {code}"


def _status(name: str) -> Status:
    if name in _CONVERGED:
        return Status.SUCCESS
    return {
        "MAXEVAL_REACHED": Status.MAX_ITER,
        "MAX_ITER (forced stop)": Status.MAX_ITER,
        "MAXTIME_REACHED": Status.TIME_LIMIT,
        "ROUNDOFF_LIMITED": Status.LOCAL_MINIMUM,
    }.get(name, Status.ERROR)


@dataclass
class _Plan:
    """What ``prepare`` decides once per problem: rows and buffered functions."""

    eq_rows: np.ndarray  # indices into g of equality rows
    ub_rows: np.ndarray  # rows with g − ubg ≤ 0
    lb_rows: np.ndarray  # rows with lbg − g ≤ 0
    lower: np.ndarray
    upper: np.ndarray


class _Tracker:
    """Objective and constraint callbacks over the buffered CasADi functions; keeps the best
    point."""

    def __init__(
        self,
        problem: Problem,
        plan: _Plan,
        p: np.ndarray,
        recorder: Recorder,
        ctol: float,
        max_iter: int,
    ) -> None:
        self.f_fn, self.grad_fn = problem.fast("f_fn"), problem.fast("grad_fn")
        self.f_fn.inputs[1][:] = p
        self.grad_fn.inputs[1][:] = p
        self.constrained = problem.n_g > 0
        if self.constrained:
            self.g_fn, self.jac_fn = problem.fast("g_fn"), problem.fast("jac_g_fn")
            self.g_fn.inputs[1][:] = p
            self.jac_fn.inputs[1][:] = p
            self.lbg, self.ubg = problem.lbg, problem.ubg
        self.plan, self.recorder, self.ctol = plan, recorder, ctol
        self.max_iter = max_iter
        self.opt = None  # set once the NLopt object exists, to stop it at max_iter
        self.capped = False
        self.n_f = self.n_grad = self.improvements = 0
        self.best_x: np.ndarray | None = None
        self.best_f = math.inf
        self.best_viol = math.inf

    # ---- objective -------------------------------------------------------------------------
    def objective(self, x: np.ndarray, grad: np.ndarray) -> float:
        self.n_f += 1
        if grad.size:
            self.n_grad += 1
            bf = self.grad_fn
            bf.inputs[0][:] = x
            bf.eval()
            grad[:] = bf.nz_out[1]
        else:
            bf = self.f_fn
            bf.inputs[0][:] = x
            bf.eval()
        f = float(bf.nz_out[0][0])
        self._consider(x, f)
        return f

    def _violation(self, x: np.ndarray) -> float:
        bf = self.g_fn
        bf.inputs[0][:] = x
        bf.eval()
        g = bf.nz_out[0]
        return float(max(0.0, np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0)))

    def _consider(self, x: np.ndarray, f: float) -> None:
        if self.capped:  # NLopt notices force_stop a little later: the iterate at the cap stands
            return
        if self.constrained:
            viol = self._violation(x)
            if viol <= self.ctol:
                better = self.best_viol > self.ctol or f < self.best_f
            else:
                better = viol < self.best_viol
        else:
            viol, better = 0.0, f < self.best_f
        if better and math.isfinite(f):
            self.best_x, self.best_f, self.best_viol = x.copy(), f, viol
            self.improvements += 1
            self.recorder.record(x, f)
            if self.improvements > self.max_iter and self.opt is not None:
                self.capped = True
                self.opt.force_stop()

    # ---- constraints (NLopt's mconstraint signature: result, x, grad) -----------------------
    def _g(self, x: np.ndarray, want_jac: bool):
        bf = self.jac_fn if want_jac else self.g_fn
        bf.inputs[0][:] = x
        bf.eval()
        if want_jac:
            return bf.nz_out[0], bf.nz_out[1].reshape(self.lbg.size, x.size, order="F")
        return bf.nz_out[0], None

    def equalities(self, result: np.ndarray, x: np.ndarray, grad: np.ndarray) -> None:
        rows = self.plan.eq_rows
        g, J = self._g(x, grad.size > 0)
        result[:] = g[rows] - self.lbg[rows]
        if grad.size:
            grad[:] = J[rows]

    def inequalities(self, result: np.ndarray, x: np.ndarray, grad: np.ndarray) -> None:
        ub, lb = self.plan.ub_rows, self.plan.lb_rows
        g, J = self._g(x, grad.size > 0)
        result[:] = np.concatenate([g[ub] - self.ubg[ub], self.lbg[lb] - g[lb]])
        if grad.size:
            grad[:] = np.vstack([J[ub], -J[lb]])


class _NLopt(Solver):
    stops = (
        "ftol_abs (tol) and xtol_rel (tightened for goals asked more precisely than 1e-3: "
        "nlpik.solvers.base.scaled_tol), max_iter, time_limit; success is judged apart"
    )
    """One NLopt algorithm; subclasses set ``algorithm`` (an NLopt name) and ``kind``."""

    family = "nlopt"
    algorithm: ClassVar[str] = ""
    kind: ClassVar[str] = "gradient"  # "gradient" | "derivative-free" | "global"
    settings: ClassVar[dict[str, Any]] = {
        "maxeval": None,  # objective evaluations; None: max_iter × evals_per_iter
        # None: 5 (gradient), dof + 1 (derivative-free), 10 (dof + 1) (MLSL)
        "evals_per_iter": None,
        "ftol_abs": None,  # None: tol
        "ftol_rel": None,
        "xtol_rel": 1e-8,
        "xtol_abs": None,
        "stopval": None,
        "initial_step": None,  # derivative-free: first step [rad or m], None for NLopt's choice
        "constraint_tol": 1e-8,  # NLopt's tolerance on each constraint row
    }
    setting_help: ClassVar[dict[str, str]] = {
        "maxeval": (
            "objective evaluations allowed; null: max_iter × evals_per_iter (NLopt counts "
            "evaluations, not iterations)"
        ),
        "evals_per_iter": (
            "evaluations counted as one iteration; null: 5 (gradient), dof + 1 (derivative-free), "
            "10 (dof + 1) (MLSL)"
        ),
        "ftol_abs": "stop when f changes by less than this; null: tol",
        "ftol_rel": "stop when f changes by less than this fraction of |f|; null for none",
        "xtol_rel": "stop when every coordinate changes by less than this fraction of its value",
        "xtol_abs": (
            "stop when every coordinate changes by less than this [rad or m]; null for none"
        ),
        "stopval": "stop as soon as f is below this; null for none",
        "initial_step": "derivative-free: the first step [rad or m]; null for NLopt's choice",
        "constraint_tol": "NLopt's tolerance on each constraint row",
    }

    @classmethod
    def available(cls) -> tuple[bool, str]:
        if nlopt is None:
            return False, "the nlopt package is not installed (pip install nlopt)"
        return True, ""

    def prepare(self, problem: Problem, st: dict) -> _Plan:
        self._check_local(st)
        lower, upper = problem.lbx.copy(), problem.ubx.copy()
        if self.kind == "global":
            lower[~np.isfinite(lower)] = -math.pi
            upper[~np.isfinite(upper)] = math.pi
        lbg, ubg = problem.lbg, problem.ubg
        eq = np.isfinite(lbg) & (lbg == ubg)
        eq_rows = np.flatnonzero(eq)
        ub_rows = np.flatnonzero(~eq & np.isfinite(ubg))
        lb_rows = np.flatnonzero(~eq & np.isfinite(lbg))
        return _Plan(eq_rows, ub_rows, lb_rows, lower, upper)

    def _check_local(self, st: dict) -> None:
        pass

    def _maxeval(self, problem: Problem, st: dict) -> int:
        if st["maxeval"] is not None:
            return int(st["maxeval"])
        per = st["evals_per_iter"]
        if per is None:
            kind = (
                "derivative-free"
                if self.kind == "gradient" and self._derivative_free(st)
                else self.kind
            )
            per = {
                "gradient": 5,
                "derivative-free": problem.dof + 1,
                "global": 10 * (problem.dof + 1),
            }[kind]
        return max(1, int(st["max_iter"]) * int(per))

    def _derivative_free(self, st: dict) -> bool:
        return self.kind == "derivative-free"

    def _stopping(self, opt, problem: Problem, st: dict, top: bool, derivative_free: bool) -> None:
        # f is a sum of squares: tol scales as the square of the goals' precision
        ftol = scaled_tol(problem, st["tol"], 2) if st["ftol_abs"] is None else st["ftol_abs"]
        opt.set_ftol_abs(float(ftol))
        if st["xtol_rel"] is not None:
            opt.set_xtol_rel(scaled_tol(problem, st["xtol_rel"]))
        if st["ftol_rel"] is not None:
            opt.set_ftol_rel(float(st["ftol_rel"]))
        if st["xtol_abs"] is not None:
            opt.set_xtol_abs(float(st["xtol_abs"]))
        if top:
            opt.set_maxeval(self._maxeval(problem, st))
            if st["stopval"] is not None:
                opt.set_stopval(float(st["stopval"]))
            if st["time_limit"] is not None:
                opt.set_maxtime(float(st["time_limit"]))
        if st["initial_step"] is not None and derivative_free:
            opt.set_initial_step(float(st["initial_step"]))

    def _make(self, problem: Problem, plan: _Plan, tracker: _Tracker, st: dict):
        opt = nlopt.opt(getattr(nlopt, self.algorithm), problem.dof)
        opt.set_lower_bounds(plan.lower)
        opt.set_upper_bounds(plan.upper)
        opt.set_min_objective(tracker.objective)
        ctol = float(st["constraint_tol"])
        if plan.eq_rows.size:
            opt.add_equality_mconstraint(tracker.equalities, np.full(plan.eq_rows.size, ctol))
        n_ineq = plan.ub_rows.size + plan.lb_rows.size
        if n_ineq:
            opt.add_inequality_mconstraint(tracker.inequalities, np.full(n_ineq, ctol))
        self._stopping(opt, problem, st, top=True, derivative_free=self._derivative_free(st))
        return opt

    def run(self, problem, plan: _Plan, q0, p, st, recorder: Recorder) -> RawResult:
        tracker = _Tracker(
            problem,
            plan,
            p,
            recorder,
            ctol=max(float(st["constraint_tol"]), 1e-9),
            max_iter=int(st["max_iter"]),
        )
        opt = self._make(problem, plan, tracker, st)
        tracker.opt = opt
        x0 = np.clip(np.asarray(q0, dtype=float), plan.lower, plan.upper)
        message = ""
        try:
            x = opt.optimize(x0)
            raw = _code_name(opt.last_optimize_result())
        except nlopt.RoundoffLimited:
            x, raw = None, "ROUNDOFF_LIMITED"
        except nlopt.ForcedStop:
            x, raw = None, "MAX_ITER (forced stop)" if tracker.capped else "FORCED_STOP"
        except ValueError as exc:  # NLOPT_INVALID_ARGS
            raise SolverError(f"{self.name}: NLopt refused its arguments: {exc}") from exc
        except RuntimeError as exc:  # NLOPT_FAILURE (generic)
            x, raw, message = None, "FAILURE", str(exc)
        if x is None or not np.all(np.isfinite(x)):
            x = tracker.best_x if tracker.best_x is not None else x0
        return RawResult(
            q=np.asarray(x, dtype=float).copy(),
            status=_status(raw),
            raw_status=raw,
            iterations=max(0, tracker.improvements - 1),
            n_f=tracker.n_f,
            n_grad=tracker.n_grad,
            message=f"{raw}: {message}" if message else raw,
        )


class _WithLocal(_NLopt):
    """AUGLAG and MLSL: an outer algorithm around a local optimiser (setting ``local``)."""

    setting_help: ClassVar[dict[str, str]] = {
        "local": f"the local optimiser, one of {', '.join(LOCAL_ALGORITHMS)}",
        "local_maxeval": "evaluations allowed per local optimisation; null for no cap of its own",
    }
    setting_choices: ClassVar[dict[str, tuple]] = {"local": LOCAL_ALGORITHMS}

    def prepare_key(self, st):
        return (st["local"],)  # prepare validates it

    def _derivative_free(self, st: dict) -> bool:
        return self.kind == "derivative-free" or st["local"].startswith("LN_")

    def _check_local(self, st: dict) -> None:
        if st["local"] not in LOCAL_ALGORITHMS:
            raise SolverError(
                f"solver {self.name!r}: unknown local optimiser {st['local']!r}; "
                f"valid: {choices(LOCAL_ALGORITHMS)}"
            )

    def _make(self, problem, plan, tracker, st):
        opt = super()._make(problem, plan, tracker, st)
        local = nlopt.opt(getattr(nlopt, st["local"]), problem.dof)
        self._stopping(local, problem, st, top=False, derivative_free=st["local"].startswith("LN_"))
        if st["local_maxeval"] is not None:
            local.set_maxeval(int(st["local_maxeval"]))
        opt.set_local_optimizer(local)
        return opt


def _define(
    name: str,
    algorithm: str,
    description: str,
    kind: str = "gradient",
    constraints: str | None = None,
    base: type = _NLopt,
    extra: dict | None = None,
) -> type:
    """Register one algorithm; ``constraints`` is the kinds of rows it takes: "both", "inequality"
    or None."""
    cls = type(
        "NLopt" + "".join(w.capitalize() for w in name.split("-")[1:]) + "Solver",
        (base,),
        {
            "name": name,
            "algorithm": algorithm,
            "description": description,
            "kind": kind,
            "takes": Takes(
                rows={"both": "all", "inequality": "inequality", None: "none"}[constraints]
            ),
            "settings": {**_NLopt.settings, **(extra or {})},
            "__doc__": description,
            "__module__": __name__,
        },
    )
    return register(cls)


NLoptSlsqpSolver = _define(
    "nlopt-slsqp",
    "LD_SLSQP",
    "NLopt SLSQP: sequential least-squares QP, BFGS Hessian, equality and inequality constraints",
    constraints="both",
)
NLoptMmaSolver = _define(
    "nlopt-mma",
    "LD_MMA",
    "NLopt MMA: method of moving asymptotes (Svanberg), inequality constraints only",
    constraints="inequality",
)
NLoptCcsaqSolver = _define(
    "nlopt-ccsaq",
    "LD_CCSAQ",
    "NLopt CCSAQ: conservative convex separable quadratic "
    "approximations, inequality constraints only",
    constraints="inequality",
)
NLoptLbfgsSolver = _define("nlopt-lbfgs", "LD_LBFGS", "NLopt L-BFGS (bounds only)")
NLoptTnewtonSolver = _define(
    "nlopt-tnewton",
    "LD_TNEWTON_PRECOND_RESTART",
    "NLopt preconditioned truncated Newton with restarts (bounds only)",
)
NLoptVar2Solver = _define(
    "nlopt-var2", "LD_VAR2", "NLopt shifted limited-memory variable metric, rank 2 (bounds only)"
)
NLoptBobyqaSolver = _define(
    "nlopt-bobyqa",
    "LN_BOBYQA",
    "NLopt BOBYQA: derivative-free quadratic models (bounds only)",
    kind="derivative-free",
)
NLoptCobylaSolver = _define(
    "nlopt-cobyla",
    "LN_COBYLA",
    "NLopt COBYLA: derivative-free linear approximations, equality and inequality constraints",
    kind="derivative-free",
    constraints="both",
)
NLoptSbplxSolver = _define(
    "nlopt-sbplx",
    "LN_SBPLX",
    "NLopt Sbplx: derivative-free Nelder-Mead on subspaces (bounds only)",
    kind="derivative-free",
)
NLoptAuglagSolver = _define(
    "nlopt-auglag",
    "AUGLAG",
    "NLopt augmented Lagrangian around a local optimiser "
    "(default L-BFGS): hard goals and linear constraints for any local method",
    constraints="both",
    base=_WithLocal,
    extra={"local": "LD_LBFGS", "local_maxeval": None},
)
NLoptMlslSolver = _define(
    "nlopt-mlsl",
    "G_MLSL_LDS",
    "NLopt MLSL multi-start with low-discrepancy starts and "
    "a local optimiser (default L-BFGS), bounds only (±π for unlimited joints); for small "
    "figures, with a time limit",
    kind="global",
    base=_WithLocal,
    extra={"local": "LD_LBFGS", "local_maxeval": None, "stopval": 1e-12},
)
