"""URDF import: FK of the shipped samples against independent formulas, and error messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FileFormatError
from nlpik.figure import builtin_figure, load_figure, sample_path
from nlpik.figure.urdf import load_urdf
from nlpik.kinematics.fk import kinematics

# Franka's published modified-DH table (a, d, alpha) for joints 1..7, then the flange.
PANDA_A = [0, 0, 0, 0.0825, -0.0825, 0, 0.088, 0]
PANDA_D = [0.333, 0, 0.316, 0, 0.384, 0, 0, 0.107]
PANDA_ALPHA = [0, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2, 0]
PANDA_LIMITS = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
]


def _mdh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Craig's modified DH link transform Rx(alpha) Tx(a) Rz(theta) Tz(d), written out."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, -sa, -d * sa],
            [st * sa, ct * sa, ca, d * ca],
            [0, 0, 0, 1],
        ]
    )


def _panda_dh_frames(q: np.ndarray) -> list[np.ndarray]:
    """World frames of links 1..8 (8 = flange) from the DH table."""
    T = np.eye(4)
    out = []
    for i in range(8):
        T = T @ _mdh(PANDA_A[i], PANDA_D[i], PANDA_ALPHA[i], q[i] if i < 7 else 0.0)
        out.append(T.copy())
    return out


def _tz(d: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = d
    return T


def _rz(angle: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", angle).as_matrix()
    return T


def test_panda_fk_matches_modified_dh_at_random_joints():
    fig = builtin_figure("panda", all_links=True)
    kin = kinematics(fig)
    rng = np.random.default_rng(7)
    for q in fig.random_q(rng, n=25):
        dh = _panda_dh_frames(q)
        for i, T in enumerate(dh, start=1):
            np.testing.assert_allclose(kin.pose(q, f"panda_link{i}"), T, atol=1e-12)
        tcp = dh[-1] @ _rz(-math.pi / 4) @ _tz(0.1034)
        np.testing.assert_allclose(kin.pose(q, "panda_hand_tcp"), tcp, atol=1e-12)


def test_panda_has_published_limits_and_seven_dof():
    fig = builtin_figure("panda")
    assert fig.dof == 7
    assert fig.dof_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(fig.lower, [lo for lo, _ in PANDA_LIMITS])
    np.testing.assert_array_equal(fig.upper, [hi for _, hi in PANDA_LIMITS])
    # the root, the two pure frames on fixed joints and the leaf (every link: all_links=True)
    assert [s.name for s in fig.sites] == [
        "panda_link0",
        "panda_link8",
        "panda_hand",
        "panda_hand_tcp",
    ]
    assert fig.site("panda_link0").parent is None
    assert fig.site("panda_hand_tcp").parent == "panda_hand_tcp_joint"
    every = builtin_figure("panda", all_links=True)
    assert [s.name for s in every.sites] == [f"panda_link{i}" for i in range(9)] + [
        "panda_hand",
        "panda_hand_tcp",
    ]
    assert every.site("panda_link3").parent == "panda_joint3"


def test_panda_tcp_at_zero_is_above_the_base_by_the_summed_link_lengths():
    # All joints at 0 (outside joint 4's limits, which FK does not enforce): the stretched arm
    # reaches x = a4 + a5 + a7 = 0.088, z = d1 + d3 + d5 - flange - tcp, with the tool facing down.
    fig = builtin_figure("panda")
    T = kinematics(fig).pose(np.zeros(7), "panda_hand_tcp")
    np.testing.assert_allclose(
        T[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034], atol=1e-12
    )
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)


def test_two_link_sample_matches_closed_form():
    fig = load_figure(sample_path("two_link.urdf"))
    assert fig.name == "two_link"
    assert fig.dof_names == ("shoulder", "elbow")
    assert fig.lower[1] == -np.inf and fig.upper[1] == np.inf  # continuous
    assert (fig.lower[0], fig.upper[0]) == (-1.5, 1.5)
    assert fig.joint("shoulder").parent == "mount" and fig.joint("mount").parent is None
    kin = kinematics(fig)
    for s, e in [(0.3, -0.7), (-1.2, 2.5), (0.0, 0.0)]:
        # Rotation about +y by angle t maps x to (cos t, 0, -sin t).
        x = 0.5 * math.cos(s) + 0.4 * math.cos(s + e)
        z = 0.3 - 0.5 * math.sin(s) - 0.4 * math.sin(s + e)
        T = kin.pose([s, e], "tool")
        np.testing.assert_allclose(T[:3, 3], [x, 0, z], atol=1e-12)
        R = (
            Rotation.from_euler("y", s + e).as_matrix()
            @ Rotation.from_euler("y", math.pi / 2).as_matrix()
        )
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)


def test_rpy_is_fixed_axis_roll_pitch_yaw():
    roll, pitch, yaw = 0.3, -0.8, 1.9
    fig = load_urdf(f"""<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="fixed"><parent link="a"/><child link="b"/>
        <origin xyz="1 2 3" rpy="{roll} {pitch} {yaw}"/></joint></robot>""")
    T = kinematics(fig).pose(np.zeros(0), "b")
    np.testing.assert_allclose(
        T[:3, :3], Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix(), atol=1e-12
    )
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])


def test_default_axis_is_x_and_prismatic_slides():
    fig = load_urdf("""<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="turn" type="continuous"><parent link="a"/><child link="b"/></joint>
        <joint name="slide" type="prismatic"><parent link="b"/><child link="c"/>
          <axis xyz="0 0 2"/><limit lower="-0.1" upper="0.4"/></joint></robot>""")
    assert fig.joint("turn").axes == ((1.0, 0.0, 0.0),)
    assert fig.joint("slide").type == "prismatic" and fig.joint("slide").upper == (0.4,)
    T = kinematics(fig).pose([math.pi / 2, 0.25], "c")
    # the slide axis z is turned by +90 deg about x to -y
    np.testing.assert_allclose(T[:3, 3], [0, -0.25, 0], atol=1e-12)


def test_mimic_kept_free_is_recorded_but_not_enforced():
    fig = load_urdf(
        """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="f1" type="prismatic"><parent link="a"/><child link="b"/>
          <limit lower="0" upper="1"/></joint>
        <joint name="f2" type="prismatic"><parent link="a"/><child link="c"/>
          <limit lower="0" upper="1"/><mimic joint="f1" multiplier="-1" offset="0.5"/></joint>
        </robot>""",
        mimic=False,
    )
    assert fig.dof == 2 and fig.joint("f2").mimic is None
    assert fig.meta["mimic"] == {"f2": ("f1", -1.0, 0.5)}


LINKS2 = '<link name="a"/><link name="b"/>'


@pytest.mark.parametrize(
    ("body", "needles"),
    [
        (
            LINKS2 + '<joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>',
            ["joint 'j'", "'floating'", "revolute, continuous, prismatic, fixed"],
        ),
        (
            LINKS2 + '<joint name="j" type="planar"><parent link="a"/><child link="b"/></joint>',
            ["joint 'j'", "'planar'", "valid types"],
        ),
        (
            LINKS2 + '<joint name="j" type="fixed"><child link="b"/></joint>',
            ["joint 'j'", "missing <parent"],
        ),
        (
            LINKS2 + '<joint name="j" type="fixed"><parent link="a"/></joint>',
            ["joint 'j'", "missing <child"],
        ),
        (
            LINKS2 + '<joint name="j" type="fixed"><parent link="a"/><child link="zz"/></joint>',
            ["joint 'j'", "child link 'zz' is not defined", "'a', 'b'"],
        ),
        (
            LINKS2 + '<joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
            '<origin xyz="0 zero 0"/></joint>',
            ["joint 'j'", "<origin>", 'xyz="0 zero 0"', "not 3 number"],
        ),
        (
            LINKS2 + '<joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
            '<origin xyz="0 0"/></joint>',
            ["joint 'j'", "has 2 number(s); expected 3"],
        ),
        (
            LINKS2 + '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
            '<limit lower="1" upper="-1"/></joint>',
            ["joint 'j'", "lower 1.0 > upper -1.0"],
        ),
        (LINKS2 + '<link name="c"/>', ["3 root links", "'a', 'b', 'c'"]),
        (
            LINKS2 + '<link name="c"/><joint name="j1" type="fixed">'
            '<parent link="a"/><child link="b"/></joint>'
            '<joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>',
            ["joint 'j2'", "link 'b' is already the child of joint 'j1'"],
        ),
        (
            LINKS2 + '<link name="c"/><joint name="j1" type="fixed">'
            '<parent link="b"/><child link="c"/></joint>'
            '<joint name="j2" type="fixed"><parent link="c"/><child link="b"/></joint>',
            ["'j1', 'j2'", "not connected to the root link 'a'"],
        ),
        (LINKS2 + '<link name="a"/>', ["link 'a' is defined twice"]),
    ],
)
def test_malformed_urdf_names_file_element_and_problem(tmp_path, body, needles):
    path = tmp_path / "bad.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="bad">{body}</robot>\n')
    with pytest.raises(FileFormatError) as info:
        load_urdf(path)
    msg = str(info.value)
    assert str(path) in msg
    for needle in needles:
        assert needle in msg


def test_not_xml_names_file_and_position(tmp_path):
    path = tmp_path / "junk.urdf"
    path.write_text("this is not xml\n<robot>")
    with pytest.raises(FileFormatError, match=r"junk\.urdf: not well-formed XML .*line 1"):
        load_urdf(path)


def test_wrong_root_element_and_missing_file(tmp_path):
    path = tmp_path / "sdf.urdf"
    path.write_text("<sdf><model/></sdf>")
    with pytest.raises(FileFormatError, match=r"sdf\.urdf: the root element is <sdf>"):
        load_urdf(path)
    with pytest.raises(FileFormatError, match=r"nope\.urdf: no such URDF file"):
        load_figure(tmp_path / "nope.urdf")


def test_entity_expansion_is_refused(tmp_path):
    path = tmp_path / "bomb.urdf"
    path.write_text(
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;">]>'
        '<robot name="&b;"><link name="x"/></robot>'
    )
    with pytest.raises(FileFormatError, match=r"bomb\.urdf: refused unsafe XML"):
        load_urdf(path)
