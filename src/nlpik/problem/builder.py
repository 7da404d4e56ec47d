"""Building the IK problem: goals, joint limits and linear constraints as a CasADi NLP
(:class:`~nlpik.problem.problem.Problem`).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from nlpik.errors import ProblemError, unknown
from nlpik.figure.figure import Figure
from nlpik.goals.base import Goal, GoalContext
from nlpik.kinematics.fk import kinematics
from nlpik.measures import DEFAULT_TOLERANCES, MEASURES
from nlpik.problem.linear import LinearConstraints
from nlpik.problem.problem import GoalBlock, Problem, pack_blocks


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def check_tolerance(measure: str, value) -> float:
    """A success tolerance of ``measure`` (:data:`nlpik.measures.MEASURES`) as a float: a
    number > 0 (inf: that measure is not judged); else a one-line :class:`ProblemError` naming
    the measure and the valid range."""
    if measure not in DEFAULT_TOLERANCES:
        raise ProblemError(unknown("tolerance", measure, DEFAULT_TOLERANCES))
    unit = MEASURES[measure].unit
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if isinstance(value, bool) or not x > 0:
        raise ProblemError(
            f"tolerance {measure!r} must be a number > 0 [{unit}] (inf: not judged); got {value!r}"
        )
    return x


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
        constraints: hard goals: met within ``hard_tolerance`` (:meth:`Goal.constraint
            <nlpik.goals.base.Goal.constraint>`: a position or distance as one norm row
            |r| ≤ hard_tolerance, r = 0 for 0; one-sided for regions); a hard goal is judged met
            by these rows (:meth:`Problem.assess <nlpik.problem.problem.Problem.assess>`).
        hard_tolerance: how far a hard goal may miss, in its residual's units ([m] for a
            position); 0 asks for r = 0.
        linear: lb ≤ Aθ ≤ ub rows, checked for feasibility with the limits here.
        tolerances: success tolerances by measure (position [m], orientation [rad], aim [rad],
            distance [m], and constraint: the largest allowed limit or row violation); defaults
            :data:`nlpik.measures.DEFAULT_TOLERANCES`.
        limits: impose the joint limits as bounds.  With ``limits=False`` the problem has no
            bounds, and its success test ignores the figure's limits too: it judges the problem
            that was posed (check ``figure.lower``/``upper`` yourself if the pose must be valid).
        jit: JIT-compile the CasADi Functions with the system C compiler.
    """
    t0 = time.perf_counter()
    goals, constraints = list(goals), list(constraints)
    recipe = {
        "figure": figure,
        "goals": tuple(goals),
        "constraints": tuple(constraints),
        "linear": linear,
        "tolerances": dict(tolerances or {}),
        "hard_tolerance": hard_tolerance,
        "limits": limits,
        "jit": jit,
    }
    if not goals and not constraints:
        raise ProblemError("an IK problem needs at least one goal (soft or hard); got none")
    for g in goals + constraints:
        if not isinstance(g, Goal):
            raise ProblemError(f"goals must be Goal objects; got {type(g).__name__}")
        g.check(figure)
    if hard_tolerance < 0 or not np.isfinite(hard_tolerance):
        raise ProblemError(f"hard_tolerance must be finite and >= 0; got {hard_tolerance}")
    tol = dict(DEFAULT_TOLERANCES)
    for k, v in (tolerances or {}).items():
        tol[k] = check_tolerance(k, v)

    kin = kinematics(figure)
    x = ca.SX.sym("q", figure.dof)
    frames: dict = {}

    def frame_of(site: str):
        if site not in frames:
            frames[site] = kin.site_sym(site, x)[:2]
        return frames[site]

    ctx = GoalContext(frame_of, x, kin)
    n_p = sum(1 + g.n_values for g in goals + constraints)
    p = ca.SX.sym("p", n_p)
    blocks, f_terms, r_terms, g_rows, lbg, ubg = [], [], [], [], [], []
    k = 0
    n_rows = 0
    for hard, group in ((False, goals), (True, constraints)):
        for goal in group:
            sl = slice(k, k + 1 + goal.n_values)
            w, v = p[k], p[k + 1 : sl.stop]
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
    lbx = figure.lower if limits else np.full(figure.dof, -np.inf)
    ubx = figure.upper if limits else np.full(figure.dof, np.inf)
    blocks = tuple(blocks)
    return Problem(
        figure=figure,
        kinematics=kin,
        blocks=blocks,
        linear=linear,
        x=x,
        p=p,
        f=f,
        g=ca.vertcat(*g_rows) if g_rows else ca.SX(0, 1),
        residual=ca.vertcat(*r_terms) if r_terms else ca.SX(0, 1),
        lbx=_read_only(lbx),
        ubx=_read_only(ubx),
        lbg=_read_only(np.concatenate(lbg) if lbg else np.zeros(0)),
        ubg=_read_only(np.concatenate(ubg) if ubg else np.zeros(0)),
        p0=_read_only(pack_blocks(blocks, goals, constraints)),
        linear_rows=slice(lin_start, n_rows),
        tolerances=tol,
        hard_tolerance=float(hard_tolerance),
        recipe=recipe,
        jit=jit,
        build_time=time.perf_counter() - t0,
    )
