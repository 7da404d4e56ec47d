"""Direct manipulation off screen: handle moves give poses that meet the moved goal (judged by
FK), keys switch hard/soft and back end, reset and save; the view's callbacks redraw.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from viz_helpers import SIZE

from nlpik.cli import main
from nlpik.figure import builtin_figure
from nlpik.goals import PoseGoal, PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.drag import DragSession
from nlpik.viz.goals import handle_point, with_handle
from nlpik.viz.image import Renderer
from nlpik.viz.viewer import DragView


def _tip(fig, q):
    P, _ = kinematics(fig).sites(q)
    return P[fig.site_index["tip"]]


def test_moving_a_handle_gives_a_pose_that_meets_the_goal():
    fig = builtin_figure("chain-7")
    session = DragSession(fig, [PositionGoal("tip", (0.6, 0.3, 0.2))], solver="dls", budget=0.5)
    session.resolve()
    for point in ((0.55, 0.35, 0.25), (0.5, 0.4, 0.3), (0.45, 0.45, 0.3)):  # a small drag
        result = session.move_handle(0, point)
        assert np.linalg.norm(_tip(fig, session.q) - point) < 1e-3, result.status
        np.testing.assert_allclose(handle_point(session.pairs[0][0]), point)


def test_the_view_callbacks_redraw_what_the_session_holds():
    fig = builtin_figure("chain-7")
    session = DragSession(
        fig,
        [PositionGoal("tip", (0.6, 0.3, 0.2)), PositionGoal("mid", (0.3, 0.1, 0.1))],
        budget=0.5,
    )
    session.resolve()
    with Renderer(fig, SIZE, session.pairs, poses=session.q) as r:
        view = DragView(session, r)
        view.redraw()
        before = r.image()
        view.on_handle((0.35, 0.45, 0.2), 0)
        after = r.image()
        assert (
            view.selected == 0 and np.linalg.norm(_tip(fig, session.q) - (0.35, 0.45, 0.2)) < 1e-3
        )
        assert np.any(before != after)
        assert "goal 2" in view.on_key("2") and view.selected == 1
        view.on_key("r")
        np.testing.assert_allclose(session.q, fig.rest)
        assert session.pairs[0][0].target == (0.6, 0.3, 0.2)


def test_a_hard_goal_switches_to_a_back_end_that_takes_it_and_is_still_met():
    fig = builtin_figure("chain-7")
    session = DragSession(fig, [PositionGoal("tip", (0.6, 0.3, 0.2))], solver="dls", budget=1.0)
    session.resolve()  # soft first: off the straight (singular) rest pose
    assert session.toggle_hard(0) is True
    assert session.solver != "dls" and "switched" in session.message
    session.move_handle(0, (0.55, 0.35, 0.2))
    assert np.linalg.norm(_tip(fig, session.q) - (0.55, 0.35, 0.2)) < 1e-3
    assert session.toggle_hard(0) is False
    before = session.solver
    assert session.next_solver() != before


def test_a_saved_pose_is_read_back_by_fk(tmp_path, capsys):
    fig = builtin_figure("chain-7")
    session = DragSession(fig, [PositionGoal("tip", (0.5, 0.4, 0.2))], budget=0.5)
    session.resolve()
    for suffix in (".toml", ".json"):
        path = session.save_pose(tmp_path / f"pose{suffix}")
        capsys.readouterr()
        assert main(["fk", "chain-7", "--q-file", str(path), "--json"]) == 0
        doc = json.loads(capsys.readouterr().out)
        np.testing.assert_allclose(doc["q"], session.q, rtol=0, atol=1e-15)
    # a pose saved for another figure is refused by name
    assert main(["fk", "chain-6", "--q-file", str(tmp_path / "pose.toml")]) == 2
    assert "dof_names do not match" in capsys.readouterr().err


def test_with_handle_moves_every_kind_rigidly():
    from nlpik.goals import (
        AimGoal,
        BoxRegionGoal,
        HalfSpaceGoal,
        LineGoal,
        OrientationGoal,
        PlaneGoal,
    )

    goals = [
        PositionGoal("tip", (1, 2, 3)),
        PoseGoal.from_quat("tip", (1, 2, 3), (1, 0, 0, 0)),
        AimGoal("tip", (1, 2, 3)),
        LineGoal("tip", (1, 2, 3), (0, 0, 1)),
        PlaneGoal("tip", (1, 2, 3), (0, 1, 0)),
        HalfSpaceGoal("tip", (1, 2, 3), (0, 1, 0)),
        BoxRegionGoal("tip", (0, 1, 2), (2, 3, 4)),
    ]
    for g in goals:
        moved = with_handle(g, (4, 5, 6))
        np.testing.assert_allclose(handle_point(moved), (4, 5, 6))
        assert type(moved) is type(g) and moved.structure() == g.structure()
    box = with_handle(goals[-1], (4, 5, 6))
    np.testing.assert_allclose(np.subtract(box.upper, box.lower), (2, 2, 2))
    assert handle_point(OrientationGoal.from_quat("tip", (1, 0, 0, 0))) is None


def test_drag_without_a_display_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["drag", "chain-7", "--goal", "position:tip:0.5,0.3,0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs a display" in err and len(err.splitlines()) == 1


def test_bad_drag_input_names_the_problem():
    from nlpik.errors import GoalError, SolverError

    fig = builtin_figure("chain-7")
    with pytest.raises(GoalError, match="at least one goal"):
        DragSession(fig, [])
    with pytest.raises(SolverError, match="unknown solver"):
        DragSession(fig, [PositionGoal("tip", (0.5, 0.3, 0.2))], solver="nope")


def test_error_labels_read_in_sensible_units():
    from nlpik.goals.marker import format_errors

    assert format_errors({"position": 1.28}) == "pos 1.28 m"
    assert format_errors({"position": 0.0023, "orientation": 0.5}) == "pos 2.3 mm, rot 28.6°"
    assert format_errors({"distance": 1e-9, "aim": 1e-9}) == "dist < 0.001 mm, aim < 0.001°"
