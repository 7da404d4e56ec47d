"""MJCF features one by one, each against MuJoCo on a small model written here: the compiler's
angle and Euler sequence, every orientation form, hinge refs, slide and ball joints, joint anchors,
default classes and childclass, frames, includes; and the refusals (include loops, includes outside
the folder, malformed elements) and the one summary warning for what is not read."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nlpik.errors import FileFormatError
from nlpik.figure import load_figure
from nlpik.figure.mjcf import load_mjcf
from nlpik.kinematics.fk import kinematics
from nlpik.spatial.rotation_vector import rotvec_to_quat

mujoco = pytest.importorskip("mujoco")

BODY = """
  <default>
    <joint damping="1"/>
    <default class="wide"><joint range="-100 100" limited="true"/>
      <default class="wider"><joint axis="1 1 0"/></default>
    </default>
  </default>
  <worldbody>
    <site name="w" pos="0.1 0.2 0.3" euler="10 20 30"/>
    <body name="a" pos="0 0 1" euler="30 -40 70" childclass="wide">
      <joint name="h1" axis="0 1 0" pos="0.1 0 0.05" ref="20"/>
      <joint name="h2" class="wider" pos="0 0.2 0"/>
      <site name="s_a" pos="0.1 0 0" axisangle="1 2 3 40"/>
      <geom type="sphere" size="0.05"/>
      <frame pos="0.3 0 0" euler="0 90 0">
        <body name="b" pos="0 0.1 0" xyaxes="0 1 0 -1 0.2 0">
          <joint name="sl" type="slide" axis="1 0 1" ref="0.1" range="-0.5 0.5"/>
          <joint name="ba" type="ball" pos="0 0 0.1" range="0 60"/>
          <site name="s_b" zaxis="1 1 1" pos="0 0 0.2"/>
          <geom type="box" size="0.1 0.05 0.02" pos="0.1 0 0"/>
          <body name="c" quat="0.5 0.5 -0.5 0.5" pos="0.2 0 0">
            <site name="s_c" type="capsule" size="0.01" fromto="0 0 0 0.1 0.2 0.3"/>
            <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
          </body>
        </body>
      </frame>
    </body>
  </worldbody>
"""


def write(tmp_path, compiler: str, body: str = BODY, name: str = "m.xml"):
    path = tmp_path / name
    path.write_text(f'<mujoco model="features">{compiler}{body}</mujoco>')
    return path


def qpos_of(model, figure, q):
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        name, adr = model.joint(j).name, model.jnt_qposadr[j]
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            qpos[adr : adr + 4] = rotvec_to_quat(q[figure.dof_slice(name)])
        else:
            qpos[adr] = q[figure.dof_slice(name)][0]
    return qpos


def assert_fk_equals_mujoco(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    figure = load_mjcf(path)
    kin = kinematics(figure)
    names = [s.name for s in figure.sites]
    for q in [figure.rest, *figure.random_q(np.random.default_rng(0), n=5)]:
        data.qpos[:] = qpos_of(model, figure, q)
        mujoco.mj_kinematics(model, data)
        P, R = kin.sites(q)
        for s in range(model.nsite):
            i = names.index(model.site(s).name)
            np.testing.assert_allclose(P[i], data.site_xpos[s], atol=1e-12, rtol=0)
            np.testing.assert_allclose(R[i], data.site_xmat[s].reshape(3, 3), atol=1e-12, rtol=0)
        for b in range(1, model.nbody):
            i = names.index(model.body(b).name)
            np.testing.assert_allclose(P[i], data.xpos[b], atol=1e-12, rtol=0)
    return figure


@pytest.mark.parametrize(
    "compiler",
    [
        "",
        '<compiler angle="degree" eulerseq="zyx"/>',
        '<compiler eulerseq="XYZ"/>',
        '<compiler eulerseq="zXy"/>',
    ],
)
def test_frames_joints_and_classes_equal_mujoco(tmp_path, compiler):
    figure = assert_fk_equals_mujoco(write(tmp_path, compiler))
    h1 = figure.joint("h1")
    assert figure.rest[figure.dof_slice("h1")][0] == pytest.approx(np.radians(20))
    assert h1.lower == (pytest.approx(np.radians(-100)),)  # from the class "wide"
    assert figure.joint("sl").lower == (-0.5,)  # its own range
    assert figure.joint("ba").type == "ball"


def test_radians(tmp_path):
    body = BODY.replace('ref="20"', 'ref="0.3"').replace("-100 100", "-1.7 1.7")
    body = body.replace('euler="30 -40 70"', 'euler="0.5 -0.7 1.2"').replace(
        'axisangle="1 2 3 40"', 'axisangle="1 2 3 0.7"'
    )
    body = body.replace('euler="10 20 30"', 'euler="0.2 0.3 0.4"').replace(
        'euler="0 90 0"', 'euler="0 1.5707963 0"'
    )
    figure = assert_fk_equals_mujoco(write(tmp_path, '<compiler angle="radian"/>', body))
    assert figure.joint("h1").upper == (1.7,)


def test_include_is_read_and_loops_and_escapes_are_refused(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "body.xml").write_text(f"<mujoco>{BODY}</mujoco>")
    main = write(tmp_path, '<include file="parts/body.xml"/>', "")
    assert_fk_equals_mujoco(main)
    (tmp_path / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "b.xml").write_text('<mujoco><include file="a.xml"/></mujoco>')
    loop = write(tmp_path, '<include file="a.xml"/>', "<worldbody/>", "loop.xml")
    with pytest.raises(FileFormatError, match=r"loops back: a.xml -> b.xml -> a.xml"):
        load_mjcf(loop)
    escape = write(tmp_path / "parts", '<include file="../a.xml"/>', "<worldbody/>", "e.xml")
    with pytest.raises(FileFormatError, match="outside the model's folder"):
        load_mjcf(escape)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ('<body name="x"><joint name="j" type="screw"/></body>', r'<joint name="j">: type=.screw'),
        ('<body name="x" pos="1 2"/>', r'<body name="x">: pos="1 2" has 2 numbers; expected 3'),
        ('<body name="x" quat="1 0 0 0" euler="0 0 1"/>', r"orientation given twice"),
        ('<body name="x"><geom type="tetra"/></body>', r"<geom>: type='tetra'"),
        ('<body name="x"><joint class="nope"/></body>', r"unknown default class 'nope'"),
        ('<body name="x"><body name="y"><freejoint/></body></body>', r"free joint must be"),
        ('<body name="x"><inertial pos="0 0 0"/></body>', r"<inertial>: needs mass"),
    ],
)
def test_malformed_elements_are_refused_in_one_line_naming_them(tmp_path, body, match):
    path = write(tmp_path, "", f"<worldbody>{body}</worldbody>")
    with pytest.raises(FileFormatError, match=match) as err:
        load_mjcf(path)
    assert "\n" not in str(err.value)


def test_one_summary_warning_names_what_is_not_read(tmp_path):
    body = (
        '<worldbody><body name="x"><joint name="j"/><geom size="0.1"/>'
        '<camera name="c"/><light/></body></worldbody>'
        '<actuator><motor joint="j"/></actuator><sensor><jointpos joint="j"/></sensor>'
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        figure = load_figure(write(tmp_path, "", body))
    assert len(caught) == 1
    assert "actuator (1), camera (1), light (1), sensor (1)" in str(caught[0].message)
    assert figure.dof == 1 and figure.total_mass == pytest.approx(1000 * 4 / 3 * np.pi * 1e-3)
