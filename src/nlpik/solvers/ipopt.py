"""IPOPT (interior point, through CasADi ``nlpsol``), with the exact Hessian of the Lagrangian
(``ipopt``) or a limited-memory quasi-Newton approximation (``ipopt-lbfgs``).

History comes from an iteration callback (iterate and objective) and from IPOPT's own
per-iteration statistics (primal and dual infeasibility, barrier parameter μ).

Warm starts: IPOPT's barrier starts at μ = 0.1 and walks the iterate away from a good ``q0``
(from a solution it still takes 13–27 iterations on chain-7 and the humanoid).  The setting
``warm_start=True`` starts the barrier at ``mu_init = 1e-8`` instead, which converges from a
solution in 2–3 iterations; an ``options["mu_init"]`` given explicitly wins.
"""

from __future__ import annotations

from typing import Any, ClassVar

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import function_options
from nlpik.problem.problem import Problem
from nlpik.solvers.base import Solver, register, scaled_tol
from nlpik.solvers.casadi_callback import IterationCallback
from nlpik.solvers.eval_timing import casadi_stats
from nlpik.solvers.result import RawResult, Recorder, Status

_STATUS = {
    "Solve_Succeeded": Status.SUCCESS,
    "Solved_To_Acceptable_Level": Status.SUCCESS,
    "Maximum_Iterations_Exceeded": Status.MAX_ITER,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Invalid_Number_Detected": Status.ERROR,
    "Error_In_Step_Computation": Status.ERROR,
    "Internal_Error": Status.ERROR,
    "Insufficient_Memory": Status.ERROR,
    "NonIpopt_Exception_Thrown": Status.ERROR,
}


class _Ipopt(Solver):
    family = "nlp"
    stops = (
        "its own convergence test at tol (tightened for goals asked more precisely than 1e-3: "
        "nlpik.solvers.base.scaled_tol), max_iter, time_limit; success is judged apart"
    )
    hessian = "exact"
    settings: ClassVar[dict[str, Any]] = {
        "warm_start": False,  # q0 is near a solution: start the barrier at mu_init = 1e-8
        "options": {},  # passed through as ipopt.<key>
    }
    setting_help: ClassVar[dict[str, str]] = {
        "warm_start": (
            "q0 is near a solution: start the barrier at mu_init = 1e-8 instead of IPOPT's 0.1"
        ),
        "options": 'IPOPT options passed through as ipopt.<key> (e.g. {mu_strategy = "adaptive"})',
    }

    def prepare_key(self, st):
        return (
            st["max_iter"],
            st["time_limit"],
            st["tol"],
            st["history"],
            st["warm_start"],
            st["options"],
        )

    def nlpsol_options(self, st: dict, problem: Problem | None = None) -> dict:
        """The ``casadi.nlpsol`` options for settings ``st`` (no iteration callback, no JIT);
        with ``problem``, ``tol`` tightened for goals asked for more precisely than 1e-3
        (:func:`~nlpik.solvers.base.scaled_tol`)."""
        tol = float(st["tol"]) if problem is None else scaled_tol(problem, st["tol"])
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": int(st["max_iter"]),
            "ipopt.tol": tol,
            "ipopt.hessian_approximation": "exact" if self.hessian == "exact" else "limited-memory",
        }
        if st["time_limit"] is not None:
            opts["ipopt.max_wall_time"] = float(st["time_limit"])
        if st["warm_start"]:
            opts["ipopt.mu_init"] = 1e-8
        for k, v in dict(st["options"]).items():
            opts[k if "." in k else f"ipopt.{k}"] = v
        return opts

    def prepare(self, problem: Problem, st: dict):
        """The nlpsol of ``problem`` with these settings, and its iteration callback."""
        opts = self.nlpsol_options(st, problem)
        cb = None
        if st["history"]:
            cb = IterationCallback(
                f"cb_{id(problem)}", problem.dof, problem.n_g, problem.p.shape[0]
            )
            opts["iteration_callback"] = cb
        opts.update(function_options(problem.jit))
        solver = ca.nlpsol("ik_" + self.name.replace("-", "_"), "ipopt", problem.nlp(), opts)
        return solver, cb

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        solver, cb = prepared
        if cb is not None:
            cb.recorder = recorder
        try:
            sol = solver(
                x0=q0, p=p, lbx=problem.lbx, ubx=problem.ubx, lbg=problem.lbg, ubg=problem.ubg
            )
        finally:
            if cb is not None:
                cb.recorder = None
        stats = solver.stats()
        raw = stats.get("return_status", "unknown")
        its = stats.get("iterations", {})
        n = len(recorder.fs)
        for key in ("inf_pr", "inf_du", "mu"):
            series = list(its.get(key, []))[:n]
            recorder.extra[key] = series + [np.nan] * (n - len(series))
        return RawResult(
            q=np.asarray(sol["x"]).ravel(),
            status=_STATUS.get(raw, Status.LOCAL_MINIMUM),
            raw_status=raw,
            iterations=int(stats.get("iter_count", 0)),
            n_f=int(stats.get("n_call_nlp_f", 0)),
            n_grad=int(stats.get("n_call_nlp_grad_f", 0)),
            message=raw,
            eval_stats=casadi_stats(stats),
            objective=float(sol["f"]),  # IPOPT's f at the x it returns
        )


@register
class IpoptSolver(_Ipopt):
    """IPOPT with the exact Hessian of the Lagrangian (CasADi AD)."""

    name = "ipopt"
    description = "IPOPT interior point, exact Hessian (CasADi nlpsol)"


@register
class IpoptLbfgsSolver(_Ipopt):
    """IPOPT with a limited-memory (L-BFGS) Hessian approximation: no second derivatives."""

    name = "ipopt-lbfgs"
    description = "IPOPT interior point, limited-memory quasi-Newton Hessian"
    hessian = "limited-memory"
