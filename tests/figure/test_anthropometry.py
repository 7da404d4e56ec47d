"""The built-in humanoid's mass model: de Leva's (1996) table, placed on its segments."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.errors import FigureError
from nlpik.figure import humanoid
from nlpik.figure.anthropometry import DE_LEVA_MALE
from nlpik.kinematics.fk import kinematics

# de Leva (1996), Table 4, males, mass % of body mass: head, trunk (upper, middle, lower), and per
# side upper arm, forearm, hand, thigh, shank, foot (the published values, typed in again here)
PUBLISHED_MASS = [6.94, 15.96, 16.33, 11.17] + 2 * [2.71, 1.62, 0.61, 14.16, 4.33, 1.37]


def test_the_table_is_de_levas_and_sums_to_the_whole_body():
    paired = {"upper_arm", "forearm", "hand", "thigh", "shank", "foot"}
    ours = [v[0] for v in DE_LEVA_MALE.values()]
    ours += [DE_LEVA_MALE[k][0] for k in DE_LEVA_MALE if k in paired]
    assert sorted(ours) == sorted(PUBLISHED_MASS)
    assert sum(PUBLISHED_MASS) == pytest.approx(100.0, abs=1e-9)


@pytest.mark.parametrize("total", [50.0, 73.0, 110.0])
def test_total_mass_is_a_parameter_and_the_centre_of_mass_does_not_depend_on_it(total):
    fig = humanoid(total_mass=total)
    assert fig.total_mass == pytest.approx(total, rel=1e-12)
    c = kinematics(fig).com(fig.rest)
    c73 = kinematics(humanoid()).com(humanoid().rest)
    np.testing.assert_allclose(c, c73, atol=1e-12)


def test_standing_centre_of_mass_is_midline_at_about_55_percent_of_stature():
    fig = humanoid()
    kin = kinematics(fig)
    c = kin.com(fig.rest)
    stature = kin.pose(fig.rest, "head_top")[2, 3]
    assert abs(c[1]) < 1e-12
    assert 0.52 < c[2] / stature < 0.58


def test_raising_both_arms_overhead_lifts_the_centre_of_mass_by_the_arms_share():
    fig = humanoid()
    kin = kinematics(fig)
    q = fig.rest.copy()
    for side in ("left", "right"):
        q[fig.dof_slice(f"{side}_shoulder").start] = -np.pi  # flexion about y: hanging -> up
    lift = kin.com(q)[2] - kin.com(fig.rest)[2]
    # each arm segment's CM turns 180° about the shoulder: it rises twice its depth below it;
    # depths from de Leva's CM fractions along the humanoid's 0.30 m upper arm, 0.25 m forearm
    # and 0.09 m wrist-to-knuckle hand
    depth = {"upper_arm": 0.5772 * 0.30, "forearm": 0.30 + 0.4574 * 0.25}
    depth["hand"] = 0.30 + 0.25 + 0.79 * 0.09
    share = {"upper_arm": 0.0271, "forearm": 0.0162, "hand": 0.0061}
    expected = 2 * sum(share[k] * 2 * depth[k] for k in share)
    assert lift == pytest.approx(expected, abs=1e-12)


def test_a_non_positive_total_mass_is_refused():
    with pytest.raises(FigureError, match="total_mass"):
        humanoid(total_mass=0)
