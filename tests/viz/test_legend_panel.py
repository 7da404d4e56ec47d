"""The text of a render stays off the scene: the goals' legend and the joint colours' key sit in
a side panel the camera leaves free, the caption in a band above the scene. Checked by
projecting the figure's points (link origins, sites, goal targets) with VTK's own camera matrices
and looking for any of them inside a text box VTK measures; and the key's colour names against
the colours the joint spheres are drawn in."""

from __future__ import annotations

import numpy as np
import pytest
from viz_helpers import project

from nlpik.figure.builtin import builtin_figure
from nlpik.goals import AimGoal, PoseGoal, PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.camera import frame_points
from nlpik.viz.image import Renderer
from nlpik.viz.overlay import text_boxes
from nlpik.viz.scene import JOINT_KEY, figure_points


def _humanoid_goals(fig):
    """The comparison study's humanoid goal set, missed from rest: eight legend entries."""
    P, _ = kinematics(fig).sites(fig.rest)
    at = {s: P[fig.site_index[s]] for s in fig.site_index}
    goals = [
        PoseGoal(s, tuple(at[s] + d), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
        for s, d in (
            ("left_hand", (0.2, 0.3, 0.4)),
            ("right_hand", (0.3, -0.3, 0.5)),
            ("left_foot", (0.1, 0.1, 0.1)),
            ("right_foot", (-0.1, -0.2, 0.2)),
        )
    ]
    goals.append(AimGoal("eyes", (1.0, 0.5, 1.6)))
    for s in ("left_index_tip", "right_index_tip", "right_thumb_tip"):
        goals.append(PositionGoal(s, tuple(at[s] + (0.3, 0.0, 0.4))))
    return goals


def _points_in_text(r, points) -> list[tuple[str, int]]:
    """(text, how many points) for each text box some projected point falls in."""
    pixels = project(r, points)
    col, y = pixels[:, 0], r.size[1] - pixels[:, 1]  # text boxes count y up from the bottom
    out = []
    for text, (x0, x1, y0, y1) in text_boxes(r.plotter.renderer):
        n = int(np.sum((col >= x0) & (col <= x1) & (y >= y0) & (y <= y1)))
        if n:
            out.append((text.splitlines()[0], n))
    return out


def _arm_raised(fig):
    q = fig.rest.copy()
    q[fig.dof_names.index("right_shoulder[0]")] = -2.5  # up into the legend's corner
    return q


def _cases():
    hum = builtin_figure("humanoid-hands")
    yield "humanoid", hum, _humanoid_goals(hum), _arm_raised(hum)
    octo = builtin_figure("octopus-8x12")  # arms spread as wide as the picture
    P = kinematics(octo).sites(octo.rest)[0]
    near = [PositionGoal(s, tuple(P[i] + 0.1)) for s, i in list(octo.site_index.items())[:8]]
    yield "octopus", octo, near, octo.rest


@pytest.mark.parametrize("size", [(800, 600), (640, 480), (400, 600), (1000, 300)])
@pytest.mark.parametrize("case", ["humanoid", "octopus"])
def test_no_point_of_the_figure_or_its_goals_falls_in_a_text_box(case, size):
    _, fig, goals, q = next(c for c in _cases() if c[0] == case)
    with Renderer(fig, size, goals, poses=np.stack([fig.rest, q])) as r:
        r.frame(q, caption="solved: auto, hands-feet-pose+eyes+fingers target 0")
        texts = [t for t, _ in text_boxes(r.plotter.renderer)]
        handles = [g.handle() for g in goals if g.handle() is not None]
        points = np.concatenate([figure_points(fig, fig.rest), figure_points(fig, q), handles])
        hits = _points_in_text(r, points)
        w, h = size
        pixels = project(r, points)
    assert len(texts) == 1 + 1 + len(goals) + len(JOINT_KEY)  # caption, header, goals, key
    assert hits == []
    # and the scene is drawn where it is framed: every point inside the image
    assert np.all((pixels >= 0) & (pixels <= (w, h)))


def test_the_key_names_the_colours_the_joints_are_drawn_in():
    fig = builtin_figure("chain-3")
    lo, hi = fig.lower, fig.upper
    q = np.array([(lo[0] + hi[0]) / 2, hi[1], lo[2] + 0.05 * (hi[2] - lo[2])])  # mid, at, 90 %
    with Renderer(fig, (640, 480), poses=q, ground=False, triads=[]) as r:
        # from above the plane the chain bends in, so that no link hides a joint's centre
        r.set_camera(frame_points(figure_points(fig, q), r.up, r.aspect, 0.0, 89.0))
        img = r.frame(q)
        boxes = dict(text_boxes(r.plotter.renderer))
        joints = kinematics(fig).links(q)[0][:3]
        pixels = np.round(project(r, joints)).astype(int)
        x_panel = r.size[0] - r.layout.panel
    key = {text.split(":")[0]: np.array(color) for text, color in JOINT_KEY[1:]}
    assert set(boxes) >= {text for text, _ in JOINT_KEY}  # drawn, in the panel
    assert all(boxes[text][0] >= x_panel for text, _ in JOINT_KEY)
    drawn = [img[row, col].astype(float) / 255 for col, row in pixels]

    def nearest(rgb):
        return min(
            key, key=lambda name: np.linalg.norm(rgb / rgb.max() - key[name] / key[name].max())
        )

    assert [nearest(c) for c in drawn] == ["grey", "red", "orange"], drawn
