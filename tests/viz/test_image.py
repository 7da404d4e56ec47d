"""Images: the figure fills a plausible part of the frame, poses change the picture, goal markers
land where their targets project through the camera, BVH figures stand upright.
"""

from __future__ import annotations

import numpy as np
import pytest
from viz_helpers import SIZE, foreground, project

from nlpik.figure import builtin_figure, load_figure, sample_path
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.camera import up_axis
from nlpik.viz.goals import MET_COLOR, MISSED_COLOR
from nlpik.viz.image import Renderer, render_image, render_pair
from nlpik.viz.scene import figure_points

FIGURES = [
    "chain-7",
    "humanoid",
    "octopus-4x5",
    "panda",
    str(sample_path("walk.bvh")),
    str(sample_path("two_link.urdf")),
]


@pytest.mark.parametrize("spec", FIGURES)
def test_every_kind_of_figure_covers_a_plausible_part_of_the_frame(spec):
    fig = load_figure(spec)
    with Renderer(fig, SIZE, ground=False) as r:
        img = r.frame(fig.rest)
        mask = foreground(img)
        # the camera frames every link origin and site: all project inside the image
        cols_rows = project(r, figure_points(fig, fig.rest))
    assert img.shape == (SIZE[1], SIZE[0], 3) and img.dtype == np.uint8
    assert 0.005 < mask.mean() < 0.6, f"{spec}: figure covers {mask.mean():.1%} of the frame"
    assert np.all((cols_rows[:, 0] >= 0) & (cols_rows[:, 0] <= SIZE[0])), spec
    assert np.all((cols_rows[:, 1] >= 0) & (cols_rows[:, 1] <= SIZE[1])), spec
    rows, cols = np.nonzero(mask)
    # framed, not a speck: the drawn figure spans a good part of the height or the width
    assert max(np.ptp(rows) / SIZE[1], np.ptp(cols) / SIZE[0]) > 0.3, spec


def test_the_image_changes_with_the_pose_and_not_otherwise():
    fig = builtin_figure("chain-7")
    bent = fig.rest.copy()
    bent[1] = 1.2
    bent[3] = -1.0
    with Renderer(fig, SIZE, poses=np.stack([fig.rest, bent])) as r:
        a, b, a2 = r.frame(fig.rest), r.frame(bent), r.frame(fig.rest)
    assert np.array_equal(a, a2)
    changed = np.any(a != b, axis=-1).mean()
    assert changed > 0.01, f"only {changed:.2%} of the pixels changed"


def test_a_position_goal_marker_lands_where_its_target_projects_missed_then_met():
    from nlpik.problem import build_problem
    from nlpik.solvers import solve

    fig = builtin_figure("chain-7")
    target = (0.2, 0.6, 0.3)
    goal = PositionGoal("tip", target)
    q_met = solve(build_problem(fig, [goal]), "ipopt").q
    for q, color in ((fig.rest, MISSED_COLOR), (q_met, MET_COLOR)):
        with Renderer(fig, SIZE, [goal], poses=np.stack([fig.rest, q_met]), labels=False) as r:
            img = r.frame(q)
            ((col, row),) = project(r, [target])
        pixel = img[int(row), int(col)].astype(int)
        # (met, the chain's last link ends at the target inside the translucent marker)
        np.testing.assert_allclose(pixel, np.array(color) * 255, atol=30)
        # and the marker is small: a point well away from it shows no marker colour
        far = img[int(row), int(col) + 25 if col < SIZE[0] - 30 else int(col) - 25].astype(int)
        assert np.abs(far - np.array(color) * 255).max() > 40


def test_bvh_figures_render_upright_head_above_feet():
    fig = load_figure(sample_path("walk.bvh"))
    assert up_axis(fig) == "y" and up_axis(builtin_figure("humanoid")) == "z"
    P, _ = kinematics(fig).sites(fig.rest)
    head, foot = P[fig.site_index["Head_end"]], P[fig.site_index["LeftToe_end"]]
    with Renderer(fig, SIZE, ground=False) as r:
        img = r.frame(fig.rest)
        (hc, hr), (fc, fr) = project(r, [head, foot])
        scene = img[:, : SIZE[0] - r.layout.panel]  # not the side panel with the joint key
    assert hr < fr - 0.4 * SIZE[1], f"head row {hr:.0f}, foot row {fr:.0f}"
    rows = np.nonzero(foreground(scene))[0]
    assert abs(rows.min() - hr) < 0.1 * SIZE[1]  # the drawn figure's top is the head


def test_render_pair_puts_two_panels_side_by_side():
    fig = builtin_figure("chain-7")
    bent = fig.rest.copy()
    bent[1] = 1.0
    img = render_pair(fig, fig.rest, bent, [PositionGoal("tip", (0.3, 0.5, 0.2))], size=(320, 120))
    assert img.shape == (120, 320, 3)
    left, right = img[:, :159], img[:, 161:]
    assert foreground(left).mean() > 0.005 and foreground(right).mean() > 0.005
    assert np.any(left[:, :158] != right[:, :158])


def test_render_image_rejects_bad_sizes_and_poses():
    from nlpik.errors import FigureError
    from nlpik.viz.backend import VizError

    fig = builtin_figure("chain-3")
    with pytest.raises(VizError, match="16 to 8192"):
        render_image(fig, size=(10, 10))
    with pytest.raises(FigureError, match="3 entries"):
        render_image(fig, q=[0.0, 1.0])


def _colour_pixels(img, color, tol=12):
    return int(np.all(np.abs(img.astype(int) - np.array(color) * 255) <= tol, axis=-1).sum())


def test_every_goal_kind_is_drawn_in_the_colour_of_its_state():
    from nlpik.goals import (
        AimGoal,
        BoxRegionGoal,
        HalfSpaceGoal,
        LineGoal,
        OrientationGoal,
        PlaneGoal,
        PoseGoal,
    )

    fig = builtin_figure("chain-7")
    P, R = kinematics(fig).sites(fig.rest)
    tip, rot = P[fig.site_index["tip"]], R[fig.site_index["tip"]]
    # each kind twice: missed at the rest pose, and met there (built from the rest pose's tip)
    cases = [
        (
            PoseGoal.from_quat("tip", (0.3, 0.5, 0.3), (1, 0, 0, 0)),
            PoseGoal("tip", tuple(tip), tuple(rot[:, 0]), tuple(rot[:, 1])),
        ),
        (
            OrientationGoal.from_quat("tip", (0.7071, 0.7071, 0, 0)),
            OrientationGoal("tip", tuple(rot[:, 0]), tuple(rot[:, 1])),
        ),
        (AimGoal("tip", (0.0, 0.8, 0.3)), AimGoal("tip", (1.6, 0.0, 0.0))),
        (LineGoal("tip", (0.3, 0.5, 0.0), (0, 0, 1)), LineGoal("tip", tuple(tip), (0, 0, 1))),
        (PlaneGoal("tip", (0.0, 0.0, 0.3), (0, 0, 1)), PlaneGoal("tip", tuple(tip), (0, 0, 1))),
        (
            HalfSpaceGoal("tip", (0.5, 0.3, 0.2), (1, 0, 0)),  # its arrow off the chain
            HalfSpaceGoal("tip", (1.5, 0.0, 0.0), (1, 0, 0)),
        ),
        (
            BoxRegionGoal("tip", (0.2, 0.3, 0.1), (0.4, 0.5, 0.3)),
            BoxRegionGoal("tip", (0.9, -0.1, -0.1), (1.1, 0.1, 0.1)),
        ),
    ]
    for missed, met in cases:
        for goal, want, other in (
            (missed, MISSED_COLOR, MET_COLOR),
            (met, MET_COLOR, MISSED_COLOR),
        ):
            img = render_image(fig, goals=[goal], size=SIZE, labels=False)
            assert _colour_pixels(img, want) >= 3, f"{goal.name}: no {want} pixels"
            assert _colour_pixels(img, other) == 0, (
                f"{goal.name}: drawn in the wrong state's colour"
            )
