"""``auto``: what it chooses, that the choice is recorded, that the result is right (FK
recomputed here) and that ``time_limit`` bounds the whole solve.
"""

from __future__ import annotations

import numpy as np

from nlpik.figure.builtin import chain
from nlpik.goals import PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.solvers import solve
from nlpik.solvers.auto import choose

FIG = chain(4, axes="zy")
TARGET = (0.5, 0.3, 0.2)


def _tip(q):
    return kinematics(FIG).pose(q, "tip")[:3, 3]


def test_soft_goals_go_to_the_fast_path():
    pr = build_problem(FIG, [PositionGoal("tip", TARGET)])
    assert choose(pr)[0] == "fastpath"
    res = solve(pr, settings={"history": False})  # auto is the default
    assert res.solver == "auto" and res.success
    assert res.raw_status.startswith("fastpath/") and res.message.startswith("auto: fastpath")
    assert res.settings["chosen"] == "fastpath"
    assert np.linalg.norm(_tip(res.q) - TARGET) <= 1e-3


def test_hard_goals_and_linear_rows_go_to_ipopt():
    hard = build_problem(FIG, [], constraints=[PositionGoal("tip", TARGET)])
    res = solve(hard, "auto", {"history": False, "time_limit": 2.0})
    assert res.settings["chosen"] == "ipopt" and res.raw_status.startswith("ipopt/")
    assert res.success and np.linalg.norm(_tip(res.q) - TARGET) <= 1e-3
    lin = LinearConstraints(np.array([[1.0, 0.0, -1.0, 0.0]]), np.zeros(1), np.zeros(1), ("j0=j2",))
    pr = build_problem(FIG, [PositionGoal("tip", TARGET)], linear=lin)
    assert choose(pr) == ("nlp", "1 linear rows")
    res = solve(pr, "auto", {"history": False, "time_limit": 2.0})
    assert res.settings["chosen"] == "ipopt"
    assert abs(res.q[0] - res.q[2]) <= 1e-6


def test_time_limit_is_the_budget_of_the_whole_solve():
    # out of reach, with the local-minimum rule off: only the budget ends the restarts
    far = build_problem(FIG, [PositionGoal("tip", (3.0, 0.0, 0.0))])
    never = {"local_repeats": 0, "patience": 0}
    res = solve(far, "auto", {"history": False, "time_limit": 0.05, "fast_settings": never})
    assert not res.success
    assert 0.05 <= res.solve_time < 0.05 + 0.05
    assert "restarts" in res.message and res.status.value == "time_limit"
    res = solve(far, "auto", {"history": False, "time_limit": 0.05, "restarts": False})
    assert "1 attempts" in res.message and res.solve_time < 0.05


def test_drag_and_ik_motion_default_to_auto():
    """A drag session and an IK motion made without naming a back end run auto (the fastest
    warm-started back end of reports/direct_manipulation), and follow their goals."""
    from nlpik.motion.ik_motion import GoalTrack, goals_per_frame, solve_motion
    from nlpik.motion.paths import motion_path
    from nlpik.motion.trajectory import frame_times, path_motion
    from nlpik.motion.velocity import velocity_curve
    from nlpik.viz.drag import DRAG_SOLVERS, DragSession

    session = DragSession(FIG, [PositionGoal("tip", TARGET)])
    session.resolve()
    assert session.solver == "auto" and DRAG_SOLVERS[0] == "auto"
    assert session.last.solver == "auto" and session.last.success
    assert np.linalg.norm(_tip(session.q) - TARGET) <= 1e-3
    path = motion_path("catmull-rom", [[0.0, 0, 0], [-0.05, 0.1, 0.05], [-0.1, 0.15, 0.1]])
    m = path_motion(path, velocity_curve("sine"), 1.0)
    tracks = [GoalTrack("tip", "path", "position", "tip", motion=m, origin="start")]
    soft, hard = goals_per_frame(FIG, tracks, frame_times(1.0, 5), FIG.rest)
    seen = []
    res = solve_motion(FIG, soft, hard, FIG.rest, progress=lambda k, r: seen.append(r.solver))
    assert res.diagnostics["ok"].all() and set(seen) == {"auto"}
