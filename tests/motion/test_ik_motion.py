"""IK-driven motion: the targets follow the path, holds stay, warm starts, failures flagged."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import MotionError
from nlpik.figure import chain
from nlpik.kinematics import kinematics
from nlpik.motion.ik_motion import GoalTrack, check_tracks, goals_per_frame, solve_motion
from nlpik.motion.paths import motion_path
from nlpik.motion.trajectory import frame_times, path_motion
from nlpik.motion.velocity import velocity_curve

FIG = chain(7)


def motion(points, duration=1.0):
    return path_motion(motion_path("catmull-rom", points), velocity_curve("sine"), duration)


def test_tip_follows_its_path_with_warm_starts():
    m = motion([[0.0, 0, 0], [-0.1, 0.15, 0.05], [-0.25, 0.2, 0.1]])
    tracks = [GoalTrack("tip", "path", "position", "tip", motion=m, origin="start")]
    t = frame_times(1.0, 10)
    soft, hard = goals_per_frame(FIG, tracks, t, FIG.rest)
    res = solve_motion(FIG, soft, hard, FIG.rest, "dls", {"history": False})
    assert res.diagnostics["ok"].all()
    tip0 = kinematics(FIG).sites(FIG.rest)[0][FIG.site_index["tip"]]
    P, _ = kinematics(FIG).sites(res.frames)
    assert (
        np.max(np.linalg.norm(P[:, FIG.site_index["tip"]] - (tip0 + m.position(t)), axis=1)) < 1e-3
    )
    assert np.max(np.abs(np.diff(res.frames, axis=0))) < 0.3


def test_hold_and_follow_targets():
    m = motion([[0.5, 0.3, 0.2], [0.4, 0.5, 0.1]])
    tracks = [
        GoalTrack("tip", "path", "position", "tip", motion=m),
        GoalTrack("mid", "hold", "position", "mid"),
        GoalTrack("look", "follow", "aim", "base", follow="tip", offset=(0.0, 0.0, 1.0)),
    ]
    t = frame_times(1.0, 4)
    q0 = FIG.random_q(1) * 0.2
    soft, _ = goals_per_frame(FIG, tracks, t, q0)
    mid0 = kinematics(FIG).sites(q0)[0][FIG.site_index["mid"]]
    for k in range(len(t)):
        assert np.allclose(soft[k][0].target, m.position(t[k]))
        assert np.allclose(soft[k][1].target, mid0)
        assert np.allclose(soft[k][2].target, m.position(t[k]) + [0, 0, 1])


def test_failing_frames_are_flagged_not_hidden():
    far = motion([[0.6, 0.3, 0.0], [3.0, 0.3, 0.0]])  # beyond the 1 m reach after a while
    tracks = [GoalTrack("tip", "path", "position", "tip", motion=far)]
    t = frame_times(1.0, 10)
    q0 = np.full(FIG.dof, 0.3)
    soft, hard = goals_per_frame(FIG, tracks, t, q0)
    res = solve_motion(FIG, soft, hard, q0, "dls", {"history": False, "max_iter": 50})
    ok = res.diagnostics["ok"]
    assert ok[0] and not ok[-1]
    assert np.all(np.isfinite(res.frames)) and set(res.diagnostics["status"][~ok]) - {"success"}
    assert res.diagnostics["error_position"][-1] > 1.0


@pytest.mark.parametrize(
    "track,needle",
    [
        (GoalTrack("a", "path", "aim", "tip"), "a path goal is one of 'position', 'pose'"),
        (GoalTrack("a", "hold", "position", "hand"), "no site 'hand'"),
        (GoalTrack("a", "follow", "aim", "tip", follow="nobody"), "no other goal named 'nobody'"),
        (GoalTrack("a", "drag", "position", "tip"), "unknown mode 'drag'"),
    ],
)
def test_bad_tracks_are_refused(track, needle):
    with pytest.raises(MotionError, match=needle.replace("(", r"\(").replace("'", "'")):
        check_tracks(FIG, [track])
