"""A goal's marker is green when its errors are within the tolerances *given* (the run's or the
goal set's), magenta when not — the same goal 5 mm off is met at 1 cm and missed at 1 mm (the
default) — seen in the rendered image, through the public renderer."""

from __future__ import annotations

import numpy as np
import pytest
from viz_helpers import SIZE

from nlpik.figure import builtin_figure
from nlpik.goals import PositionGoal
from nlpik.kinematics import kinematics
from nlpik.viz.goals import MET_COLOR, MISSED_COLOR
from nlpik.viz.image import Renderer


def _pixels(img, colour, tol=12):
    return int(np.all(np.abs(img.astype(int) - np.array(colour) * 255) <= tol, axis=-1).sum())


@pytest.mark.parametrize(
    "tolerances,met",
    [({"position": 1e-2}, True), (None, False), ({"position": 1e-3}, False), ({"aim": 1.0}, False)],
)
def test_marker_colour_follows_the_given_position_tolerance(tolerances, met):
    fig = builtin_figure("chain-7")
    P, _ = kinematics(fig).sites(fig.rest)
    goal = PositionGoal("tip", tuple(P[fig.site_index["tip"]] + [0.0, 0.005, 0.0]))  # 5 mm off
    with Renderer(fig, size=(2 * SIZE[0], 2 * SIZE[1]), goals=[goal], tolerances=tolerances) as r:
        img = r.frame(fig.rest)
        ((errors, shown_met),) = r.markers.status
    assert errors["position"] == pytest.approx(0.005, rel=1e-9)
    assert shown_met is met
    here, other = (MET_COLOR, MISSED_COLOR) if met else (MISSED_COLOR, MET_COLOR)
    assert _pixels(img, here) >= 3 and _pixels(img, other) == 0


def test_a_tighter_given_tolerance_turns_a_default_met_goal_missed():
    fig = builtin_figure("chain-7")
    P, _ = kinematics(fig).sites(fig.rest)
    goal = PositionGoal("tip", tuple(P[fig.site_index["tip"]] + [0.0, 5e-4, 0.0]))  # 0.5 mm off
    for tolerances, met in ((None, True), ({"position": 1e-4}, False)):
        with Renderer(fig, size=SIZE, goals=[goal], tolerances=tolerances) as r:
            img = r.frame(fig.rest)
        assert _pixels(img, MET_COLOR if met else MISSED_COLOR) >= 3, tolerances
        assert _pixels(img, MISSED_COLOR if met else MET_COLOR) == 0, tolerances
