"""Sequential quadratic programming through CasADi's ``nlpsol`` plugins, and fatrop.

Registered back ends (measured on chain-7 with a 9D pose goal from rest, 10 seeds, and on the
50-DoF humanoid with pose goals on both hands, positions on both feet and an eye aim, 6 seeds;
casadi 3.8.2, qrqp, 2 shared cores; "rest" starts at the figure's rest pose, "mid" at the middle
of every joint's range; times are medians of the solve alone, IPOPT for reference: chain 8/10,
14 ms, 32 iterations; humanoid 6/6 from rest and mid, 19–21 ms, 17–21 iterations):

``sqp-gauss-newton``
    ``sqpmethod`` (line search on an l1 merit) with a Levenberg–Marquardt style Gauss–Newton
    Hessian ``H = 2 JᵀJ + (damping_min + damping·f) I`` of the soft residuals r (f = |r|², so the
    damping vanishes at an exact solution and the local rate is quadratic), plus the exact
    curvature of the hard-goal rows.  Chain 10/10 (1.3 ms, 9 iterations); humanoid 6/6 from mid
    (7.6 ms, 6.5 iterations), 3/6 from rest (15 ms).  Without the f-proportional term (a fixed
    damping of 1e-4 or 1e-2) it solved chain 5–8/10 and the humanoid 2/6 from rest.
``sqp-trust-region``
    ``feasiblesqpmethod`` (trust region, feasible iterates) with the exact Lagrangian Hessian,
    eigenvalues clipped.  Chain 10/10 (4.7 ms, 22 iterations); humanoid 6/6 from mid (0.18 s,
    34 iterations), 3/6 from rest (0.23 s).  ``hessian="gauss-newton"`` gave 9/10 and 6/6 from
    mid at 14–36 ms.  Its iterates stay feasible, so it needs a feasible start (else
    ``No_Feasible_Initialization``): a start off the linear rows is projected onto them first;
    hard goals are refused.
``sqpmethod``
    ``sqpmethod`` with the exact Lagrangian Hessian, eigenvalues reflected (|λ|).  The weakest
    here: chain 5/10 (3 ms, 16 iterations); humanoid 4/6 from mid, 2/6 from rest (64–71 ms,
    13–15 iterations; casadi's eigen-decomposition dominates).  Clipping (chain 0/10: huge steps
    along the clipped directions end on the limits) and ``regularize`` (Gershgorin shift: 200
    iterations without converging) are worse.
``sqp-lbfgs``
    ``sqpmethod`` with a limited-memory BFGS Hessian.  Chain 6/10 (3 ms, 54 iterations);
    humanoid 6/6 from mid, 3/6 from rest (42–62 ms, 57–80 iterations).
``fatrop``
    fatrop's interior point method on the NLP as one stage (``structure_detection="none"``).
    Chain 7/10 (1.1 ms, 18 iterations); humanoid 6/6 from rest and from mid (11 ms, 18–21
    iterations).  casadi's fatrop interface calls no iteration callback and has no wall-clock
    option: the history holds the start and the end point only, and ``time_limit`` is not
    enforced during the solve (:func:`~nlpik.solvers.solve` still reports ``TIME_LIMIT`` when a
    failed solve ran over it).  ``warm_start=True`` starts the barrier at μ = 1e-8.

The humanoid's rest pose has straight knees at their lower limit: an active-set SQP that starts
there (or lands there) sits on a stationary point of the bound-constrained problem (the foot
moves perpendicular to the straight leg, so the gradient along the knee is zero), which is why
the SQP variants solve 3/6 from rest and 6/6 from mid; interior point methods (IPOPT, fatrop)
are pushed off the bound and do not stall there.

Tried and not registered:

- ``blocksqp`` runs with ``linsol="ldl"`` (the default ``ma27`` needs HSL, absent) and
  ``hess_lim_mem=0`` (chain 7/10; humanoid 3/6 rest, 6/6 mid, 56–116 ms; the limited-memory
  default takes 2–6 s), but casadi's interface calls no iteration callback and reports no
  iteration count, and qpOASES prints its licence banner on the C stdout at every solve.
- ``alpaqa``: casadi's interface ignores its options (``max_iter``, ``max_wall_time`` and the
  ``alpaqa`` dict; iteration limits are hard-coded) and writes a report to std::cout at every
  solve, so neither the iteration cap nor the time limit can be honoured.
- ``bonmin`` solves the problem (its NLP solver is IPOPT inside a branch-and-bound shell that
  finds no integer variable): it is ``ipopt`` with MINLP overhead and banners.
- ``sqpmethod`` with ``qpsol="hpipm"`` crashes the process (segmentation fault) on these dense
  QPs; ``hpipm`` is therefore not among the valid ``qpsol`` choices.

Every SQP here installs an iteration callback that records the iterate (when the history is on)
and stops the solve when ``time_limit`` has passed (the callback returns 1; casadi reports
``User_Requested_Stop``, mapped to ``TIME_LIMIT``).  ``tol`` is on the objective's scale: the
SQPs stop when the dual infeasibility is below √tol (the gradient of f = |r|² is of size |r|)
and the primal infeasibility below min(√tol, 1e-8).  The returned joints are clipped into the
limits: a QP solver with a primal tolerance (daqp) can leave the last iterate up to about 1e-4
outside one.
"""

from __future__ import annotations

import contextlib
import io
import time
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import function_options
from nlpik.errors import SolverError, choices
from nlpik.problem.problem import Problem
from nlpik.solvers.base import Solver, Takes, register, scaled_tol
from nlpik.solvers.casadi_callback import IterationCallback
from nlpik.solvers.eval_timing import casadi_stats
from nlpik.solvers.projection import LinearProjection
from nlpik.solvers.result import RawResult, Recorder, Status

#: QP solvers shipped in the casadi wheel that work inside the SQPs here.
QP_SOLVERS = ("qrqp", "osqp", "qpoases", "daqp", "highs", "proxqp")
HESSIANS = ("exact", "gauss-newton", "limited-memory")
CONVEXIFY = ("eigen-clip", "eigen-reflect", "regularize", None)

_QP_QUIET = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {"osqp": {"verbose": False}},
    "qpoases": {"printLevel": "none"},
    "highs": {"highs": {"output_flag": False}},
}

_STATUS = {
    "Solve_Succeeded": Status.SUCCESS,
    "Maximum_Iterations_Exceeded": Status.MAX_ITER,
    "User_Requested_Stop": Status.TIME_LIMIT,  # only the time check stops a solve
    "Search_Direction_Becomes_Too_Small": Status.LOCAL_MINIMUM,
    "Trust_Region_Radius_Becomes_Too_Small": Status.LOCAL_MINIMUM,
    "No_Feasible_Initialization": Status.INFEASIBLE,
}


class _TimedCallback(IterationCallback):
    """The shared iteration callback, which also stops the solve at a deadline."""

    def __init__(self, name: str, nx: int, ng: int, np_: int) -> None:
        self.deadline: float | None = None
        self.timed_out = False
        super().__init__(name, nx, ng, np_)

    def stop(self) -> bool:
        """Past the deadline: stop (and say so in :attr:`timed_out`)."""
        if self.deadline is not None and time.perf_counter() > self.deadline:
            self.timed_out = True
        return self.timed_out


def gauss_newton_hessian(problem: Problem, damping: float, damping_min: float) -> ca.Function:
    """``nlp_hess_l(x, p, lam_f, lam_g)``: lam_f (2 JᵀJ + (damping_min + damping·f) I)
    + Σ lam_g ∇²g.

    J is the Jacobian of the stacked soft residuals (f = |r|²); the constraint curvature is exact
    (zero for the linear rows).  Shape dof × dof, dense.
    """
    x, p = problem.x, problem.p
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", problem.n_g)
    J = ca.jacobian(problem.residual, x)
    H = lam_f * (
        2 * ca.mtimes(J.T, J) + (damping_min + damping * problem.f) * ca.SX.eye(problem.dof)
    )
    if problem.n_g:
        H = H + ca.hessian(ca.dot(lam_g, problem.g), x)[0]
    opts = function_options(problem.jit)
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [ca.densify(H)],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
        opts,
    )


def _check_choice(name: str, key: str, value, valid) -> None:
    if value not in valid:
        raise SolverError(f"solver {name!r}: unknown {key} {value!r}; valid: {choices(valid)}")


class _CasadiSqp(Solver):
    stops = (
        "its own convergence test at tol (tightened for goals asked more precisely than 1e-3: "
        "nlpik.solvers.base.scaled_tol), max_iter, time_limit; success is judged apart"
    )
    """sqpmethod / feasiblesqpmethod with a chosen Hessian, convexification and QP solver."""

    family = "nlp"
    plugin = "sqpmethod"
    #: Defaults; each registered subclass sets its own.
    settings: ClassVar[dict[str, Any]] = {
        "hessian": "exact",  # "exact" | "gauss-newton" | "limited-memory"
        "convexify": "eigen-reflect",  # casadi convexify_strategy, None for none
        "convexify_margin": 1e-7,  # smallest eigenvalue after convexification
        "damping": 0.1,  # Gauss–Newton: the f-proportional Levenberg–Marquardt term
        "damping_min": 1e-6,  # Gauss–Newton: constant floor of the damping
        "qpsol": "qrqp",  # QP solver, one of QP_SOLVERS
        "options": {},  # passed to nlpsol as they are (plugin options, e.g. {"max_iter_ls": 5})
    }
    setting_help: ClassVar[dict[str, str]] = {
        "hessian": (
            'Hessian of the QPs: "exact" (Lagrangian), "gauss-newton" (damped 2JᵀJ) or '
            '"limited-memory" (BFGS)'
        ),
        "convexify": (
            "how an indefinite exact Hessian is made convex (CasADi convexify_strategy): "
            '"eigen-clip", "eigen-reflect", "regularize" or null'
        ),
        "convexify_margin": "smallest eigenvalue after convexification",
        "damping": "Gauss–Newton: the Levenberg–Marquardt term proportional to f [-]",
        "damping_min": "Gauss–Newton: the constant floor of the damping",
        "qpsol": 'QP solver: "qrqp", "osqp", "qpoases", "daqp", "highs" or "proxqp"',
        "options": (
            "options passed to CasADi's nlpsol as they are (plugin options, e.g. {max_iter_ls = 5})"
        ),
    }
    setting_choices: ClassVar[dict[str, tuple]] = {
        "hessian": HESSIANS,
        "convexify": CONVEXIFY,
        "qpsol": QP_SOLVERS,
    }
    #: Whether the plugin prints to (Python's) stdout regardless of its print options.
    chatty = False

    def prepare_key(self, st):
        return tuple(
            st[k]
            for k in (
                "max_iter",
                "tol",
                "hessian",
                "convexify",
                "convexify_margin",
                "damping",
                "damping_min",
                "qpsol",
                "options",
            )
        )

    def prepare(self, problem: Problem, st: dict):
        _check_choice(self.name, "hessian", st["hessian"], HESSIANS)
        _check_choice(self.name, "convexify", st["convexify"], CONVEXIFY)
        _check_choice(self.name, "qpsol", st["qpsol"], QP_SOLVERS)
        tol = scaled_tol(problem, st["tol"], 2)  # tol_du is its square root: scales as the errors
        opts = {
            "print_time": False,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "max_iter": int(st["max_iter"]),
            "tol_du": float(np.sqrt(tol)),
            "tol_pr": float(min(np.sqrt(tol), 1e-8)),
            "qpsol": st["qpsol"],
            "qpsol_options": {**_QP_QUIET.get(st["qpsol"], {}), "error_on_fail": False},
        }
        hessian, convexify = st["hessian"], st["convexify"]
        if hessian == "limited-memory":
            opts["hessian_approximation"] = "limited-memory"
            convexify = None
        elif hessian == "gauss-newton":
            opts["hess_lag"] = gauss_newton_hessian(
                problem, float(st["damping"]), float(st["damping_min"])
            )
            if problem.hard_goals and convexify is None:
                convexify = "eigen-clip"  # the hard goals' curvature can make H indefinite
        if convexify is not None:
            opts["convexify_strategy"] = convexify
            opts["convexify_margin"] = float(st["convexify_margin"])
            # casadi's eigen-decomposition counts QR sweeps over the whole matrix: the default (50)
            # fails silently beyond about 10 variables, leaving no return status.
            opts["max_iter_eig"] = 100000
        opts.update(function_options(problem.jit))
        cb = _TimedCallback(
            f"cb_{self.name.replace('-', '_')}_{id(problem)}",
            problem.dof,
            problem.n_g,
            problem.p.shape[0],
        )
        opts["iteration_callback"] = cb
        opts.update(dict(st["options"]))
        with self._quiet():
            solver = ca.nlpsol(
                "ik_" + self.name.replace("-", "_"), self.plugin, problem.nlp(), opts
            )
        return solver, cb

    def _quiet(self):
        return (
            contextlib.redirect_stdout(io.StringIO()) if self.chatty else contextlib.nullcontext()
        )

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        solver, cb = prepared
        cb.recorder = recorder
        cb.timed_out = False
        cb.deadline = None if st["time_limit"] is None else recorder.t0 + float(st["time_limit"])
        try:
            with self._quiet():
                sol = solver(
                    x0=q0, p=p, lbx=problem.lbx, ubx=problem.ubx, lbg=problem.lbg, ubg=problem.ubg
                )
        finally:
            cb.recorder = None
            cb.deadline = None
        try:
            stats = solver.stats()
        except RuntimeError as exc:  # casadi leaves no return status when convexification fails
            raise SolverError(
                f"{self.plugin} stopped without a status (convexification or QP failure): {exc}"
            ) from exc
        raw = str(stats.get("return_status", "unknown"))
        status = Status.TIME_LIMIT if cb.timed_out else _STATUS.get(raw, Status.LOCAL_MINIMUM)
        return RawResult(
            # QP solvers with a primal tolerance leave the iterate just outside a limit (daqp: 8e-5)
            q=np.clip(np.asarray(sol["x"]).ravel(), problem.lbx, problem.ubx),
            status=status,
            raw_status=raw,
            iterations=int(stats.get("iter_count", 0)),
            # sqpmethod evaluates f with g and ∇f with the Jacobian; feasiblesqpmethod separately
            n_f=int(stats.get("n_call_nlp_fg", stats.get("n_call_nlp_f", 0))),
            n_grad=int(stats.get("n_call_nlp_jac_fg", stats.get("n_call_nlp_grad_f", 0))),
            message=raw,
            eval_stats=casadi_stats(stats),
        )


@register
class SqpMethodSolver(_CasadiSqp):
    """CasADi sqpmethod, exact Lagrangian Hessian with reflected eigenvalues, line search."""

    name = "sqpmethod"
    description = "CasADi sqpmethod, exact Hessian (eigenvalues reflected), line search, qrqp"
    settings: ClassVar[dict[str, Any]] = {**_CasadiSqp.settings}


@register
class SqpGaussNewtonSolver(_CasadiSqp):
    """CasADi sqpmethod with a damped Gauss–Newton Hessian 2JᵀJ + (damping_min + damping·f) I."""

    name = "sqp-gauss-newton"
    description = (
        "CasADi sqpmethod, Levenberg-Marquardt damped Gauss-Newton Hessian, line search, qrqp"
    )
    settings: ClassVar[dict[str, Any]] = {
        **_CasadiSqp.settings,
        "hessian": "gauss-newton",
        "convexify": None,
    }


@register
class SqpLbfgsSolver(_CasadiSqp):
    """CasADi sqpmethod with a limited-memory BFGS Hessian."""

    name = "sqp-lbfgs"
    description = "CasADi sqpmethod, limited-memory BFGS Hessian, line search, qrqp"
    settings: ClassVar[dict[str, Any]] = {
        **_CasadiSqp.settings,
        "hessian": "limited-memory",
        "convexify": None,
    }


@register
class SqpTrustRegionSolver(_CasadiSqp):
    """CasADi feasiblesqpmethod: trust-region SQP, exact Lagrangian Hessian
    with clipped eigenvalues.

    Its iterates stay feasible, so it needs a feasible start: a start that breaks the linear rows
    is first projected onto them (the nearest point in the Euclidean norm within the limits, one
    small QP); hard goals are refused (no start is known to satisfy them).
    """

    name = "sqp-trust-region"
    description = (
        "CasADi feasiblesqpmethod, trust region, exact Hessian (eigenvalues clipped), qrqp"
    )
    plugin = "feasiblesqpmethod"
    settings: ClassVar[dict[str, Any]] = {**_CasadiSqp.settings, "convexify": "eigen-clip"}
    chatty = True  # prints ACCEPTED/REJECTED and trust-region diagnostics at every step
    takes = Takes(rows="linear")  # hard goals: no feasible start is known

    def prepare(self, problem: Problem, st: dict):
        """The SQP solver and callback, and a projection onto the linear rows if there are any."""
        solver, cb = super().prepare(problem, st)
        has_rows = problem.linear is not None and problem.linear.m > 0
        return solver, cb, LinearProjection(problem) if has_rows else None

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Project q0 onto the linear rows if it violates them (a feasible start), then solve."""
        solver, cb, project = prepared
        if project is not None and problem.linear.violation(q0) > 1e-9:
            q0 = project(q0, x0=np.clip(q0, problem.lbx, problem.ubx))
        return super().run(problem, (solver, cb), q0, p, st, recorder)


@register
class FatropSolver(Solver):
    """fatrop's interior point method on the NLP as a single stage (no OCP structure)."""

    name = "fatrop"
    description = "fatrop interior point (CasADi nlpsol, single stage), exact Hessian"
    family = "nlp"
    stops = (
        "its own convergence test at tol (tightened for goals asked more precisely than 1e-3: "
        "nlpik.solvers.base.scaled_tol), max_iter, time_limit; success is judged apart"
    )
    settings: ClassVar[dict[str, Any]] = {
        "warm_start": False,  # start the barrier at mu_init = 1e-8 (for q0 near a solution)
        "options": {},  # passed to fatrop as they are (e.g. {"mu_init": 1e-3})
    }
    setting_help: ClassVar[dict[str, str]] = {
        "warm_start": "start the barrier at mu_init = 1e-8 (for q0 near a solution)",
        "options": "fatrop options passed as they are (e.g. {mu_init = 1e-3})",
    }

    def prepare_key(self, st):
        """The settings the built fatrop solver depends on."""
        return (st["max_iter"], st["tol"], st["warm_start"], st["options"])

    def prepare(self, problem: Problem, st: dict):
        """The fatrop nlpsol over the problem's NLP."""
        tol = scaled_tol(problem, st["tol"])
        fopts = {"print_level": 0, "max_iter": int(st["max_iter"]), "tol": tol}
        if st["warm_start"]:
            fopts["mu_init"] = 1e-8
        fopts.update(dict(st["options"]))
        opts = {"print_time": False, "structure_detection": "none", "fatrop": fopts}
        opts.update(function_options(problem.jit))
        return ca.nlpsol("ik_fatrop", "fatrop", problem.nlp(), opts)

    def run(self, problem, solver, q0, p, st, recorder: Recorder) -> RawResult:
        """Solve from q0 and map fatrop's status to a RawResult."""
        recorder.record(q0, float(problem.fast("f_fn")(q0, p)[0][0, 0]))
        sol = solver(x0=q0, p=p, lbx=problem.lbx, ubx=problem.ubx, lbg=problem.lbg, ubg=problem.ubg)
        stats = solver.stats()
        q = np.asarray(sol["x"]).ravel()
        recorder.record(q, float(sol["f"]))
        flag = stats.get("return_status", -1)
        iters = int(stats.get("iter_count", 0))
        # fatrop's flag 1 is SOLVER_RET_UNKNOWN, not an iteration cap: call it MAX_ITER only when
        # the cap was in fact reached
        status = (
            Status.SUCCESS
            if flag == 0
            else Status.MAX_ITER
            if iters >= int(st["max_iter"])
            else Status.LOCAL_MINIMUM
        )
        raw = f"fatrop return flag {flag} ({stats.get('unified_return_status', '')})"
        return RawResult(
            q=q,
            status=status,
            raw_status=raw,
            iterations=iters,
            n_f=int(stats.get("n_call_nlp_f", 0)),
            n_grad=int(stats.get("n_call_nlp_grad_f", 0)),
            message=raw,
            eval_stats=casadi_stats(stats),
        )
