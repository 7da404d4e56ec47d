"""The centre of mass against pinocchio on example-robot-data's humanoids and quadrupeds.

Each robot is loaded by both (nlpik's URDF importer on a floating base, pinocchio with a free
flyer), drawn at random configurations, and the centres of mass compared to 1e-12 m; the total
mass too, and the Jacobian of the CoM on a fixed base (where pinocchio's velocity is q̇).
"""

from __future__ import annotations

import sysconfig
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FigureError
from nlpik.figure import load_figure
from nlpik.figure.urdf import load_urdf
from nlpik.kinematics.fk import kinematics

pin = pytest.importorskip("pinocchio")

ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"
URDFS = {
    "talos": "talos_data/robots/talos_full_v2.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "go2": "go2_description/urdf/go2.urdf",
}


def pin_q(model, figure, q: np.ndarray) -> np.ndarray:
    """pinocchio's configuration of nlpik's joint vector q (free flyer: xyz, quaternion xyzw;
    continuous joints: cos, sin)."""
    out = np.zeros(model.nq)
    for jid in range(1, model.njoints):
        name, j = model.names[jid], model.joints[jid]
        i = j.idx_q
        if j.nq == 7:
            t = q[figure.dof_slice("root_xyz")]
            v = q[figure.dof_slice("root_rot")]
            out[i : i + 3] = t
            out[i + 3 : i + 7] = Rotation.from_rotvec(v).as_quat()  # x, y, z, w
        elif j.nq == 2:
            a = q[figure.dof_slice(name)][0]
            out[i : i + 2] = np.cos(a), np.sin(a)
        else:
            out[i : i + j.nq] = q[figure.dof_slice(name)]
    return out


@pytest.fixture(scope="module", params=sorted(URDFS))
def robot(request):
    path = ROBOTS / URDFS[request.param]
    if not path.exists():
        pytest.fail(f"example-robot-data is not installed ({path}); pip install -e '.[test]'")
    figure = load_urdf(path, floating_base=True, mimic=False)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    return figure, model


def test_com_equals_pinocchio_at_random_configurations(robot):
    figure, model = robot
    data = model.createData()
    kin = kinematics(figure)
    assert figure.total_mass == pytest.approx(pin.computeTotalMass(model), abs=1e-12)
    rng = np.random.default_rng(3)
    Q = figure.random_q(rng, n=12, unbounded_range=2.0)
    batch = kin.com(Q)
    for q, c_batch in zip(Q, batch, strict=True):
        expected = pin.centerOfMass(model, data, pin_q(model, figure, q))
        np.testing.assert_allclose(kin.com(q), expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c_batch, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["talos", "solo12"])
def test_com_jacobian_equals_pinocchio_on_a_fixed_base(name):
    import casadi as ca

    path = ROBOTS / URDFS[name]
    figure = load_urdf(path, mimic=False)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    kin = kinematics(figure)
    J = ca.Function("J", [kin.q], [ca.jacobian(kin.com_sym(kin.q), kin.q)])
    for q in figure.random_q(np.random.default_rng(5), n=4):
        pq = pin_q(model, figure, q)
        Jp = pin.jacobianCenterOfMass(model, data, pq)
        # pinocchio leaves the body welded to its universe out of a fixed base's mass, so compare
        # the mass-weighted Jacobians M ∂c/∂q, which the fixed link does not change
        mine = np.asarray(J(q)) * figure.total_mass
        theirs = Jp * pin.computeTotalMass(model)
        # pinocchio's columns follow its velocity vector; map them to nlpik's joint order
        cols = [model.joints[model.getJointId(n)].idx_v for n in figure.dof_names]
        np.testing.assert_allclose(mine, theirs[:, cols], rtol=0, atol=1e-11)


def test_a_figure_without_masses_has_no_centre_of_mass():
    with pytest.raises(FigureError, match="no mass model"):
        kinematics(load_figure("panda")).com(np.zeros(7))


def test_undeclared_links_are_listed_and_massless_declares_them():
    path = ROBOTS / "human_description/robots/human.urdf"
    figure = load_urdf(path)
    missing = [m.name for m in figure.masses if not m.declared]
    assert "left_upperleg_virtual" in missing
    assert all(m.declared for m in load_urdf(path, massless=True).masses)
