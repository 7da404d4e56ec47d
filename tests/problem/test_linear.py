"""Linear constraints lb ≤ Aθ ≤ ub: rows by coordinate name, equal coordinates, violation, and an
infeasible set named row by row before anything is solved."""

from __future__ import annotations

import numpy as np
import pytest
from problem_helpers import ipopt

from nlpik.errors import ProblemError
from nlpik.goals import PositionGoal
from nlpik.problem import LinearConstraints, build_problem


def test_rows_by_coordinate_name(human):
    rows = [
        {
            "coeffs": {"lower_lumbar[0]": 1.0, "upper_lumbar[0]": -1.0},
            "eq": 0.0,
            "name": "lumbar flexion",
        },
        {"coeffs": {"left_elbow": 2.0, "right_elbow": 1.0}, "lb": -1.0},
        {"coeffs": {"neck[2]": 1.0}, "lb": -0.2, "ub": 0.3},
    ]
    lin = LinearConstraints.from_rows(human, rows)
    assert lin.A.shape == (3, human.dof) and lin.m == 3
    i = human.dof_index
    expected = np.zeros((3, human.dof))
    expected[0, i["lower_lumbar[0]"]], expected[0, i["upper_lumbar[0]"]] = 1.0, -1.0
    expected[1, i["left_elbow"]], expected[1, i["right_elbow"]] = 2.0, 1.0
    expected[2, i["neck[2]"]] = 1.0
    np.testing.assert_array_equal(lin.A, expected)
    np.testing.assert_array_equal(lin.lb, [0.0, -1.0, -0.2])
    np.testing.assert_array_equal(lin.ub, [0.0, np.inf, 0.3])  # a missing bound is unbounded
    assert lin.names == ("lumbar flexion", "row 1", "row 2")
    # the coordinates sit where the figure's joint slices say
    assert i["upper_lumbar[0]"] == human.dof_slice("upper_lumbar").start


def test_equal_coordinates_ties_consecutive_pairs(human):
    spine = ["lower_lumbar[2]", "upper_lumbar[2]", "lower_thoracic[2]", "upper_thoracic[2]"]
    lin = LinearConstraints.equal_coordinates(human, [spine, ["left_knee", "right_knee"]])
    assert lin.m == 4 and lin.names == (
        "lower_lumbar[2] = upper_lumbar[2]",
        "upper_lumbar[2] = lower_thoracic[2]",
        "lower_thoracic[2] = upper_thoracic[2]",
        "left_knee = right_knee",
    )
    np.testing.assert_array_equal(lin.lb, 0.0)
    np.testing.assert_array_equal(lin.ub, 0.0)
    q = human.random_q(1)
    for row, (a, b) in zip(
        lin.A,
        [
            (spine[0], spine[1]),
            (spine[1], spine[2]),
            (spine[2], spine[3]),
            ("left_knee", "right_knee"),
        ],
        strict=True,
    ):
        assert row @ q == pytest.approx(q[human.dof_index[a]] - q[human.dof_index[b]], abs=1e-15)
    twist = [human.dof_index[n] for n in spine]
    knees = [human.dof_index["left_knee"], human.dof_index["right_knee"]]
    expected = max(np.max(np.abs(np.diff(q[twist]))), abs(q[knees[0]] - q[knees[1]]))
    assert lin.violation(q) == pytest.approx(expected, rel=1e-12)
    q[twist] = 0.05
    q[knees] = 0.5
    assert lin.violation(q) == 0.0


def test_violation_is_the_largest_excess_over_either_bound():
    A = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, -1.0]])
    lin = LinearConstraints(A, [-1.0, -np.inf, 0.0], [1.0, 0.5, 0.0])
    assert lin.violation(np.array([0.5, 0.0])) == 0.0
    # row 1: 1.25 > 0.5 by 0.75, row 0 by 0.25
    assert lin.violation(np.array([1.25, 0.0])) == pytest.approx(0.75)
    assert lin.violation(np.array([-3.0, 0.0])) == pytest.approx(2.0)  # row 0: −3 < −1
    # row 2: −0.4 < 0 (an equality)
    assert lin.violation(np.array([0.0, 0.4])) == pytest.approx(0.4)


def test_infeasible_row_against_the_joint_limits_is_named(chain5):
    lin = LinearConstraints.from_rows(
        chain5,
        [
            {"coeffs": {"j1": 1.0}, "eq": 0.0, "name": "free"},
            {"coeffs": {"j0": 1.0}, "lb": 3.0, "name": "too far"},
        ],
    )
    with pytest.raises(
        ProblemError,
        match=r"infeasible within the joint limits \(violated by 0\.4 in all\); "
        r"conflicting rows: too far; with the joint limits j0 upper$",
    ):
        build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0))], linear=lin)
    # without the limits the same rows can hold
    problem = build_problem(chain5, [PositionGoal("tip", (0.5, 0, 0))], linear=lin, limits=False)
    assert problem.n_g == 2


def test_every_row_of_a_conflict_is_named(chain5):
    rows = [
        {"coeffs": {"j0": 1.0, "j1": 1.0}, "lb": 1.0, "name": "sum at least 1"},
        {"coeffs": {"j2": 1.0}, "eq": 0.3, "name": "unrelated"},
        {"coeffs": {"j0": 1.0, "j1": 1.0}, "ub": 0.0, "name": "sum at most 0"},
    ]
    with pytest.raises(
        ProblemError,
        match=r"violated by 1 in all\); conflicting rows: sum at least 1, sum at most 0$",
    ):
        LinearConstraints.from_rows(chain5, rows).check_feasible(
            chain5.lower, chain5.upper, names=chain5.dof_names
        )
    # a cycle of equalities that cannot close: all three named
    cycle = [
        {"coeffs": {"j0": 1, "j1": -1}, "eq": 0, "name": "a"},
        {"coeffs": {"j1": 1, "j2": -1}, "eq": 0, "name": "b"},
        {"coeffs": {"j0": 1, "j2": -1}, "eq": 0.5, "name": "c"},
        {"coeffs": {"j4": 1}, "ub": 1.0, "name": "d"},
    ]
    with pytest.raises(ProblemError, match=r"conflicting rows: a, b, c$"):
        LinearConstraints.from_rows(chain5, cycle).check_feasible(chain5.lower, chain5.upper)


def test_feasible_rows_pass_and_the_solver_keeps_them(chain5):
    lin = LinearConstraints.from_rows(
        chain5,
        [
            {"coeffs": {"j0": 1.0, "j2": -1.0}, "eq": 0.0},
            {"coeffs": {"j1": 1.0, "j3": 1.0}, "lb": -0.5, "ub": 0.5},
        ],
    )
    problem = build_problem(chain5, [PositionGoal("tip", (0.2, 0.5, 0.3))], linear=lin)
    assert problem.linear_rows == slice(0, 2) and problem.n_g == 2
    np.testing.assert_array_equal(problem.lbg, [0.0, -0.5])
    np.testing.assert_array_equal(problem.ubg, [0.0, 0.5])
    q = chain5.random_q(2)
    np.testing.assert_allclose(
        np.asarray(problem.g_fn(q, problem.p0)).ravel(), lin.A @ q, atol=1e-15
    )
    assert problem.violations(q)["linear"] == pytest.approx(lin.violation(q), rel=1e-12)
    x, _ = ipopt(problem, np.full(5, 0.1))
    assert x[0] == pytest.approx(x[2], abs=1e-8)
    assert -0.5 - 1e-8 <= x[1] + x[3] <= 0.5 + 1e-8


def test_linear_rows_follow_hard_goal_rows(chain5):
    lin = LinearConstraints.equal_coordinates(chain5, [["j0", "j1"]])
    problem = build_problem(chain5, [], [PositionGoal("tip", (0.5, 0.2, 0.0))], linear=lin)
    assert problem.linear_rows == slice(3, 4) and problem.blocks[0].g_slice == slice(0, 3)


@pytest.mark.parametrize(
    "make,message",
    [
        (
            lambda f: LinearConstraints.from_rows(f, [{"coeffs": {"j9": 1.0}, "lb": 0}]),
            r"row 0: unknown coordinate 'j9'; valid: 'j0', 'j1', 'j2', 'j3', 'j4'",
        ),
        (
            lambda f: LinearConstraints.from_rows(
                f, [{"coeffs": {"j0": 1.0}}, {"coeffs": {"j0": 1.0}, "lower": 0}]
            ),
            r"row 1: unknown key\(s\) \['lower'\]; valid: 'coeffs', 'lb', 'ub', 'eq', 'name'",
        ),
        (
            lambda f: LinearConstraints.from_rows(f, [{"coeffs": {"j0": 1.0}, "eq": 0, "ub": 1}]),
            r"row 0: give 'eq' or 'lb'/'ub', not both",
        ),
        (
            lambda f: LinearConstraints.from_rows(f, [{"coeffs": {"j0": "one"}}]),
            r"row 0: coefficient of 'j0' must be a number; got 'one'",
        ),
        (
            lambda f: LinearConstraints.from_rows(f, [{"coeffs": {"j0": 1}, "lb": "low"}]),
            r"row 0: bounds must be numbers",
        ),
        (
            lambda f: LinearConstraints.from_rows(
                f, [{"coeffs": {"j0": 1}, "lb": 1.0, "ub": 0.0, "name": "upside down"}]
            ),
            r"lb > ub in \['upside down'\]",
        ),
        (
            lambda f: LinearConstraints.equal_coordinates(f, [["j0", "j1", "j0"]]),
            r"equal_coordinates: group \['j0', 'j1', 'j0'\] names \['j0'\] more than once",
        ),
        (lambda f: LinearConstraints(np.array([[1.0, np.nan]]), 0, 1), r"A must be finite"),
        (lambda f: LinearConstraints(np.ones((1, 2)), np.nan, 1), r"lb and ub must not be NaN"),
        (
            lambda f: LinearConstraints(np.ones((2, 2)), 0, 1, names=("only one",)),
            r"1 names for 2 rows",
        ),
    ],
)
def test_malformed_linear_constraints_are_problem_errors(chain5, make, message):
    with pytest.raises(ProblemError, match=message):
        make(chain5)
