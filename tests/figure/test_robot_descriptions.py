"""Real robot descriptions: a joint and a link of the same name, and mimic joints.

Each is checked against an independent FK of the URDF written here with numpy and scipy.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure import Figure, Joint, Site, load_figure, save_figure, with_free_mimic_joints
from nlpik.figure.urdf import load_urdf
from nlpik.kinematics.fk import kinematics

# A quadruped leg pair in the style of common descriptions: every joint is named after its child
# link (FL_hip joint -> FL_hip link), which URDF allows since joints and links are apart.
QUADRUPED = """<robot name="quad">
  <link name="trunk"/>
  <link name="FL_hip"/><link name="FL_thigh"/><link name="FL_calf"/><link name="FL_foot"/>
  <link name="RR_hip"/><link name="RR_thigh"/>
  <joint name="FL_hip" type="revolute"><parent link="trunk"/><child link="FL_hip"/>
    <origin xyz="0.18 0.05 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="0.8"/></joint>
  <joint name="FL_thigh" type="revolute"><parent link="FL_hip"/><child link="FL_thigh"/>
    <origin xyz="0 0.08 0" rpy="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-1" upper="3.5"/></joint>
  <joint name="FL_calf" type="revolute"><parent link="FL_thigh"/><child link="FL_calf"/>
    <origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="-2.7" upper="-0.9"/></joint>
  <joint name="FL_foot" type="fixed"><parent link="FL_calf"/><child link="FL_foot"/>
    <origin xyz="0 0 -0.2"/></joint>
  <joint name="RR_hip" type="revolute"><parent link="trunk"/><child link="RR_hip"/>
    <origin xyz="-0.18 -0.05 0" rpy="0 0 3.14159"/><axis xyz="1 0 0"/></joint>
  <joint name="RR_thigh" type="continuous"><parent link="RR_hip"/><child link="RR_thigh"/>
    <origin xyz="0 -0.08 0"/><axis xyz="0 0.6 0.8"/></joint>
</robot>"""


def _T(xyz=(0, 0, 0), rpy=(0, 0, 0), rotvec=None) -> np.ndarray:
    """Homogeneous transform: translation, then URDF fixed-axis rpy (or a rotation vector)."""
    T = np.eye(4)
    R = Rotation.from_rotvec(rotvec) if rotvec is not None else Rotation.from_euler("xyz", rpy)
    T[:3, :3] = R.as_matrix()
    T[:3, 3] = xyz
    return T


def _turn(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return _T(rotvec=a / np.linalg.norm(a) * angle)


def _slide(axis, d) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return _T(xyz=a / np.linalg.norm(a) * d)


def quadruped_frames(q) -> dict[str, np.ndarray]:
    """World frames of the quadruped's links, written out from the URDF above."""
    hip, thigh, calf, rr_hip, rr_thigh = q
    F = {"trunk": np.eye(4)}
    F["FL_hip"] = _T((0.18, 0.05, 0)) @ _turn((1, 0, 0), hip)
    F["FL_thigh"] = F["FL_hip"] @ _T((0, 0.08, 0), (0.1, 0, 0)) @ _turn((0, 1, 0), thigh)
    F["FL_calf"] = F["FL_thigh"] @ _T((0, 0, -0.2)) @ _turn((0, 1, 0), calf)
    F["FL_foot"] = F["FL_calf"] @ _T((0, 0, -0.2))
    F["RR_hip"] = _T((-0.18, -0.05, 0), (0, 0, 3.14159)) @ _turn((1, 0, 0), rr_hip)
    F["RR_thigh"] = F["RR_hip"] @ _T((0, -0.08, 0)) @ _turn((0, 0.6, 0.8), rr_thigh)
    return F


def test_a_joint_and_a_link_may_share_a_name_and_fk_stays_exact():
    fig = load_urdf(QUADRUPED, all_links=True)
    assert fig.dof == 5 and fig.dof_names == ("FL_hip", "FL_thigh", "FL_calf", "RR_hip", "RR_thigh")
    # each shared name is a joint and a site; the site of a link sits on the joint that moves it
    for name in ("FL_hip", "FL_thigh", "FL_calf", "FL_foot", "RR_hip", "RR_thigh"):
        assert fig.joint(name).name == name and fig.site(name).parent == name
    kin = kinematics(fig)
    for q in fig.random_q(3, n=10):
        frames = quadruped_frames(q)
        for link, T in frames.items():
            np.testing.assert_allclose(kin.pose(q, link), T, atol=1e-12, err_msg=link)


def test_duplicates_within_one_namespace_are_still_refused():
    with pytest.raises(FigureError, match="duplicate joint name 'a'"):
        Figure("f", (Joint("a", None), Joint("a", None)))
    with pytest.raises(FigureError, match="duplicate site name 's'"):
        Figure("f", (Joint("a", None),), (Site("s", "a"), Site("s", None)))
    Figure("f", (Joint("a", None),), (Site("a", "a"),))  # a joint and a site: fine


# ---- mimic joints ----------------------------------------------------------------------------
# A parallel gripper with a driven knuckle and three mimic joints, one of them chained (it
# mimics a mimic joint) and one prismatic mimicking a revolute joint (metres per radian).
GRIPPER = """<robot name="gripper">
  <link name="base"/><link name="left_knuckle"/><link name="right_knuckle"/><link name="left_tip"/>
  <link name="right_tip"/><link name="slider"/><link name="wrist"/>
  <joint name="wrist" type="revolute"><parent link="base"/><child link="wrist"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
  <joint name="left_knuckle" type="revolute"><parent link="wrist"/><child link="left_knuckle"/>
    <origin xyz="0 0.03 0.05"/><axis xyz="1 0 0"/><limit lower="0" upper="0.8"/></joint>
  <joint name="right_knuckle" type="revolute"><parent link="wrist"/><child link="right_knuckle"/>
    <origin xyz="0 -0.03 0.05"/><axis xyz="1 0 0"/><limit lower="-0.7" upper="0.0"/>
    <mimic joint="left_knuckle" multiplier="-1" offset="0"/></joint>
  <joint name="left_tip" type="revolute"><parent link="left_knuckle"/><child link="left_tip"/>
    <origin xyz="0 0 0.04"/><axis xyz="1 0 0"/><limit lower="-1" upper="1"/>
    <mimic joint="right_knuckle" multiplier="0.5" offset="0.1"/></joint>
  <joint name="right_tip" type="fixed"><parent link="right_knuckle"/><child link="right_tip"/>
    <origin xyz="0 0 0.04"/></joint>
  <joint name="slider" type="prismatic"><parent link="wrist"/><child link="slider"/>
    <origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="0.05"/>
    <mimic joint="left_knuckle" multiplier="0.05" offset="0.01"/></joint>
</robot>"""


def gripper_frames(wrist: float, knuckle: float) -> dict[str, np.ndarray]:
    """The gripper's link frames written out, the mimic coordinates computed by hand."""
    right = -knuckle
    left_tip = 0.5 * right + 0.1  # mimics right_knuckle, which mimics left_knuckle
    slide = 0.05 * knuckle + 0.01
    F = {"base": np.eye(4)}
    F["wrist"] = _T((0, 0, 0.1)) @ _turn((0, 0, 1), wrist)
    F["left_knuckle"] = F["wrist"] @ _T((0, 0.03, 0.05)) @ _turn((1, 0, 0), knuckle)
    F["right_knuckle"] = F["wrist"] @ _T((0, -0.03, 0.05)) @ _turn((1, 0, 0), right)
    F["left_tip"] = F["left_knuckle"] @ _T((0, 0, 0.04)) @ _turn((1, 0, 0), left_tip)
    F["right_tip"] = F["right_knuckle"] @ _T((0, 0, 0.04))
    F["slider"] = F["wrist"] @ _T((0.02, 0, 0)) @ _slide((0, 0, 1), slide)
    return F


def test_mimic_joints_follow_their_source_inside_the_one_fk():
    fig = load_urdf(GRIPPER, all_links=True)
    assert fig.dof == 2 and fig.dof_names == ("wrist", "left_knuckle")
    assert fig.full_dof == 5 and set(fig.full_dof_names) == {
        "wrist",
        "left_knuckle",
        "right_knuckle",
        "left_tip",
        "slider",
    }
    # the knuckle's limits [0, 0.8] meet right_knuckle's (−0.7 <= −θ <= 0: θ in [0, 0.7]),
    # left_tip's (−1 <= −θ/2 + 0.1 <= 1: θ in [−1.8, 2.2]) and the slider's (θ in [−0.2, 0.8])
    np.testing.assert_allclose(fig.lower, [-3, 0.0])
    np.testing.assert_allclose(fig.upper, [3, 0.7])
    kin = kinematics(fig)
    for q in fig.random_q(5, n=8):
        frames = gripper_frames(*q)
        for link, T in frames.items():
            np.testing.assert_allclose(kin.pose(q, link), T, atol=1e-12, err_msg=link)
        full = fig.expand(q)
        expected = {
            "wrist": q[0],
            "left_knuckle": q[1],
            "right_knuckle": -q[1],
            "left_tip": -0.5 * q[1] + 0.1,
            "slider": 0.05 * q[1] + 0.01,
        }
        for name, value in expected.items():
            assert full[fig.full_slice(name)][0] == pytest.approx(value, abs=1e-15)


def test_mimic_jacobian_is_the_chain_rule_through_the_coupling():
    fig = load_urdf(GRIPPER)
    kin = kinematics(fig)
    q = np.array([0.4, 0.3])
    h = 1e-6
    for site in ("left_tip", "slider", "right_tip"):
        J = kin.jacobian(q, site)
        fd = np.column_stack(
            [
                (kin.end_effector(q + h * e, site) - kin.end_effector(q - h * e, site)) / (2 * h)
                for e in np.eye(2)
            ]
        )
        np.testing.assert_allclose(J, fd, atol=1e-8, err_msg=site)

    # the tip's position depends on the knuckle through both left_knuckle and left_tip
    def tip(k):
        return gripper_frames(0.4, k)["left_tip"][:3, 3]

    np.testing.assert_allclose(
        kin.jacobian(q, "left_tip")[:3, 1], (tip(0.3 + h) - tip(0.3 - h)) / (2 * h), atol=1e-8
    )


def test_mimic_can_be_kept_free_and_round_trips_through_toml(tmp_path):
    free = load_urdf(GRIPPER, mimic=False)
    assert free.dof == 5 and not free.mimics
    assert free.meta["mimic"]["left_tip"] == ("right_knuckle", 0.5, 0.1)
    assert with_free_mimic_joints(load_urdf(GRIPPER)).dof == 5
    coupled = load_urdf(GRIPPER)
    path = save_figure(coupled, tmp_path / "gripper.toml")
    back = load_figure(path)
    assert back.dof == 2 and back.joint("slider").mimic == ("left_knuckle", 0.05, 0.01)
    assert back.joints == coupled.joints
    np.testing.assert_array_equal(back.lower, coupled.lower)
    q = np.array([-0.2, 0.55])
    np.testing.assert_allclose(
        kinematics(back).sites(q)[0], kinematics(coupled).sites(q)[0], atol=0
    )
    assert load_figure(path, mimic=False).dof == 5


@pytest.mark.parametrize(
    "body, needles",
    [
        ('<mimic joint="nope"/>', ["joint 'b'", '<mimic joint="nope">', "names no joint", "'a'"]),
        ('<mimic joint="fixed_one"/>', ["joint 'b'", "'fixed_one' is a fixed joint"]),
        ('<mimic joint="a" multiplier="x"/>', ["joint 'b'", "<mimic>", 'multiplier="x"']),
    ],
)
def test_bad_mimic_tags_name_the_joint_and_the_problem(body, needles):
    text = f"""<robot name="r"><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>
      <joint name="a" type="revolute"><parent link="l0"/><child link="l1"/>
        <limit lower="-1" upper="1"/></joint>
      <joint name="fixed_one" type="fixed"><parent link="l0"/><child link="l3"/></joint>
      <joint name="b" type="revolute"><parent link="l0"/><child link="l2"/>
        <limit lower="-1" upper="1"/>{body}</joint>
    </robot>"""
    with pytest.raises(FileFormatError) as info:
        load_urdf(text)
    for needle in needles:
        assert needle in str(info.value)


def test_mimic_cycles_and_infeasible_couplings_are_refused():
    a = Joint("a", None, mimic=("b", 1.0, 0.0))
    b = Joint("b", None, mimic=("a", 1.0, 0.0))
    with pytest.raises(FigureError, match="cycle: a -> b -> a"):
        Figure("f", (a, b))
    src = Joint("s", None, lower=0.0, upper=1.0)
    # 5 <= θ <= 6 and 0 <= θ <= 1
    out = Joint("m", None, lower=5.0, upper=6.0, mimic=("s", 1.0, 0.0))
    with pytest.raises(FigureError, match="no joint vector is feasible"):
        Figure("f", (src, out))
    with pytest.raises(FigureError, match="only a one-axis revolute or prismatic joint can mimic"):
        Joint("m", None, "revolute", ((1, 0, 0), (0, 1, 0)), mimic=("s", 1.0, 0.0))
    with pytest.raises(FigureError, match="mimics unknown joint 'x'"):
        Figure("f", (src, Joint("m", None, mimic=("x", 1.0, 0.0))))


def test_geometric_baselines_refuse_mimic_joints_with_a_clear_message():
    from nlpik.goals import PositionGoal
    from nlpik.problem.builder import build_problem
    from nlpik.solvers import solve

    fig = load_urdf(GRIPPER)
    # reachable: the tip at wrist 0.7, knuckle 0.45
    target = gripper_frames(0.7, 0.45)["left_tip"][:3, 3]
    problem = build_problem(fig, [PositionGoal("left_tip", tuple(target))])
    result = solve(problem, "ccd")
    assert result.status.value == "error"
    assert "mimic joints" in result.message and "mimic=False" in result.message
    result = solve(problem, "ipopt", q0=[0.5, 0.3])  # a gradient-based back end takes it
    assert result.success
    np.testing.assert_allclose(gripper_frames(*result.q)["left_tip"][:3, 3], target, atol=1e-3)
