"""A tolerance asked for is the tolerance every back end stops on.

The errors are recomputed here from the returned joints: positions from the figure's FK, angles
between the target and reached rotations by ``scipy.spatial.transform``.  Back ends with their
own loop stop when the goals are met within the problem's tolerances; the NLP back ends tighten
their own convergence tolerance for goals asked more precisely than 1e-3.  Settings a back end
does not take are refused, one line each.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import ProblemError, SolverError
from nlpik.figure.builtin import chain, panda
from nlpik.goals import PoseGoal, PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import get_solver, solve

TIGHT = {"position": 1e-9, "orientation": 1e-9}


def _pose_cases():
    fig = panda()
    kin = kinematics(fig)
    rng = np.random.default_rng(4)
    out = []
    for _ in range(3):
        q = fig.random_q(rng)
        q0 = np.clip(q + rng.normal(scale=0.1, size=fig.dof), fig.lower, fig.upper)
        out.append((kin.pose(q, "panda_hand_tcp"), q0))
    return fig, kin, out


@pytest.mark.parametrize(
    "solver",
    ["auto", "fastpath", "dls", "zhao-badler", "restarts", "sqpmethod", "sqp-gauss-newton"],
)
def test_a_pose_asked_for_to_1e9_is_returned_within_it(solver):
    fig, kin, cases = _pose_cases()
    for T, q0 in cases:
        pr = build_problem(fig, [PoseGoal.from_matrix("panda_hand_tcp", T)], tolerances=TIGHT)
        res = solve(pr, solver, {"history": False, "time_limit": 5.0}, q0=q0)
        assert res.success, (solver, res.message)
        got = kin.pose(res.q, "panda_hand_tcp")
        assert np.linalg.norm(got[:3, 3] - T[:3, 3]) <= 1e-9
        turn = Rotation.from_matrix(T[:3, :3]).inv() * Rotation.from_matrix(got[:3, :3])
        assert turn.magnitude() <= 1e-9 * (1 + 1e-6)


@pytest.mark.parametrize("solver", ["ccd", "fabrik", "jacobian-transpose", "dls"])
def test_the_loops_stop_when_the_goal_is_met_and_not_before(solver):
    """A position asked for to 1e-9 is met to 1e-9; one asked for to 1e-2 stops at 1e-2, in fewer
    iterations (the loop stops on the tolerance, not on an objective threshold of its own)."""
    fig = chain(4, axes="zy")
    target = kinematics(fig).pose(np.array([0.3, -0.5, 0.4, 0.2]), "tip")[:3, 3]
    runs = {}
    for tol in (1e-2, 1e-9):
        pr = build_problem(fig, [PositionGoal("tip", tuple(target))], tolerances={"position": tol})
        res = solve(pr, solver, {"history": False, "max_iter": 100_000, "time_limit": 10.0})
        err = np.linalg.norm(kinematics(fig).pose(res.q, "tip")[:3, 3] - target)
        assert res.success and err <= tol, (solver, tol, res.message)
        assert res.raw_status == "goals met within the tolerances"
        runs[tol] = res.iterations
    assert runs[1e-2] < runs[1e-9]


@pytest.mark.parametrize("bad", [0, -1e-3, float("nan"), "tight", True])
def test_a_tolerance_that_is_not_a_positive_number_is_refused_naming_it(bad):
    with pytest.raises(ProblemError, match=r"tolerance 'position' must be a number > 0 \[m\]"):
        build_problem(
            chain(2), [PositionGoal("tip", (0.5, 0.2, 0.0))], tolerances={"position": bad}
        )
    with pytest.raises(ProblemError, match="unknown tolerance 'positon'.*'position'"):
        build_problem(chain(2), [PositionGoal("tip", (0.5, 0.2, 0.0))], tolerances={"positon": 1})


def test_settings_a_back_end_does_not_take_are_refused():
    pr = build_problem(chain(3), [PositionGoal("tip", (0.5, 0.2, 0.0))])
    with pytest.raises(SolverError, match="'fastpath' does not take 'time_evals'"):
        solve(pr, "fastpath", {"time_evals": True})
    with pytest.raises(SolverError, match="'restarts' does not take 'tol'.*inner_settings"):
        solve(pr, "restarts", {"tol": 1e-12})
    assert get_solver("auto").stops and get_solver("fastpath").stops  # nlpik solvers NAME


def test_auto_passes_tol_to_the_back_end_it_chooses():
    pr = build_problem(chain(3), [PositionGoal("tip", (0.5, 0.2, 0.0))])
    res = solve(pr, "auto", {"history": False, "tol": 1e-3})
    assert res.settings["chosen_settings"]["tol"] == 1e-3
    res = solve(pr, "auto", {"history": False})
    assert res.settings["chosen_settings"]["tol"] == get_solver("fastpath").settings["tol"]
