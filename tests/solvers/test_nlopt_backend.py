"""NLopt back ends: iteration semantics (best-so-far, capped by max_iter), evaluation counts,
unlimited joints, inequality-only algorithms on a hard half-space goal, refusals naming the
rows and the alternatives, time limits, and the mapping of NLopt's failures."""

from __future__ import annotations

import functools
import math

import nlopt
import numpy as np
import pytest

from nlpik.errors import SolverError
from nlpik.figure.builtin import chain, humanoid
from nlpik.goals import random_reachable_goals
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import Status, get_solver, resolve_settings, solve


@functools.cache
def chain_case():
    fig = chain(7)
    goals, q = random_reachable_goals(fig, ["pose:tip"], 31)
    problem = build_problem(fig, goals)
    q0 = np.clip(q + np.random.default_rng(0).normal(0, 0.25, q.size), problem.lbx, problem.ubx)
    return problem, q, q0


@pytest.mark.parametrize("max_iter", [0, 1, 4, 9])
@pytest.mark.parametrize("name", ["nlopt-lbfgs", "nlopt-tnewton", "nlopt-bobyqa", "nlopt-auglag"])
def test_iterations_are_improvements_capped_by_max_iter(name, max_iter):
    problem, _, q0 = chain_case()
    r = solve(problem, name, {"max_iter": max_iter}, q0=q0)
    assert r.iterations == max_iter and r.status == Status.MAX_ITER
    assert len(r.history) == max_iter + 1
    assert np.all(np.diff(r.history.objective) < 0)  # each iteration improves on the last
    assert np.isclose(r.history.objective[0], float(problem.f_fn(q0, problem.p0)))
    assert r.n_f >= max_iter + 1


def test_gradient_counts():
    problem, _, q0 = chain_case()
    r = solve(problem, "nlopt-lbfgs", q0=q0)
    assert r.success and r.n_f == r.n_grad > 0
    r = solve(problem, "nlopt-bobyqa", q0=q0)
    assert r.n_f > 0 and r.n_grad == 0


def test_unlimited_joints_pass_as_infinite_bounds_except_for_mlsl():
    fig = chain(5, limit=math.inf)
    assert np.all(np.isinf(fig.lower))
    goals, q = random_reachable_goals(fig, ["pose:tip"], 32, q=np.linspace(-2.5, 2.5, 5))
    problem = build_problem(fig, goals)
    q0 = q + 0.3
    st = resolve_settings(get_solver("nlopt-lbfgs"), {})
    plan = get_solver("nlopt-lbfgs")().prepare(problem, st)
    assert np.all(np.isinf(plan.lower)) and np.all(np.isinf(plan.upper))
    plan = get_solver("nlopt-mlsl")().prepare(
        problem, resolve_settings(get_solver("nlopt-mlsl"), {})
    )
    assert np.allclose(plan.lower, -math.pi) and np.allclose(plan.upper, math.pi)
    for name in ("nlopt-lbfgs", "nlopt-slsqp"):
        r = solve(problem, name, q0=q0)
        assert r.success, (name, r.status, r.goal_errors)


@pytest.mark.parametrize("name", ["nlopt-mma", "nlopt-ccsaq", "nlopt-slsqp", "nlopt-auglag"])
def test_inequality_constraint_of_a_hard_half_space_holds(name):
    fig = chain(7)
    goals, q = random_reachable_goals(fig, ["pose:tip", "halfspace:mid"], 33)
    problem = build_problem(fig, goals[:1], constraints=goals[1:])
    q0 = np.clip(q + np.random.default_rng(1).normal(0, 0.25, q.size), problem.lbx, problem.ubx)
    r = solve(problem, name, {"max_iter": 3000}, q0=q0)
    assert r.success, (name, r.status, r.raw_status)
    half = goals[1]
    p_mid = kinematics(fig).pose(r.q, "mid")[:3, 3]
    assert (p_mid - np.asarray(half.point)) @ np.asarray(half.normal) <= 1e-6


def test_refusals_name_the_rows_and_the_alternatives():
    fig = chain(7)
    goals, _ = random_reachable_goals(fig, ["pose:tip"], 34)
    lin = LinearConstraints.equal_coordinates(fig, [["j1", "j3"]])
    problem = build_problem(fig, goals, linear=lin)
    r = solve(problem, "nlopt-mma")
    assert r.status == Status.REFUSED
    assert "equality rows" in r.message and "'j1 = j3'" in r.message and "nlopt-slsqp" in r.message
    r = solve(problem, "nlopt-lbfgs")
    assert r.status == Status.REFUSED
    assert "1 linear constraint rows" in r.message and "nlopt-auglag" in r.message
    assert "nlopt-lbfgs" not in r.message.splitlines()[0].split("Use one")[1]


def test_unknown_local_optimiser_lists_the_valid_ones():
    problem, _, _ = chain_case()
    with pytest.raises(SolverError, match="unknown local 'LD_NEWTON'.*'LD_LBFGS'.*'LN_COBYLA'"):
        solve(problem, "nlopt-auglag", {"local": "LD_NEWTON"})  # bad input: refused before solving
    with pytest.raises(SolverError, match="did you mean 'LD_LBFGS'"):
        solve(problem, "nlopt-auglag", {"local": "LD_LBGFS"})


def test_time_limit_is_nlopt_maxtime():
    fig = humanoid()
    goals, _ = random_reachable_goals(fig, ["pose:left_hand", "pose:right_hand"], 35)
    problem = build_problem(fig, goals)
    r = solve(problem, "nlopt-cobyla", {"time_limit": 0.05, "max_iter": 100000, "maxeval": 10**6})
    assert r.status == Status.TIME_LIMIT and r.raw_status == "MAXTIME_REACHED"
    assert r.solve_time < 0.5


@pytest.mark.parametrize(
    ("exc", "raw", "status"),
    [
        (RuntimeError("nlopt failure"), "FAILURE", Status.ERROR),
        (nlopt.RoundoffLimited(), "ROUNDOFF_LIMITED", Status.LOCAL_MINIMUM),
    ],
)
def test_nlopt_exceptions_map_to_a_status_and_return_the_best_point(monkeypatch, exc, raw, status):
    problem, _, q0 = chain_case()
    real = nlopt.opt.optimize

    def optimize_then_fail(self, x0):
        real(self, x0)  # a full run, then the exception NLopt would raise
        raise exc

    monkeypatch.setattr(nlopt.opt, "optimize", optimize_then_fail)
    r = solve(problem, "nlopt-lbfgs", q0=q0)
    assert r.raw_status == raw
    assert r.success  # the best point seen is returned and judged
    monkeypatch.undo()
    ref = solve(problem, "nlopt-lbfgs", q0=q0)
    assert np.allclose(r.q, ref.q)
    r = solve(problem, "nlopt-lbfgs", {"max_iter": 3}, q0=q0)
    assert r.status == Status.MAX_ITER
    monkeypatch.setattr(nlopt.opt, "optimize", lambda self, x0: (_ for _ in ()).throw(exc))
    r = solve(problem, "nlopt-lbfgs", q0=q0)
    assert r.raw_status == raw and not r.success and np.allclose(r.q, q0)
    assert r.status == status
