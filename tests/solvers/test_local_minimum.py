"""Goals that cannot be met: the restarting back ends stop at the best compromise, as a local
minimum, long before their time limit.

The compromises have closed forms: a chain of reach L pulled to a point at distance d > L ends
straight towards it, (d − L)² from it; one tip pulled to two points A and B ends at their
midpoint, with f = |A − B|²/2.  The time limit stays the backstop.
"""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.figure.builtin import chain
from nlpik.goals import PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve
from nlpik.solvers.result import Status

FIG = chain(5, axes="zy")  # reach 1 m from the origin, the first link turning in the xy plane
FAR = np.array([1.2, 2.0, 0.0])  # 2.33 m away in the plane of the first (yaw) joint
A, B = np.array([0.3, 0.5, 0.2]), np.array([0.6, -0.1, 0.3])


def _tip(q):
    return kinematics(FIG).pose(q, "tip")[:3, 3]


@pytest.mark.parametrize(
    ("solver", "settings"),
    [
        ("auto", {}),
        ("fastpath", {}),
        ("restarts", {"inner": "ipopt", "inner_settings": {"max_iter": 200}}),
    ],
)
def test_a_target_out_of_reach_ends_at_a_local_minimum_straight_towards_it(solver, settings):
    pr = build_problem(FIG, [PositionGoal("tip", tuple(FAR))])
    res = solve(pr, solver, {"history": False, "time_limit": 5.0, **settings})
    assert res.status == Status.LOCAL_MINIMUM and "local_minimum" in res.raw_status
    assert res.solve_time < 0.5  # a tenth of the budget
    d = np.linalg.norm(FAR)
    assert res.objective == pytest.approx((d - 1.0) ** 2, rel=1e-6)
    tip = _tip(res.q)
    assert np.linalg.norm(tip) == pytest.approx(1.0, abs=1e-6)  # stretched
    np.testing.assert_allclose(tip / np.linalg.norm(tip), FAR / d, atol=1e-5)  # towards it


@pytest.mark.parametrize("solver", ["auto", "fastpath"])
def test_two_targets_for_one_tip_end_at_their_midpoint(solver):
    pr = build_problem(FIG, [PositionGoal("tip", tuple(A)), PositionGoal("tip", tuple(B))])
    res = solve(pr, solver, {"history": False, "time_limit": 5.0})
    assert res.status == Status.LOCAL_MINIMUM and res.solve_time < 0.5
    assert res.objective == pytest.approx(np.sum((A - B) ** 2) / 2, rel=1e-6)
    np.testing.assert_allclose(_tip(res.q), (A + B) / 2, atol=1e-6)


def test_with_the_rule_off_the_time_limit_ends_the_search():
    pr = build_problem(FIG, [PositionGoal("tip", tuple(FAR))])
    never = {"local_repeats": 0, "patience": 0, "history": False, "time_limit": 0.05}
    res = solve(pr, "fastpath", never)
    assert res.status == Status.TIME_LIMIT and res.solve_time >= 0.05


def test_a_reachable_target_still_succeeds():
    goals = [PositionGoal("tip", tuple(_tip(np.array([0.3, -0.4, 0.5, 0.2, -0.6]))))]
    res = solve(build_problem(FIG, goals), "auto", {"history": False})
    assert res.success and res.status == Status.SUCCESS
