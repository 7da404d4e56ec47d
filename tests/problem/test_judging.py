"""The success test agrees with the constraints.

Hard goals within their tolerance are a norm, judged on both sides of the boundary; a problem built
without limits is judged without them.
"""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.goals import BoxRegionGoal, LineGoal, PoseGoal, PositionGoal, PostureGoal
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve

TOL = 1e-3  # the hard tolerance and the position tolerance alike
CTOL = 1e-6  # the constraint tolerance (default)
DIAGONAL = np.ones(3) / np.sqrt(3)


def _tip(fig, q):
    T = kinematics(fig).pose(q, "tip")
    return T[:3, :3], T[:3, 3]


@pytest.mark.parametrize(
    "distance, met",
    [
        (0.0, True),
        (TOL * (1 - 1e-9), True),  # just inside
        (TOL + 0.5 * CTOL, True),  # outside by less than the constraint tolerance
        (TOL + 2 * CTOL, False),  # outside by more
        # inside the old box of ±TOL per component (0.87·TOL each), not within TOL
        (1.5 * TOL, False),
    ],
)
def test_hard_position_within_tolerance_is_a_distance_on_both_sides_of_the_boundary(
    chain5, distance, met
):
    q = chain5.random_q(3)
    _, p = _tip(chain5, q)
    goal = PositionGoal("tip", tuple(p + distance * DIAGONAL))
    problem = build_problem(
        chain5, constraints=[goal], hard_tolerance=TOL, tolerances={"position": TOL}
    )
    errors, viol, success = problem.assess(q)
    assert errors[0]["position"] == pytest.approx(distance, abs=1e-15)
    # the row's violation is (d² − tol²)/(2 tol) beyond 0: d − tol to first order, in metres
    assert viol["hard"] == pytest.approx(
        max(0.0, (distance**2 - TOL**2) / (2 * TOL)), rel=1e-9, abs=1e-18
    )
    assert success is met and problem.met(q) == [met]


@pytest.mark.parametrize(
    "make",
    [
        lambda p, R, d: PoseGoal("tip", tuple(p + d * DIAGONAL), tuple(R[:, 0]), tuple(R[:, 1])),
        lambda p, R, d: LineGoal(
            "tip", tuple(p + d * DIAGONAL), tuple(np.cross(DIAGONAL, [0.0, 0.0, 1.0]))
        ),
        lambda p, R, d: BoxRegionGoal(
            "tip", tuple(p + d * DIAGONAL), tuple(p + d * DIAGONAL + 0.1)
        ),
    ],
)
def test_every_distance_goal_is_judged_by_its_norm(chain5, make):
    q = chain5.random_q(4)
    R, p = _tip(chain5, q)
    for d, met in ((0.999 * TOL, True), (1.2 * TOL, False)):
        problem = build_problem(chain5, constraints=[make(p, R, d)], hard_tolerance=TOL)
        assert problem.assess(q)[2] is met, d


def test_a_solve_on_the_boundary_of_a_hard_position_is_judged_met(chain7):
    # A posture goal (a preference, judged by no measure) pulls toward a pose whose tip is 5 cm
    # from the hard target: the solution sits on the sphere |r| = TOL, where a box constraint
    # would have let the error reach √3·TOL.
    kin = kinematics(chain7)
    q_away = chain7.random_q(5)
    away = kin.pose(q_away, "tip")[:3, 3]
    q_goal = q_away + 0.05 * (np.arange(7) % 2 - 0.5)
    target = kin.pose(q_goal, "tip")[:3, 3]
    assert np.linalg.norm(target - away) > 10 * TOL
    problem = build_problem(
        chain7,
        [PostureGoal(tuple(q_away), 1.0, 100.0)],
        constraints=[PositionGoal("tip", tuple(target))],
        hard_tolerance=TOL,
        tolerances={"position": TOL},
    )
    result = solve(problem, "ipopt", q0=q_goal)
    error = np.linalg.norm(kin.pose(result.q, "tip")[:3, 3] - target)
    assert error == pytest.approx(TOL, rel=1e-4)  # on the boundary
    assert result.success and result.violations["hard"] <= CTOL


def test_without_limits_success_ignores_the_figures_limits(chain5):
    # q beyond joint 0's upper limit meets the goal: judged a success only where limits are off
    q = chain5.rest.copy()
    q[0] = chain5.upper[0] + 0.3
    _, p = _tip(chain5, q)
    goals = [PositionGoal("tip", tuple(p))]
    unlimited = build_problem(chain5, goals, limits=False)
    limited = build_problem(chain5, goals)
    assert unlimited.assess(q)[1]["bounds"] == 0.0 and unlimited.success(q)
    assert limited.assess(q)[1]["bounds"] == pytest.approx(0.3) and not limited.success(q)
    # and a solve that needs to leave the limits succeeds only without them
    posture = PostureGoal(tuple(q), 1.0, 1.0)  # pull every joint to q
    free = solve(build_problem(chain5, [posture, *goals], limits=False), "ipopt")
    held = solve(build_problem(chain5, [posture, *goals]), "ipopt")
    assert free.success and free.q[0] > chain5.upper[0]
    assert held.q[0] <= chain5.upper[0] + CTOL


def test_errors_and_violations_of_many_iterates_recompute_fk_at_each(chain7):
    """goal_errors_many / violations_many at 30 joint vectors, some beyond the limits, against FK
    of each one and the limits read off the figure."""
    from scipy.spatial.transform import Rotation

    from nlpik.goals import OrientationGoal
    from nlpik.problem import LinearConstraints

    fig = chain7
    rng = np.random.default_rng(3)
    lo, hi = fig.lower, fig.upper
    Q = rng.uniform(lo - 0.3, hi + 0.3, size=(30, fig.dof))
    Rg = Rotation.random(random_state=3)
    target = rng.normal(size=3)
    goals = [
        PositionGoal("tip", tuple(target)),
        OrientationGoal("tip", tuple(Rg.as_matrix()[:, 0]), tuple(Rg.as_matrix()[:, 1])),
    ]
    names = fig.dof_names
    linear = LinearConstraints.from_rows(fig, [{"coeffs": {names[0]: 1.0}, "ub": 0.1}])
    hard = [PositionGoal("tip", tuple(target + 0.01))]
    pb = build_problem(fig, goals, constraints=hard, linear=linear, hard_tolerance=TOL)
    errs = pb.goal_errors_many(Q)
    viol = pb.violations_many(Q)
    for i, q in enumerate(Q):
        R, p = _tip(fig, q)
        assert errs[0]["position"][i] == pytest.approx(np.linalg.norm(p - target))
        assert errs[1]["orientation"][i] == pytest.approx(
            (Rg.inv() * Rotation.from_matrix(R)).magnitude()
        )
        assert errs[2]["position"][i] == pytest.approx(np.linalg.norm(p - target - 0.01))
        assert viol["bounds"][i] == pytest.approx(max(0.0, *(lo - q), *(q - hi)))
        assert viol["linear"][i] == pytest.approx(max(0.0, q[0] - 0.1))
        d = np.linalg.norm(p - target - 0.01)  # the hard row is (d² − tol²) / (2 tol) ≤ 0
        assert viol["hard"][i] == pytest.approx(max(0.0, (d * d - TOL * TOL) / (2 * TOL)))


def test_a_solve_history_holds_the_errors_of_its_iterates(chain7):
    """Each recorded iterate's position error (the larger of two goals') and bounds violation,
    from FK of the iterate."""
    fig = chain7
    a, b = _tip(fig, fig.random_q(8))[1], _tip(fig, fig.random_q(9))[1]
    pb = build_problem(fig, [PositionGoal("tip", tuple(a)), PositionGoal("tip", tuple(b))])
    r = solve(pb, "ipopt", {"history_q": True})
    h = r.history
    assert len(h) > 3
    for i, q in enumerate(h.q):
        p = _tip(fig, q)[1]
        want = max(np.linalg.norm(p - a), np.linalg.norm(p - b))
        assert h.errors["position"][i] == pytest.approx(want)
        assert h.violation[i] == pytest.approx(
            max(0.0, *(fig.lower - q), *(q - fig.upper)), abs=1e-15
        )


@pytest.mark.parametrize("side", ["below", "above"])
def test_the_bounds_violation_is_the_distance_past_either_limit(chain5, side):
    """One joint 0.2 past its lower or its upper limit, the others inside: violation 0.2, and the
    solve is judged unsuccessful for it."""
    fig = chain5
    pb = build_problem(fig, [PositionGoal("tip", tuple(_tip(fig, fig.rest)[1]))])
    q = (fig.lower + fig.upper) / 2
    q[2] = fig.lower[2] - 0.2 if side == "below" else fig.upper[2] + 0.2
    assert pb.violations(q)["bounds"] == pytest.approx(0.2)
    q_in = q.copy()
    q_in[2] = (fig.lower[2] + fig.upper[2]) / 2
    assert pb.violations(q_in)["bounds"] == 0.0
    errors, viol, ok = pb.assess(q)
    assert viol["bounds"] == pytest.approx(0.2) and not ok
