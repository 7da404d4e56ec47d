"""The built IK problem: an inspectable CasADi NLP over the joint vector (Zhao & Badler).

    minimise  f(θ; p) = Σ_soft wᵢ |rᵢ(θ; pᵢ)|²
    subject to  lower ≤ θ ≤ upper,   lbg ≤ g(θ; p) ≤ ubg

where g stacks the hard goals' constraints and the linear rows A θ.  Goal targets and weights
live in the parameter vector p, so one build serves any number of targets: :meth:`Problem.pack`
turns goals of the same structure into a new p, :meth:`Problem.goals_at` turns p back into goal
objects for error measurement.

A :class:`Problem` is frozen once built.  What is compiled from it on demand — CasADi Functions,
their buffers, back ends prepared for it — lives in its :class:`ProblemCache`.  It pickles as the
recipe it was built from (figure, goals, constraints, options) and is rebuilt on the other side.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import BufferedFunction, function_options
from nlpik.errors import GoalError, ProblemError, choices
from nlpik.figure.figure import Figure
from nlpik.goals.base import Goal
from nlpik.goals.frame_values import FrameValues
from nlpik.kinematics.fk import Kinematics
from nlpik.problem.linear import LinearConstraints

#: The compiled Functions a problem offers through :meth:`Problem.fast`.
FUNCTIONS = ("f_fn", "grad_fn", "hess_fn", "g_fn", "jac_g_fn", "residual_fn")


@dataclass(frozen=True)
class GoalBlock:
    """Where one goal sits: its parameter slice (weight first, then values) and, if hard, its g
    rows."""

    goal: Goal
    hard: bool
    p_slice: slice
    g_slice: slice | None


class ProblemCache:
    """What is built from one :class:`Problem` on first use and reused by every later solve:
    buffered Functions (:meth:`buffered`), back ends prepared for the problem (:meth:`prepared`),
    and the goals of the last parameter vector asked for (:meth:`goals`).

    Its buffers make it unsafe to share between threads: use one problem per thread.
    """

    def __init__(self) -> None:
        self._buffered: dict[str, BufferedFunction] = {}
        self._prepared: dict[tuple, Any] = {}
        self._goals: tuple[bytes, list] | None = None
        #: While a solve is timed (:class:`~nlpik.solvers.eval_timing.EvalTimer`): functions built
        #: during it are handed to it too.
        self.timer = None

    def buffered(self, name: str, fn: Callable[[], ca.Function]) -> BufferedFunction:
        """The buffered form of the Function ``fn()`` under ``name``, built on first use."""
        if name not in self._buffered:
            self._buffered[name] = BufferedFunction(fn())
            if self.timer is not None:
                self.timer.wrap(name, self._buffered[name])
        return self._buffered[name]

    def offer(self, name: str, fn: ca.Function) -> None:
        """Use ``fn`` — the same function as ``name`` compiled, say — from now on."""
        self._buffered[name] = BufferedFunction(fn)
        if self.timer is not None:
            self.timer.wrap(name, self._buffered[name])

    def functions(self) -> dict[str, BufferedFunction]:
        """The buffered Functions built so far, by name."""
        return dict(self._buffered)

    def prepared(self, key: tuple, prepare: Callable[[], Any]) -> Any:
        """The back end prepared under ``key`` (solver name and the settings its preparation
        depends on); ``prepare()`` runs only the first time."""
        if key not in self._prepared:
            self._prepared[key] = prepare()
        return self._prepared[key]

    def goals(self, p: np.ndarray, make: Callable[[], list]) -> list:
        """The goals at parameters ``p``: ``make()`` unless ``p`` equals the last one asked for."""
        key = p.tobytes()
        if self._goals is None or self._goals[0] != key:
            self._goals = (key, make())
        return self._goals[1]


@dataclass(frozen=True)
class Problem:
    """A built IK problem.  Build with :func:`~nlpik.problem.build_problem`; hand to
    :func:`nlpik.solvers.solve`.

    Attributes: ``figure`` and its compiled ``kinematics``; ``x`` (dof) and ``p`` the CasADi
    symbols; ``f``, ``g``, ``residual`` expressions; ``lbx/ubx`` joint limits, ``lbg/ubg``
    constraint bounds (read-only arrays); ``p0`` the parameters of the goals it was built with;
    ``linear_rows`` the slice of g that is linear; ``tolerances`` the success tolerance of every
    measure (:mod:`nlpik.measures`); ``build_time`` [s]; ``recipe`` the arguments of
    :func:`~nlpik.problem.build_problem` it was built from; ``cache`` its compiled state.
    """

    figure: Figure
    kinematics: Kinematics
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
    recipe: dict = field(repr=False)
    jit: bool = False
    build_time: float = 0.0
    cache: ProblemCache = field(default_factory=ProblemCache, repr=False, compare=False)

    def __reduce__(self):
        from nlpik.problem.builder import build_problem

        return (_rebuild, (build_problem, self.recipe))

    # ---- structure -------------------------------------------------------------------------
    @cached_property
    def dof(self) -> int:
        """Number of decision variables (joint coordinates)."""
        return int(self.x.shape[0])

    @cached_property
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
        return (
            f"IK problem on {self.figure.name}: {self.dof} variables, {len(self.blocks)} goals "
            f"({kinds}), {self.n_g} constraint rows, {self.p.shape[0]} parameters, built in "
            f"{self.build_time * 1e3:.1f} ms"
        )

    # ---- parameters ------------------------------------------------------------------------
    def pack(self, goals=None, hard=None) -> np.ndarray:
        """Parameters p for new goals of the same structure as the built ones (same order)."""
        return pack_blocks(
            self.blocks,
            self.goals if goals is None else goals,
            self.hard_goals if hard is None else hard,
        )

    def goals_at(self, p: np.ndarray | None = None) -> list[tuple[Goal, bool]]:
        """(goal, hard) for every block, with the targets and weights held in ``p``."""
        p = self.p0 if p is None else np.asarray(p, dtype=float)

        def make():  # p was packed by the problem or checked finite by solve(): not re-validated
            return [
                (b.goal.at_values(p[b.p_slice][1:], p[b.p_slice][0]), b.hard) for b in self.blocks
            ]

        return self.cache.goals(p, make)

    # ---- compiled functions ----------------------------------------------------------------
    def _function(
        self, name: str, ins: list, outs: list, in_names: list[str], out_names: list[str]
    ) -> ca.Function:
        return ca.Function(
            name,
            ins,
            [ca.densify(o) if o.is_dense() else o for o in outs],
            in_names,
            out_names,
            function_options(self.jit),
        )

    @cached_property
    def f_fn(self) -> ca.Function:
        """f(x, p)."""
        return self._function("f", [self.x, self.p], [self.f], ["x", "p"], ["f"])

    @cached_property
    def grad_fn(self) -> ca.Function:
        """(f, ∇f)(x, p) by reverse-mode AD."""
        return self._function(
            "grad_f",
            [self.x, self.p],
            [self.f, ca.densify(ca.gradient(self.f, self.x))],
            ["x", "p"],
            ["f", "grad"],
        )

    @cached_property
    def hess_fn(self) -> ca.Function:
        """Hessian of the Lagrangian σ∇²f + Σλᵢ∇²gᵢ (x, p, σ, λ) — of f alone where g is empty."""
        sigma = ca.SX.sym("sigma")
        lam = ca.SX.sym("lam", self.n_g)
        L = sigma * self.f + (ca.dot(lam, self.g) if self.n_g else 0)
        H = ca.hessian(L, self.x)[0]
        return self._function(
            "hess_lag",
            [self.x, self.p, sigma, lam],
            [ca.densify(H)],
            ["x", "p", "sigma", "lam"],
            ["H"],
        )

    @cached_property
    def g_fn(self) -> ca.Function:
        """g(x, p)."""
        return self._function("g", [self.x, self.p], [self.g], ["x", "p"], ["g"])

    @cached_property
    def jac_g_fn(self) -> ca.Function:
        """(g, ∂g/∂x)(x, p), the Jacobian dense."""
        return self._function(
            "jac_g",
            [self.x, self.p],
            [self.g, ca.densify(ca.jacobian(self.g, self.x))],
            ["x", "p"],
            ["g", "J"],
        )

    @cached_property
    def residual_fn(self) -> ca.Function:
        """(r, ∂r/∂x)(x, p): the stacked soft residuals sqrt(wᵢ) rᵢ, so f = |r|²
        (Gauss–Newton, LM)."""
        return self._function(
            "residual",
            [self.x, self.p],
            [self.residual, ca.densify(ca.jacobian(self.residual, self.x))],
            ["x", "p"],
            ["r", "J"],
        )

    def fast(self, name: str) -> BufferedFunction:
        """The buffered (allocation-free) form of one of :data:`FUNCTIONS`:
        ``problem.fast("grad_fn")(x, p) -> [f, grad]``."""
        if name not in FUNCTIONS:
            raise ProblemError(f"unknown function {name!r}; valid: {choices(FUNCTIONS)}")
        return self.cache.buffered(name, lambda: getattr(self, name))

    def nlp(self) -> dict:
        """``{'x', 'p', 'f', 'g'}`` for ``casadi.nlpsol``."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}

    # ---- numeric evaluation ----------------------------------------------------------------
    # These run after every solve (the ``*_many`` forms over a history's iterates), so they use
    # the buffered call path: one site-FK evaluation and one g evaluation, no DM conversion.
    def goal_errors(self, q, p: np.ndarray | None = None) -> list[dict[str, float]]:
        """Error measures of every goal at joints q (FK recomputed), in block order."""
        return self._goal_errors(self.figure.check_q(q), p)

    def _goal_errors(self, q: np.ndarray, p: np.ndarray | None) -> list[dict[str, float]]:
        # (3, S), (3, 3S)
        P, R = self.cache.buffered("fk_sites", lambda: self.kinematics.sites_fn)(q)
        out = []
        index = self.figure.site_index
        frames = None
        for goal, _ in self.goals_at(p):
            if _reads_more(goal):  # other sites, links, the CoM: through FrameValues
                if frames is None:
                    S = len(self.figure.sites)
                    frames = FrameValues(
                        self.figure, q, R.reshape(3, S, 3).transpose(1, 0, 2), P.T, self.kinematics
                    )
                out.append(goal.errors_in(frames))
            elif goal.site is None:
                out.append(goal.errors(None, None, q))
            else:
                i = index[goal.site]
                out.append(goal.errors(R[:, 3 * i : 3 * i + 3], P[:, i], q))
        return out

    def goal_errors_many(self, Q: np.ndarray, p: np.ndarray | None = None) -> list[dict]:
        """:meth:`goal_errors` at n joint vectors ``Q`` ``(n, dof)`` at once (finite, within the
        figure's size): per goal, each measure an ``(n,)`` array."""
        P, R = self._many("fk_sites", lambda: self.kinematics.sites_fn, Q, None)
        n, S = Q.shape[0], len(self.figure.sites)
        P = P.transpose(0, 2, 1)  # (n, 3, S) -> (n, S, 3)
        R = R.reshape(n, 3, S, 3).transpose(0, 2, 1, 3)  # (n, 3, 3S) -> (n, S, 3, 3)
        frames = FrameValues(self.figure, Q, R, P, self.kinematics)
        return [goal.errors_in(frames) for goal, _ in self.goals_at(p)]

    def violations_many(self, Q: np.ndarray, p: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """:meth:`violations` at n joint vectors ``Q`` ``(n, dof)`` at once."""
        n = Q.shape[0]
        out = {
            "bounds": np.maximum(
                0.0, np.maximum(self.lbx - Q, Q - self.ubx).max(axis=1, initial=0.0)
            ),
            "linear": np.zeros(n),
            "hard": np.zeros(n),
        }
        if self.n_g:
            (g,) = self._many("g_fn", lambda: self.g_fn, Q, self.p0 if p is None else p)
            g = g.reshape(n, self.n_g)
            viol = np.maximum(0.0, np.maximum(self.lbg - g, g - self.ubg))
            out["linear"] = viol[:, self.linear_rows].max(axis=1, initial=0.0)
            out["hard"] = viol[:, self._hard_rows].max(axis=1, initial=0.0)
        return out

    def _many(self, name: str, fn: Callable[[], ca.Function], Q: np.ndarray, p) -> list:
        """The buffered ``name`` (see :meth:`ProblemCache.buffered`) at every row of ``Q`` (and
        ``p`` if given): each output stacked along a new first axis.  One buffered call per row
        (a few µs, on the compiled form where a back end offered one) beats a mapped Function."""
        f = self.cache.buffered(name, fn)
        args = [] if p is None else [p]
        first = f(Q[0], *args)
        out = [np.empty((Q.shape[0], *o.shape)) for o in first]
        for i, q in enumerate(Q):
            for o, val in zip(out, first if i == 0 else f(q, *args), strict=True):
                o[i] = val  # copied: the buffers are reused by the next call
        return out

    def violations(self, q, p: np.ndarray | None = None) -> dict[str, float]:
        """Largest violation of the joint limits, the linear rows and the hard-goal rows
        (:data:`nlpik.measures.VIOLATIONS`)."""
        return self._violations(self.figure.check_q(q), p)

    @cached_property
    def _hard_rows(self) -> np.ndarray:
        """Mask of the rows of g outside :attr:`linear_rows`: the hard goals'."""
        mask = np.ones(self.n_g, bool)
        mask[self.linear_rows] = False
        return mask

    def _violations(self, q: np.ndarray, p: np.ndarray | None) -> dict[str, float]:
        bounds = max(0.0, float(np.maximum(self.lbx - q, q - self.ubx).max(initial=0.0)))
        out = {"bounds": bounds, "linear": 0.0, "hard": 0.0}
        if self.n_g:
            p = self.p0 if p is None else p
            g = self.fast("g_fn")(q, p)[0].ravel()
            viol = np.maximum(0.0, np.maximum(self.lbg - g, g - self.ubg))
            out["linear"] = float(viol[self.linear_rows].max(initial=0.0))
            out["hard"] = float(viol[self._hard_rows].max(initial=0.0))
        return out

    def assess(
        self,
        q,
        p: np.ndarray | None = None,
        tolerances: dict | None = None,
        checked: bool = False,
    ) -> tuple[list[dict[str, float]], dict[str, float], bool]:
        """(goal errors, violations, success) at joints q, each computed once.

        Success: every soft goal's errors within the tolerance of their measure, and no joint
        limit, linear row or hard-goal row violated by more than the ``constraint`` tolerance
        (:mod:`nlpik.measures`; ``tolerances`` overrides the problem's) — judged on recomputed FK,
        never on a solver's own flag.  A hard goal is judged by its constraint rows, which say
        what its error means (a position within ``hard_tolerance`` is |r| ≤ hard_tolerance, one
        norm row), so a solve that meets the constraint is a success and one that misses it by
        more than the constraint tolerance is not; its errors are still reported.  The limits
        judged are the problem's bounds: a problem built with ``limits=False`` has none, and its
        success ignores the figure's limits as its solvers did.  ``checked``: q is already a
        finite float vector of the figure's size (the judge's), so it is not checked again.
        """
        if not checked:
            q = self.figure.check_q(q)
        errors = self._goal_errors(q, p)
        viol = self._violations(q, p)
        tol = self.tolerances if tolerances is None else {**self.tolerances, **tolerances}
        ok = all(
            _within(errs, tol) for errs, b in zip(errors, self.blocks, strict=True) if not b.hard
        )
        # the hard rows' bounds already include the hard tolerance: violations are beyond them
        ctol = tol["constraint"]
        ok = ok and all(v <= ctol for v in viol.values())
        return errors, viol, bool(ok)

    def met(self, q, p: np.ndarray | None = None, tolerances: dict | None = None) -> list[bool]:
        """Per goal (block order), whether it is met.

        A soft goal is met when its errors are within tolerance, a hard goal when its rows are
        within the constraint tolerance of their bounds (see :meth:`assess`).
        """
        q = self.figure.check_q(q)
        tol = {**self.tolerances, **(tolerances or {})}
        errors = self.goal_errors(q, p)
        p = self.p0 if p is None else p
        g = self.fast("g_fn")(q, p)[0].ravel() if self.n_g else np.zeros(0)
        viol = np.maximum(0.0, np.maximum(self.lbg - g, g - self.ubg))
        out = []
        for errs, b in zip(errors, self.blocks, strict=True):
            if b.hard:
                out.append(bool(viol[b.g_slice].max(initial=0.0) <= tol["constraint"]))
            else:
                out.append(_within(errs, tol))
        return out

    def success(self, q, p: np.ndarray | None = None, tolerances: dict | None = None) -> bool:
        """True when every goal's errors are within tolerance and no limit or constraint is
        broken."""
        return self.assess(q, p, tolerances)[2]


def _reads_more(goal: Goal) -> bool:
    """Whether a goal's kind reads more than its own site's frame (it overrides errors_in)."""
    return type(goal).errors_in is not Goal.errors_in


def _within(errors: dict[str, float], tol: dict[str, float]) -> bool:
    """Every error within the tolerance of its measure."""
    return all(val <= tol.get(key, np.inf) for key, val in errors.items())


def pack_blocks(blocks: tuple[GoalBlock, ...], soft, hard) -> np.ndarray:
    """Parameters p of ``blocks`` for goals ``soft`` and ``hard`` of the same structure."""
    soft, hard = list(soft), list(hard)
    built_soft = [b.goal for b in blocks if not b.hard]
    built_hard = [b.goal for b in blocks if b.hard]
    for what, new, old in (("soft", soft, built_soft), ("hard", hard, built_hard)):
        if len(new) != len(old):
            raise GoalError(f"{what} goals: the problem was built with {len(old)}, got {len(new)}")
        for i, (a, b) in enumerate(zip(new, old, strict=True)):
            if a.structure() != b.structure():
                raise GoalError(
                    f"{what} goal {i}: {a.name} does not match the built {b.name}; "
                    "build a new problem for a different goal structure"
                )
    n = max((b.p_slice.stop for b in blocks), default=0)
    p = np.empty(n)
    it = {False: iter(soft), True: iter(hard)}
    for b in blocks:
        goal = next(it[b.hard])
        p[b.p_slice] = np.concatenate([[goal.weight], goal.values()])
    return p


def _rebuild(build: Callable[..., Problem], recipe: dict) -> Problem:
    """Unpickling: build the problem again from its recipe."""
    return build(**recipe)
