"""zhao-badler: the BFGS active-set method on linearly constrained problems, against answers
computed independently (water-filling KKT solution, scipy SLSQP), and on the humanoid."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq, minimize

from nlpik.errors import SolverError
from nlpik.figure.builtin import builtin_figure, chain
from nlpik.goals import PositionGoal, PostureGoal, random_reachable_goals
from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import solve

LIMIT = 1.0
REF = np.array([0.9, -0.2, 0.5, 0.3, -0.6])
STIFF = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
A_ROW = np.array([1.0, 1.0, -1.0, 2.0, 1.0])


def waterfill(ref, k, a, b, lo, hi) -> np.ndarray:
    """argmin Σ kᵢ(θᵢ − refᵢ)² s.t. aᵀθ = b, lo ≤ θ ≤ hi: θ(μ) = clip(ref + μ a/(2k)),
    aᵀθ(μ) = b."""

    def theta(mu):
        return np.clip(ref + mu * a / (2 * k), lo, hi)

    mu = brentq(lambda mu: a @ theta(mu) - b, -1e3, 1e3, xtol=1e-14)
    return theta(mu)


@pytest.fixture(scope="module")
def fig5():
    return chain(5, limit=LIMIT)


def posture_problem(fig, linear):
    return build_problem(fig, [PostureGoal(tuple(REF), tuple(STIFF))], linear=linear)


def test_posture_qp_with_equality_matches_the_waterfilling_solution(fig5):
    b = 2.5  # forces coordinates onto their limits at the solution
    lin = LinearConstraints(A_ROW[None, :], [b], [b])
    pr = posture_problem(fig5, lin)
    expected = waterfill(REF, STIFF, A_ROW, b, -LIMIT, LIMIT)
    assert np.sum(np.isclose(np.abs(expected), LIMIT)) >= 1  # some bound is active at the answer
    r = solve(pr, "zhao-badler", {"tol": 0.0})
    np.testing.assert_allclose(r.q, expected, atol=1e-8)
    assert abs(A_ROW @ r.q - b) < 1e-12
    assert r.raw_status.startswith("KKT")


def test_active_set_releases_bounds_from_a_vertex_start(fig5):
    b = 0.4
    lin = LinearConstraints(A_ROW[None, :], [b], [b])
    pr = posture_problem(fig5, lin)
    expected = waterfill(REF, STIFF, A_ROW, b, -LIMIT, LIMIT)
    # a vertex of {limits, Aθ = b}: four coordinates on their limits, the fifth solves the row
    q0 = np.array([LIMIT, -LIMIT, -LIMIT, 0.0, -LIMIT])
    q0[3] = (b - A_ROW @ q0) / A_ROW[3]
    assert abs(q0[3]) <= LIMIT and abs(A_ROW @ q0 - b) < 1e-14
    at_bound = np.isclose(np.abs(expected), LIMIT)
    assert at_bound.sum() < 4  # the answer has fewer limits active than the start: some must go
    r = solve(pr, "zhao-badler", {"tol": 0.0}, q0=q0)
    np.testing.assert_allclose(r.q, expected, atol=1e-8)
    active = r.history.extra["active"]
    assert active[0] == 5  # four limits + the equality
    assert active[-1] == 1 + at_bound.sum()
    assert np.any(np.diff(active) < 0)  # rows were released on the way
    assert np.nanmax(r.history.violation) <= 1e-9


def test_inequality_rows_match_slsqp(fig5):
    lin = LinearConstraints(
        np.array([A_ROW, [1.0, -1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 1.0, 1.0, 0.0]]),
        [1.0, -np.inf, -0.5],
        [1.0, 0.2, 0.3],
    )
    pr = posture_problem(fig5, lin)
    cons = [
        {"type": "eq", "fun": lambda x: A_ROW @ x - 1.0},
        {"type": "ineq", "fun": lambda x: 0.2 - (x[0] - x[1] + x[4])},
        {"type": "ineq", "fun": lambda x: x[1] + x[2] + x[3] + 0.5},
        {"type": "ineq", "fun": lambda x: 0.3 - (x[1] + x[2] + x[3])},
    ]
    ref = minimize(
        lambda x: STIFF @ (x - REF) ** 2,
        np.zeros(5),
        jac=lambda x: 2 * STIFF * (x - REF),
        method="SLSQP",
        bounds=[(-LIMIT, LIMIT)] * 5,
        constraints=cons,
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert ref.success
    r = solve(pr, "zhao-badler", {"tol": 0.0}, q0=np.full(5, -0.9))
    np.testing.assert_allclose(r.q, ref.x, atol=1e-6)
    assert lin.violation(r.q) <= 1e-12
    assert np.nanmax(r.history.violation) <= 1e-9


def test_infeasible_start_is_projected_onto_the_linear_rows(fig5):
    b = 0.4
    lin = LinearConstraints(A_ROW[None, :], [b], [b])
    pr = posture_problem(fig5, lin)
    r = solve(pr, "zhao-badler", {"max_iter": 0}, q0=np.full(5, 0.8))  # Aθ = 2.4 ≠ b
    assert abs(A_ROW @ r.q - b) < 1e-9
    # the projection is the nearest feasible point: compare with the closed form for one row
    expected = waterfill(np.full(5, 0.8), np.ones(5), A_ROW, b, -LIMIT, LIMIT)
    np.testing.assert_allclose(r.q, expected, atol=1e-7)


@pytest.fixture(scope="module")
def humanoid():
    return builtin_figure("humanoid")


FIVE_POSES = ["pose:left_hand", "pose:right_hand", "pose:left_foot", "pose:right_foot", "pose:eyes"]


def test_humanoid_five_pose_goals_from_rest_with_spine_coupling(humanoid):
    goals, _ = random_reachable_goals(humanoid, FIVE_POSES, 2)
    lin = LinearConstraints.equal_coordinates(
        humanoid,
        [
            ["lower_lumbar[0]", "upper_lumbar[0]", "lower_thoracic[0]"],
            ["lower_lumbar[2]", "upper_lumbar[2]"],
        ],
    )
    pr = build_problem(humanoid, goals, linear=lin)
    r = solve(pr, "zhao-badler")
    assert r.success, r.message
    assert r.max_error("position") < 1e-3 and r.max_error("orientation") < 1e-2
    assert lin.violation(r.q) <= 1e-12
    v = r.history.violation
    assert len(v) == r.iterations + 1 and np.nanmax(v) <= 1e-9
    assert np.all(np.diff(r.history.objective) <= 1e-15)  # a descent method: f never rises


def test_time_limit_and_iteration_cap_are_honoured(humanoid):
    goals, _ = random_reachable_goals(humanoid, FIVE_POSES, 3)
    pr = build_problem(humanoid, goals)
    r = solve(pr, "zhao-badler", {"max_iter": 7})
    assert r.iterations == 7 and not r.success
    r = solve(pr, "zhao-badler", {"time_limit": 0.01, "max_iter": 100000})
    assert r.status.value == "time_limit" and r.solve_time < 0.5


def test_warm_start_at_the_solution_stops_at_once(fig5):
    goals, _ = random_reachable_goals(fig5, ["pose:tip"], 1)
    pr = build_problem(fig5, goals)
    r = solve(pr, "zhao-badler")
    assert r.success
    again = solve(pr, "zhao-badler", q0=r.q)
    assert again.iterations <= 1 and again.success


def test_hard_goals_are_refused_with_the_alternatives(fig5):
    pr = build_problem(
        fig5, [PostureGoal(tuple(REF))], constraints=[PositionGoal("tip", (0.5, 0.2, 0.0))]
    )
    with pytest.raises(SolverError, match="hard goals.*'ipopt'"):
        solve(pr, "zhao-badler", {"strict": True})
