"""CasADi SQP back ends and fatrop: the Gauss–Newton Hessian against finite differences, the
wall-clock stop through the iteration callback, settings validation, the trust-region start
projection and hard-goal refusal, fatrop's two-point history."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from nlpik.errors import SolverError
from nlpik.figure.builtin import chain, humanoid
from nlpik.goals import random_reachable_goals
from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import Status, solve
from nlpik.solvers.sqp import QP_SOLVERS, gauss_newton_hessian


@functools.cache
def chain_problem():
    fig = chain(7)
    goals, q = random_reachable_goals(fig, ["pose:tip", "position:mid"], 21)
    return build_problem(fig, goals[:1], constraints=goals[1:]), q


@functools.cache
def humanoid_problem():
    fig = humanoid()
    goals, q = random_reachable_goals(
        fig, ["pose:left_hand", "pose:right_hand", "position:left_foot"], 22
    )
    return build_problem(fig, goals), q


def test_gauss_newton_hessian_is_damped_jtj_by_finite_differences():
    problem, q_true = chain_problem()
    rng = np.random.default_rng(0)
    q = q_true + rng.normal(0, 0.3, q_true.size)
    p = problem.p0
    damping, floor = 0.3, 1e-4
    H_fn = gauss_newton_hessian(problem, damping, floor)
    r_fn = problem.residual_fn
    r0 = np.asarray(r_fn(q, p)[0]).ravel()
    h = 1e-6
    J = np.column_stack(
        [
            (np.asarray(r_fn(q + h * e, p)[0]).ravel() - np.asarray(r_fn(q - h * e, p)[0]).ravel())
            / (2 * h)
            for e in np.eye(q.size)
        ]
    )
    f = float(r0 @ r0)
    lam_f = 0.7
    expected = lam_f * (2 * J.T @ J + (floor + damping * f) * np.eye(q.size))
    # constraint curvature: Hessian of lam_g . g by central differences of its gradient
    lam_g = rng.normal(size=problem.n_g)

    def grad_lg(x):
        Jg = np.asarray(problem.jac_g_fn(x, p)[1])
        return Jg.T @ lam_g

    Hg = np.column_stack(
        [(grad_lg(q + h * e) - grad_lg(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    )
    H = np.asarray(H_fn(q, p, lam_f, lam_g))
    assert np.allclose(H, expected + Hg, atol=1e-5, rtol=1e-5)
    assert np.allclose(H, H.T)


def test_gauss_newton_solves_a_hard_goal_exactly():
    problem, q_true = chain_problem()
    q0 = np.clip(
        q_true + np.random.default_rng(1).normal(0, 0.2, q_true.size), problem.lbx, problem.ubx
    )
    r = solve(problem, "sqp-gauss-newton", q0=q0)
    assert r.success
    assert r.violations["hard"] <= 1e-6


@pytest.mark.parametrize("name", ["sqp-gauss-newton", "sqpmethod", "sqp-trust-region", "sqp-lbfgs"])
def test_time_limit_stops_the_sqp_through_the_callback(name):
    problem, _ = humanoid_problem()
    rest = problem.figure.rest
    full = solve(problem, name, q0=rest)
    assert full.iterations >= 4
    # far below one iteration (each takes over a millisecond here): the first callback stops it
    r = solve(problem, name, {"time_limit": 1e-5}, q0=rest)
    assert r.status == Status.TIME_LIMIT and r.raw_status == "User_Requested_Stop"
    assert r.iterations <= 1 and len(r.history) <= 2
    assert r.solve_time < full.solve_time + 0.05


def test_unknown_qp_solver_hessian_and_convexify_list_the_valid_ones():
    problem, _ = humanoid_problem()
    with pytest.raises(SolverError, match="qrqp") as info:
        solve(problem, "sqp-gauss-newton", {"qpsol": "hpipm", "strict": True})
    assert all(repr(n) in str(info.value) for n in QP_SOLVERS)
    with pytest.raises(SolverError, match="gauss-newton"):
        solve(problem, "sqpmethod", {"hessian": "newton", "strict": True})
    with pytest.raises(SolverError, match="eigen-clip"):
        solve(problem, "sqpmethod", {"convexify": "clip", "strict": True})


@pytest.mark.parametrize("qpsol", ["osqp", "daqp", "proxqp", "highs"])
def test_other_qp_solvers_solve_the_humanoid(qpsol):
    problem, q_true = humanoid_problem()
    q0 = np.clip(
        q_true + np.random.default_rng(2).normal(0, 0.25, q_true.size), problem.lbx, problem.ubx
    )
    r = solve(problem, "sqp-gauss-newton", {"qpsol": qpsol}, q0=q0)
    assert r.success, (qpsol, r.status, r.goal_errors)


def test_trust_region_projects_an_infeasible_start_and_refuses_hard_goals():
    fig = chain(7)
    rng = np.random.default_rng(5)
    q = fig.random_q(rng)
    q[5] = q[1]
    goals, q = random_reachable_goals(fig, ["pose:tip"], rng, q=q)
    lin = LinearConstraints.equal_coordinates(fig, [["j1", "j5"]])
    problem = build_problem(fig, goals, linear=lin)
    q0 = q.copy()
    q0[1] += 0.3  # off the row by 0.3 rad
    r = solve(problem, "sqp-trust-region", q0=q0)
    assert abs(r.q[1] - r.q[5]) <= 1e-9
    assert r.success
    assert r.n_f >= r.iterations > 0 and r.n_grad > 0
    hard, _ = chain_problem()
    r = solve(hard, "sqp-trust-region")
    assert (
        r.status == Status.REFUSED and "hard goals" in r.message and "sqp-gauss-newton" in r.message
    )


def test_fatrop_history_holds_the_start_and_the_end():
    problem, q_true = humanoid_problem()
    q0 = np.clip(
        q_true + np.random.default_rng(3).normal(0, 0.25, q_true.size), problem.lbx, problem.ubx
    )
    r = solve(problem, "fatrop", q0=q0)
    assert r.success and r.iterations > 2
    assert len(r.history) == 2
    assert np.isclose(r.history.objective[0], float(problem.f_fn(q0, problem.p0)))
    assert np.isclose(r.history.objective[-1], r.objective, rtol=1e-6, atol=1e-14)


@pytest.mark.parametrize("name", ["ipopt", "sqp-gauss-newton"])
def test_the_iteration_callback_records_each_iterate_with_its_objective(name):
    """Read from nlpsol's buffers: every recorded (x, f) agrees with f recomputed at that x, the
    first is near the start (IPOPT pushes it off the bounds) and the last is the answer."""
    problem, q_true = humanoid_problem()
    q0 = np.clip(
        q_true + np.random.default_rng(4).normal(0, 0.25, q_true.size), problem.lbx, problem.ubx
    )
    r = solve(problem, name, {"history_q": True}, q0=q0)
    h = r.history
    assert len(h) > 3
    assert np.max(np.abs(h.q[0] - q0)) < 0.05
    np.testing.assert_allclose(h.q[-1], r.q, atol=1e-12)
    f = [float(problem.f_fn(q, problem.p0)) for q in h.q]
    np.testing.assert_allclose(h.objective, f, rtol=1e-9, atol=1e-14)
