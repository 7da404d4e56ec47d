"""A drag re-solves from the pose the last drag left: consecutive drags of a few millimetres give
small joint jumps and meet the goal within a handful of iterations, as a 60 Hz drag needs."""

from __future__ import annotations

import numpy as np

from nlpik.figure import builtin_figure
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.drag import DragSession


def test_consecutive_small_drags_give_small_joint_jumps_within_five_iterations():
    fig = builtin_figure("chain-7")
    kin = kinematics(fig)
    start = np.array([0.45, 0.45, 0.3])
    # the back end stops on the tolerance asked for: 1e-5 m, within the 1e-4 m checked below
    goal = [PositionGoal("tip", tuple(start))]
    session = DragSession(fig, goal, solver="dls", budget=1.0, tolerances={"position": 1e-5})
    session.resolve()  # the first solve, with the back end's whole iteration budget
    session.settings = {"max_iter": 5}  # each drag event: 5 iterations from the current pose
    for k in range(1, 21):  # 20 steps of 4.5 mm
        point = start + k * np.array([0.0, -0.004, 0.002])
        before = session.q.copy()
        session.move_handle(0, point)
        P, _ = kin.sites(session.q)
        assert np.linalg.norm(P[fig.site_index["tip"]] - point) < 1e-4, k
        assert np.max(np.abs(session.q - before)) < 0.02, k  # [rad]: a 4.5 mm step
