"""A real robot drawn with its meshes: Talos (example-robot-data) with goals met and missed, every
text inside the image; a mesh that is missing is one warning naming it and a stick."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from robot_models import robot_urdf

from nlpik.figure.io import load_figure
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.image import Renderer, save_png
from nlpik.viz.overlay import text_boxes

CAPTION = "Talos (example-robot-data) with its meshes: one hand's goal met, the other's missed"


SAVE = os.environ.get("NLPIK_SAVE_TALOS")  # a path: keep the picture to look at


def test_talos_is_drawn_with_its_meshes_goals_met_and_missed_and_no_text_clipped():
    fig = load_figure(robot_urdf("talos_data/robots/talos_reduced.urdf"))
    P, _ = kinematics(fig).sites(fig.rest)
    left = P[fig.site_index["gripper_left_fingertip_1_link"]]
    goals = [  # on its default sites (root, leaf and frame links): fingertips and soles
        PositionGoal("gripper_left_fingertip_1_link", tuple(left)),
        PositionGoal("gripper_right_fingertip_1_link", (0.5, -0.3, 0.2)),
        PositionGoal("left_sole_link", (0.2, 0.4, -0.9)),
    ]
    size = (800, 500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a few of Talos' visuals name files it does not ship
        with Renderer(fig, size, goals) as r:
            img = r.frame(fig.rest, caption=CAPTION)
            if SAVE:
                save_png(img, SAVE)
            boxes = text_boxes(r.plotter.renderer)
            n_meshes = len(r.scene.meshes)
            status = [met for _, met in r.status]
            triads = len(r.scene.triad_ids)
            sw = size[0] - r.layout.panel  # the scene's part, left of the side panel
    assert n_meshes >= 40  # its STL meshes, read through trimesh
    assert status == [True, False, False]
    assert len(fig.sites) == 17 and triads == 3  # on the goal sites only, not on every site
    texts = [t for t, _ in boxes]
    assert CAPTION in texts and sum(t.startswith("position:") for t in texts) == 3
    w, h = size
    for text, (x0, x1, y0, y1) in boxes:
        assert 0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h, f"{text!r} leaves the image"
    for (ta, a), (tb, b) in zip(boxes, boxes[1:], strict=False):  # no two lines overlap
        if ta != CAPTION and tb != CAPTION:
            assert a[3] <= b[2] + 1 or b[3] <= a[2] + 1, (ta, tb)
    # the meshes are drawn: grey and dark pixels of the robot fill a good part of the middle
    body = np.abs(img[:, sw // 3 : 2 * sw // 3].astype(int) - 255).max(axis=-1) > 40
    assert body.mean() > 0.15


MISSING = """<robot name="m"><link name="base"/><link name="arm"><visual><geometry>
  <mesh filename="meshes/no_such_arm.stl"/></geometry></visual></link><link name="hand"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1"/></joint>
  <joint name="j2" type="revolute"><parent link="arm"/><child link="hand"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>
</robot>"""


def test_a_missing_mesh_is_one_warning_naming_it_and_the_link_a_stick(tmp_path):
    path = tmp_path / "m.urdf"
    path.write_text(MISSING)
    fig = load_figure(path)
    with pytest.warns(UserWarning, match=r"no_such_arm\.stl.*'arm'") as caught:
        with Renderer(fig, (160, 120)) as r:
            r.frame(fig.rest)
            assert r.scene.meshes == [] and len(r.scene.link_ids) == 1  # j2's stick, in arm
    assert len([w for w in caught if "no_such_arm" in str(w.message)]) == 1


def test_collada_meshes_are_read_ur5():
    from nlpik.viz.meshes import link_meshes

    fig = load_figure(robot_urdf("ur_description/urdf/ur5_robot.urdf"))
    meshes = link_meshes(fig)  # its seven visuals are .dae files
    assert len(meshes) == 7 and all(m.mesh.n_cells > 100 for m in meshes)
