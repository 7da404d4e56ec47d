"""The IK problem as an inspectable NLP (Zhao & Badler):

    minimise  f(θ; p) = Σ_soft wᵢ |rᵢ(θ; pᵢ)|²
    subject to  lower ≤ θ ≤ upper,   lbg ≤ g(θ; p) ≤ ubg

where g stacks the hard goals' constraints and the linear rows A θ.  Goal targets and weights
live in the parameter vector p, so one build (symbols, AD, optional JIT) serves any number of
targets: :meth:`Problem.pack` turns goals of the same structure into a new p, and
:meth:`Problem.goals_at` turns p back into goal objects for error measurement.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from nlpik.casadi_fast import BufferedFunction
from nlpik.errors import GoalError, ProblemError, choices
from nlpik.figure.figure import Figure
from nlpik.goals.base import Goal, GoalContext
from nlpik.kinematics.fk import kinematics
from nlpik.measures import DEFAULT_TOLERANCES
from nlpik.problem.linear import LinearConstraints


@dataclass(frozen=True)
class GoalBlock:
    """Where one goal sits: its parameter slice (weight first, then values) and, if hard, its g rows."""

    goal: Goal
    hard: bool
    p_slice: slice
    g_slice: slice | None


@dataclass
class Problem:
    """A built IK problem.  Build with :func:`build_problem`; hand to :func:`nlpik.solvers.solve`.

    Attributes: ``x`` (dof) and ``p`` are the CasADi symbols; ``f``, ``g`` expressions;
    ``lbx/ubx`` joint limits, ``lbg/ubg`` constraint bounds; ``p0`` the parameters of the goals
    it was built with; ``linear_rows`` the slice of g that is linear; ``build_time`` [s].
    """

    figure: Figure
    blocks: tuple[GoalBlock, ...]
    linear: LinearConstraints | None
    x: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    residual: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p0: np.ndarray
    linear_rows: slice
    tolerances: dict[str, float]
    hard_tolerance: float
    jit: bool = False
    build_time: float = 0.0
    _fast: dict = field(default_factory=dict, repr=False)

    # ---- structure -------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of decision variables (joint coordinates)."""
        return int(self.x.shape[0])

    @property
    def n_g(self) -> int:
        """Number of constraint rows (hard goals, then linear rows)."""
        return int(self.g.shape[0])

    @property
    def goals(self) -> tuple[Goal, ...]:
        """The soft goals it was built with."""
        return tuple(b.goal for b in self.blocks if not b.hard)

    @property
    def hard_goals(self) -> tuple[Goal, ...]:
        """The hard goals it was built with."""
        return tuple(b.goal for b in self.blocks if b.hard)

    @property
    def has_constraints(self) -> bool:
        """Whether g is non-empty (hard goals or linear rows)."""
        return self.n_g > 0

    def describe(self) -> str:
        """A short human-readable summary."""
        kinds = ", ".join(f"{'hard ' if b.hard else ''}{b.goal.name}" for b in self.blocks)
        return (f"IK problem on {self.figure.name}: {self.dof} variables, {len(self.blocks)} goals ({kinds}), "
                f"{self.n_g} constraint rows, {self.p.shape[0]} parameters, built in {self.build_time * 1e3:.1f} ms")

    # ---- parameters ------------------------------------------------------------------------
    def pack(self, goals=None, hard=None) -> np.ndarray:
        """Parameters p for new goals of the same structure as the built ones (same order)."""
        soft = list(self.goals if goals is None else goals)
        hards = list(self.hard_goals if hard is None else hard)
        built_soft, built_hard = self.goals, self.hard_goals
        for what, new, old in (("soft", soft, built_soft), ("hard", hards, built_hard)):
            if len(new) != len(old):
                raise GoalError(f"{what} goals: the problem was built with {len(old)}, got {len(new)}")
            for i, (a, b) in enumerate(zip(new, old)):
                if a.structure() != b.structure():
                    raise GoalError(f"{what} goal {i}: {a.name} does not match the built {b.name}; "
                                    "build a new problem for a different goal structure")
        p = np.empty(self.p.shape[0])
        it = {False: iter(soft), True: iter(hards)}
        for b in self.blocks:
            goal = next(it[b.hard])
            p[b.p_slice] = np.concatenate([[goal.weight], goal.values()])
        return p

    def goals_at(self, p: np.ndarray | None = None) -> list[tuple[Goal, bool]]:
        """(goal, hard) for every block, with the targets and weights held in ``p``."""
        p = self.p0 if p is None else np.asarray(p, dtype=float)
        key = p.tobytes()
        cached = self._fast.get("_goals_at")
        if cached is not None and cached[0] == key:
            return cached[1]
        out = []
        for b in self.blocks:
            v = p[b.p_slice]
            goal = b.goal.with_values(v[1:])
            if goal.weight != v[0]:
                goal = dataclasses.replace(goal, weight=float(v[0]))
            out.append((goal, b.hard))
        self._fast["_goals_at"] = (key, out)
        return out

    # ---- compiled functions ----------------------------------------------------------------
    def _function(self, name: str, ins: list, outs: list, in_names: list[str], out_names: list[str]) -> ca.Function:
        opts = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}} if self.jit else {}
        return ca.Function(name, ins, [ca.densify(o) if o.is_dense() else o for o in outs], in_names, out_names, opts)

    @cached_property
    def f_fn(self) -> ca.Function:
        """f(x, p)."""
        return self._function("f", [self.x, self.p], [self.f], ["x", "p"], ["f"])

    @cached_property
    def grad_fn(self) -> ca.Function:
        """(f, ∇f)(x, p) by reverse-mode AD."""
        return self._function("grad_f", [self.x, self.p], [self.f, ca.densify(ca.gradient(self.f, self.x))],
                              ["x", "p"], ["f", "grad"])

    @cached_property
    def hess_fn(self) -> ca.Function:
        """Hessian of the Lagrangian σ∇²f + Σλᵢ∇²gᵢ (x, p, σ, λ) — of f alone where g is empty."""
        sigma = ca.SX.sym("sigma")
        lam = ca.SX.sym("lam", self.n_g)
        L = sigma * self.f + (ca.dot(lam, self.g) if self.n_g else 0)
        H = ca.hessian(L, self.x)[0]
        return self._function("hess_lag", [self.x, self.p, sigma, lam], [ca.densify(H)],
                              ["x", "p", "sigma", "lam"], ["H"])

    @cached_property
    def g_fn(self) -> ca.Function:
        """g(x, p)."""
        return self._function("g", [self.x, self.p], [self.g], ["x", "p"], ["g"])

    @cached_property
    def jac_g_fn(self) -> ca.Function:
        """(g, ∂g/∂x)(x, p), the Jacobian dense."""
        return self._function("jac_g", [self.x, self.p], [self.g, ca.densify(ca.jacobian(self.g, self.x))],
                              ["x", "p"], ["g", "J"])

    @cached_property
    def residual_fn(self) -> ca.Function:
        """(r, ∂r/∂x)(x, p): the stacked soft residuals sqrt(wᵢ) rᵢ, so f = |r|² (Gauss–Newton, LM)."""
        return self._function("residual", [self.x, self.p],
                              [self.residual, ca.densify(ca.jacobian(self.residual, self.x))],
                              ["x", "p"], ["r", "J"])

    def fast(self, name: str) -> BufferedFunction:
        """The buffered (allocation-free) form of ``f_fn``, ``grad_fn``, ``hess_fn``, ``g_fn``,
        ``jac_g_fn`` or ``residual_fn``: ``problem.fast("grad_fn")(x, p) -> [f, grad]``."""
        if name not in self._fast:
            valid = ("f_fn", "grad_fn", "hess_fn", "g_fn", "jac_g_fn", "residual_fn")
            if name not in valid:
                raise ProblemError(f"unknown function {name!r}; valid: {choices(valid)}")
            self._fast[name] = BufferedFunction(getattr(self, name))
        return self._fast[name]

    def nlp(self) -> dict:
        """``{'x', 'p', 'f', 'g'}`` for ``casadi.nlpsol``."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}

    # ---- numeric evaluation ----------------------------------------------------------------
    # These run after every solve (and per iterate for histories), so they use the buffered
    # call path: one site-FK evaluation and one g evaluation, no DM conversion.
    def goal_errors(self, q, p: np.ndarray | None = None) -> list[dict[str, float]]:
        """Error measures of every goal at joints q (FK recomputed), in block order."""
        q = self.figure.check_q(q)
        if "_sites" not in self._fast:
            self._fast["_sites"] = BufferedFunction(kinematics(self.figure).sites_fn)
        P, R = self._fast["_sites"](q)  # (3, S) and (3, 3S)
        out = []
        for goal, _ in self.goals_at(p):
            site = getattr(goal, "site", None)
            if site is None:
                out.append(goal.errors(None, None, q))
            else:
                i = self.figure.site_index[site]
                out.append(goal.errors(R[:, 3 * i:3 * i + 3], P[:, i], q))
        return out

    def violations(self, q, p: np.ndarray | None = None) -> dict[str, float]:
        """Largest violation of the joint limits, the linear rows and the hard-goal rows."""
        q = self.figure.check_q(q)
        p = self.p0 if p is None else p
        bounds = float(max(0.0, np.max(self.lbx - q, initial=0.0), np.max(q - self.ubx, initial=0.0)))
        out = {"bounds": bounds, "linear": 0.0, "hard": 0.0}
        if self.n_g:
            g = self.fast("g_fn")(q, p)[0].ravel()
            viol = np.maximum(0.0, np.maximum(self.lbg - g, g - self.ubg))
            lin = viol[self.linear_rows]
            out["linear"] = float(lin.max(initial=0.0))
            mask = np.ones(self.n_g, bool)
            mask[self.linear_rows] = False
            out["hard"] = float(viol[mask].max(initial=0.0))
        return out

    def assess(self, q, p: np.ndarray | None = None, tolerances: dict | None = None,
               ) -> tuple[list[dict[str, float]], dict[str, float], bool]:
        """(goal errors, violations, success) at joints q, each computed once.

        Success: every goal's errors within the tolerance of their measure and no limit or
        constraint broken by more than the ``constraint`` tolerance (:mod:`nlpik.measures`;
        ``tolerances`` overrides the problem's) — judged on recomputed FK, never on a solver's
        own flag.
        """
        errors = self.goal_errors(q, p)
        viol = self.violations(q, p)
        tol = {**self.tolerances, **(tolerances or {})}
        ok = all(val <= tol.get(key, np.inf) for errs in errors for key, val in errs.items())
        # the hard rows' bounds already include ±hard_tolerance: violations are measured beyond them
        ctol = tol["constraint"]
        ok = ok and all(v <= ctol for v in viol.values())
        return errors, viol, bool(ok)

    def success(self, q, p: np.ndarray | None = None, tolerances: dict | None = None) -> bool:
        """True when every goal's errors are within tolerance and no limit or constraint is broken."""
        return self.assess(q, p, tolerances)[2]


def build_problem(
    figure: Figure,
    goals: list[Goal] | tuple[Goal, ...] = (),
    constraints: list[Goal] | tuple[Goal, ...] = (),
    linear: LinearConstraints | None = None,
    tolerances: dict[str, float] | None = None,
    hard_tolerance: float = 0.0,
    limits: bool = True,
    jit: bool = False,
) -> Problem:
    """Build the NLP for ``goals`` (soft: objective terms) and ``constraints`` (hard goals).

    Args:
        figure: the figure whose joint vector is the decision variable.
        goals: soft goals, each adding wᵢ|rᵢ|² to the objective.
        constraints: hard goals: r = 0 within ±``hard_tolerance`` (one-sided for regions).
        linear: lb ≤ Aθ ≤ ub rows, checked for feasibility with the limits here.
        tolerances: success tolerances by measure (position [m], orientation [rad], aim [rad],
            distance [m], and constraint: the largest allowed limit or row violation); defaults
            :data:`nlpik.measures.DEFAULT_TOLERANCES`.
        limits: impose the joint limits as bounds.
        jit: JIT-compile the CasADi Functions with the system C compiler.
    """
    t0 = time.perf_counter()
    goals, constraints = list(goals), list(constraints)
    if not goals and not constraints:
        raise ProblemError("an IK problem needs at least one goal (soft or hard); got none")
    for g in goals + constraints:
        if not isinstance(g, Goal):
            raise ProblemError(f"goals must be Goal objects; got {type(g).__name__}")
        site = getattr(g, "site", None)
        if site is not None and site not in figure.site_index:
            raise GoalError(f"{g.name}: figure {figure.name!r} has no site {site!r}; valid sites: {choices(figure.site_index)}")
        if g.kind == "posture" and len(g.reference) != figure.dof:
            raise GoalError(f"posture goal: reference has {len(g.reference)} entries but {figure.name!r} has {figure.dof} DoF")
    if hard_tolerance < 0 or not np.isfinite(hard_tolerance):
        raise ProblemError(f"hard_tolerance must be finite and >= 0; got {hard_tolerance}")
    tol = dict(DEFAULT_TOLERANCES)
    for k, v in (tolerances or {}).items():
        if k not in DEFAULT_TOLERANCES:
            raise ProblemError(f"unknown tolerance {k!r}; valid: {choices(DEFAULT_TOLERANCES)}")
        if not v > 0:
            raise ProblemError(f"tolerance {k!r} must be > 0; got {v}")
        tol[k] = float(v)

    kin = kinematics(figure)
    x = ca.SX.sym("q", figure.dof)
    frames: dict = {}

    def frame_of(site: str):
        if site not in frames:
            frames[site] = kin.site_sym(site, x)[:2]
        return frames[site]

    ctx = GoalContext(frame_of, x)
    n_p = sum(1 + g.n_values for g in goals + constraints)
    p = ca.SX.sym("p", n_p)
    blocks, f_terms, r_terms, g_rows, lbg, ubg = [], [], [], [], [], []
    k = 0
    n_rows = 0
    for hard, group in ((False, goals), (True, constraints)):
        for goal in group:
            sl = slice(k, k + 1 + goal.n_values)
            w, v = p[k], p[k + 1:sl.stop]
            k = sl.stop
            if hard:
                gi, lo, hi = goal.constraint(ctx, v, hard_tolerance)
                g_rows.append(gi)
                lbg.append(lo)
                ubg.append(hi)
                blocks.append(GoalBlock(goal, True, sl, slice(n_rows, n_rows + gi.shape[0])))
                n_rows += gi.shape[0]
            else:
                r = goal.residual(ctx, v)
                f_terms.append(w * ca.sumsqr(r))
                r_terms.append(ca.sqrt(w) * r)
                blocks.append(GoalBlock(goal, False, sl, None))
    lin_start = n_rows
    if linear is not None:
        linear.check_width(figure.dof)
        lower = figure.lower if limits else np.full(figure.dof, -np.inf)
        upper = figure.upper if limits else np.full(figure.dof, np.inf)
        linear.check_feasible(lower, upper, names=figure.dof_names)
        g_rows.append(ca.mtimes(ca.DM(linear.A), x))
        lbg.append(linear.lb)
        ubg.append(linear.ub)
        n_rows += linear.m
    f = ca.sum1(ca.vertcat(*f_terms)) if f_terms else ca.SX(0)
    problem = Problem(
        figure=figure,
        blocks=tuple(blocks),
        linear=linear,
        x=x,
        p=p,
        f=f,
        g=ca.vertcat(*g_rows) if g_rows else ca.SX(0, 1),
        residual=ca.vertcat(*r_terms) if r_terms else ca.SX(0, 1),
        lbx=figure.lower.copy() if limits else np.full(figure.dof, -np.inf),
        ubx=figure.upper.copy() if limits else np.full(figure.dof, np.inf),
        lbg=np.concatenate(lbg) if lbg else np.zeros(0),
        ubg=np.concatenate(ubg) if ubg else np.zeros(0),
        p0=np.zeros(n_p),
        linear_rows=slice(lin_start, n_rows),
        tolerances=tol,
        hard_tolerance=float(hard_tolerance),
        jit=jit,
    )
    problem.p0 = problem.pack()
    problem.build_time = time.perf_counter() - t0
    return problem
