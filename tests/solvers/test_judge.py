"""The judge overrules a back end's own success: success is decided on recomputed FK only, and a
back end that claims convergence where the goals are not met comes back success = False with the
status and the message saying why."""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from nlpik.figure.builtin import chain
from nlpik.goals import PositionGoal, random_reachable_goals, unreachable_goals
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import Status, solve
from nlpik.solvers.base import _REGISTRY, Solver, register
from nlpik.solvers.result import RawResult


class ClaimsSuccess(Solver):
    """Returns the start point (or ``wrong``) and says it converged."""

    name = "test-claims-success"
    family = "test"
    wrong: np.ndarray | None = None

    def run(self, problem, prepared, q0, p, settings, recorder):
        q = q0 if ClaimsSuccess.wrong is None else ClaimsSuccess.wrong
        return RawResult(
            np.array(q, dtype=float), Status.SUCCESS, "CONVERGED", iterations=3, message="CONVERGED"
        )


@pytest.fixture
def liar():
    register(ClaimsSuccess)
    yield ClaimsSuccess.name
    ClaimsSuccess.wrong = None
    _REGISTRY.pop(ClaimsSuccess.name, None)


def _position_error(figure, q, site, target) -> float:
    T = kinematics(figure).pose(q, site)  # the pose path, not the judge's site FK
    return float(np.linalg.norm(T[:3, 3] - np.asarray(target)))


def test_a_fake_success_with_wrong_joints_is_overruled(liar):
    fig = chain(7)
    goals, q_true = random_reachable_goals(fig, ["position:tip"], 21)
    problem = build_problem(fig, goals)
    ClaimsSuccess.wrong = q_true + 0.3
    r = solve(problem, liar)
    assert not r.success and r.status == Status.LOCAL_MINIMUM and r.raw_status == "CONVERGED"
    err = _position_error(fig, q_true + 0.3, "tip", goals[0].target)
    assert err > problem.tolerances["position"]
    m = re.search(
        r"reported success \(CONVERGED\) but the goals are not met: position:tip position error "
        r"([0-9.e+-]+) > ([0-9.e+-]+)",
        r.message,
    )
    assert m, r.message
    assert (
        float(m.group(1)) == pytest.approx(err, rel=2e-3)
        and float(m.group(2)) == problem.tolerances["position"]
    )
    ClaimsSuccess.wrong = q_true  # the right joints: the same claim is now upheld
    assert solve(problem, liar).success


def test_joints_outside_the_limits_are_overruled_even_when_the_goal_is_met(liar):
    fig = chain(3)
    q = np.array([0.2, 0.1, 0.0])
    q[0] = fig.joints[0].upper[0] + 0.5 if np.isfinite(fig.joints[0].upper[0]) else q[0]
    tip = kinematics(fig).pose(q, "tip")[:3, 3]
    problem = build_problem(fig, [PositionGoal("tip", tuple(tip))])
    if not q[0] > problem.ubx[0]:
        pytest.skip("chain-3's first joint has no upper limit")
    ClaimsSuccess.wrong = q
    r = solve(problem, liar)
    assert not r.success and "bounds violation" in r.message


def test_an_unreachable_target_where_the_back_end_reports_convergence_is_not_a_success():
    fig = chain(7)
    goals = unreachable_goals(fig, ["position:tip"], 5, mode="beyond", factor=1.5)
    problem = build_problem(fig, goals)
    r = solve(problem, "ipopt", {"max_iter": 500})
    # it converged
    assert r.raw_status.startswith("Solve_Succeeded") or "Acceptable" in r.raw_status, r.raw_status
    assert not r.success and r.status == Status.LOCAL_MINIMUM
    assert "reported success" in r.message and "position:tip position error" in r.message
    assert _position_error(fig, r.q, "tip", goals[0].target) > 0.1 * np.linalg.norm(goals[0].target)


@pytest.mark.parametrize("solver", ["ipopt", "fastpath", "dls"])
def test_the_objective_of_a_result_is_f_at_its_joints(solver):
    """Whether the back end reports f (ipopt, fastpath) or the judge evaluates it (dls), the
    result's objective is f at the returned joints, evaluated here apart from the problem."""
    fig = chain(8, axes="zy")
    pr = build_problem(fig, unreachable_goals(fig, ["pose:tip"], 3))
    res = solve(pr, solver, {"history": False})
    f = ca.Function("f", [pr.x, pr.p], [pr.f])
    assert res.objective > 1e-6  # out of reach: a nonzero residual is left
    assert res.objective == pytest.approx(float(f(res.q, pr.p0)), rel=1e-9)
