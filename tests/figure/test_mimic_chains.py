"""A chain of mimic joints (a joint that mimics a mimic joint) composes as the URDF says:
θ_c = m_c (m_b θ_a + o_b) + o_c, with non-zero inner offsets and multipliers other than 1 —
checked against the planar arm's forward kinematics written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from nlpik.figure.urdf import load_urdf
from nlpik.kinematics.fk import kinematics

#: a planar arm of three unit links turning about z; j2 follows j1, j3 follows j2, j4 follows j3
ARM = """<robot name="arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-9" upper="9"/>
    <mimic joint="j1" multiplier="1.5" offset="0.2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-9" upper="9"/>
    <mimic joint="j2" multiplier="-2" offset="0.3"/></joint>
  <joint name="j4" type="fixed"><parent link="l3"/><child link="l4"/><origin xyz="1 0 0"/></joint>
</robot>"""


def by_hand(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """(joint angles j1, j2, j3; the tip's position) of the arm at free angle ``theta``."""
    j2 = 1.5 * theta + 0.2
    j3 = -2.0 * j2 + 0.3  # = -3 theta - 0.1: the inner offset 0.2 is scaled by -2
    phi = np.cumsum([theta, j2, j3])
    return np.array([theta, j2, j3]), np.array([np.cos(phi).sum(), np.sin(phi).sum(), 0.0])


def test_a_chain_of_mimic_joints_scales_the_inner_offset():
    fig = load_urdf(ARM)
    assert fig.dof == 1
    assert fig.mimics["j3"] == (0, pytest.approx(-3.0), pytest.approx(-0.1))


@pytest.mark.parametrize("theta", [-0.7, 0.0, 0.45, 1.2])
def test_fk_of_a_mimic_chain_is_the_hand_computed_arm(theta):
    fig = load_urdf(ARM)
    angles, tip = by_hand(theta)
    np.testing.assert_allclose(fig.expand([theta]), angles, atol=1e-12)
    P, _ = kinematics(fig).links([theta])
    np.testing.assert_allclose(P[fig.joint_index["j4"]], tip, atol=1e-12)
