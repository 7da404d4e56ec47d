"""Videos read back with imageio: frame count, size, moving content; the solve video's iterates
(History.q) checked against recomputed FK.
"""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from nlpik.figure import builtin_figure
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve
from nlpik.viz.backend import VizError
from nlpik.viz.video import write_solve_video, write_video


def _frames(fig, n):
    t = np.linspace(0, 1, n)[:, None]
    bent = fig.rest.copy()
    bent[1:4] = (0.8, -0.6, 0.5)
    return (1 - t) * fig.rest + t * bent


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_a_video_has_the_expected_frame_count_and_size(tmp_path, suffix):
    fig = builtin_figure("chain-7")
    frames = _frames(fig, 6)
    path = write_video(
        fig,
        frames,
        tmp_path / f"clip{suffix}",
        fps=12,
        size=(160, 120),
        goals=[PositionGoal("tip", (0.4, 0.4, 0.3))],
        captions=[f"frame {i}" for i in range(6)],
    )
    back = [np.asarray(f)[..., :3] for f in imageio.mimread(path, memtest=False)]
    assert len(back) == 6
    assert all(f.shape == (120, 160, 3) for f in back)
    # the figure moves away from its first pose, more with every frame (below the
    # caption and the legend, whose text changes with every frame)
    # caption and the legend, whose text changes with every frame); pixels that changed clearly,
    # not the GIF palette's dithering or the MP4 codec's noise
    scene = [f[50:].astype(int) for f in back]

    def moved(a, b):
        return (np.abs(a - b).max(axis=-1) > 80).mean()

    away = [moved(scene[i], scene[0]) for i in range(6)]  # the figure moves on, frame by frame
    assert away[-1] > 0.01 and all(b > a for a, b in zip(away, away[1:], strict=False))


def test_per_frame_goals_move_the_marker(tmp_path):
    fig = builtin_figure("chain-7")
    frames = np.repeat(fig.rest[None], 3, axis=0)
    goals = [[PositionGoal("tip", (0.4, y, 0.3))] for y in (-0.4, 0.0, 0.4)]
    path = write_video(fig, frames, tmp_path / "goals.gif", size=(160, 120), goals=goals)
    back = [np.asarray(f)[..., :3].astype(int) for f in imageio.mimread(path)]
    assert len(back) == 3 and np.abs(back[0] - back[2]).mean() > 0.1  # only the goal moved


def test_bad_video_requests_are_one_line_errors(tmp_path):
    fig = builtin_figure("chain-3")
    frames = np.zeros((2, 3))
    with pytest.raises(VizError, match=r"\.mp4 or \.gif"):
        write_video(fig, frames, tmp_path / "x.avi")
    with pytest.raises(VizError, match="even width and height"):
        write_video(fig, frames, tmp_path / "x.mp4", size=(161, 120))
    with pytest.raises(VizError, match=r"\(N, 3\)"):
        write_video(fig, np.zeros((2, 4)), tmp_path / "x.gif")
    with pytest.raises(VizError, match="2 strings"):
        write_video(fig, frames, tmp_path / "x.gif", captions=["one"])
    with pytest.raises(VizError, match="one list per frame"):
        write_video(fig, frames, tmp_path / "x.gif", goals=[[PositionGoal("tip", (0, 0, 0))]] * 3)
    with pytest.raises(VizError, match="fps"):
        write_video(fig, frames, tmp_path / "x.gif", fps=0)


def test_history_q_holds_the_iterates_and_matches_the_recorded_errors():
    fig = builtin_figure("chain-7")
    goal = PositionGoal("tip", (0.3, 0.5, 0.2))
    problem = build_problem(fig, [goal])
    assert solve(problem, "dls").history.q is None  # opt-in
    res = solve(problem, "dls", {"history_q": True})
    q = res.history.q
    assert q.shape == (len(res.history), fig.dof)
    P, R = kinematics(fig).sites(q)
    tip = fig.site_index["tip"]
    recomputed = [goal.errors(R[i, tip], P[i, tip], q[i])["position"] for i in range(len(q))]
    np.testing.assert_allclose(res.history.errors["position"], recomputed, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q[0], fig.rest)


def test_solve_video_has_one_frame_per_iterate_with_the_curve_beside(tmp_path):
    fig = builtin_figure("chain-7")
    problem = build_problem(fig, [PositionGoal("tip", (0.3, 0.5, 0.2))])
    res = solve(problem, "dls", {"history_q": True})
    path = write_solve_video(
        fig, res.history, problem.goals_at(), tmp_path / "solve.gif", size=(320, 120)
    )
    back = [np.asarray(f)[..., :3] for f in imageio.mimread(path)]
    assert len(back) == len(res.history) and back[0].shape == (120, 320, 3)
    # the right half is the objective plot: its current-iterate dot moves between frames
    assert np.any(back[0][:, 160:] != back[-1][:, 160:])
    with pytest.raises(VizError, match="history_q"):
        write_solve_video(fig, solve(problem, "dls").history, None, tmp_path / "none.gif")
