"""MJCF import against MuJoCo itself on real models: dm_control's suite (humanoid, the 56-hinge CMU
humanoid on its free joint, quadruped, manipulator, ...), its CMU walker, and gymnasium's assets.

For each model, random joint vectors within the limits are turned into MuJoCo's qpos (hinge and
slide: θ itself; ball: the quaternion of the rotation vector; free: position and quaternion),
``mj_kinematics`` runs, and every body's and site's frame must equal nlpik's FK within 1e-12; the
body masses and the model's centre of mass must equal MuJoCo's (``body_mass``, ``subtree_com``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from mjcf_models import models_dir

from nlpik.figure.mjcf import load_mjcf
from nlpik.kinematics.fk import kinematics
from nlpik.spatial.rotation_vector import rotvec_to_quat

mujoco = pytest.importorskip("mujoco")

MODELS = [
    "dm_control/suite/humanoid.xml",
    "dm_control/suite/humanoid_CMU.xml",
    "dm_control/suite/quadruped.xml",
    "dm_control/suite/manipulator.xml",
    "dm_control/suite/dog.xml",
    "dm_control/suite/cheetah.xml",
    "dm_control/suite/walker.xml",
    "dm_control/suite/finger.xml",
    "dm_control/locomotion/walkers/assets/humanoid_CMU_V2020.xml",
    "gymnasium/envs/mujoco/assets/ant.xml",
    "gymnasium/envs/mujoco/assets/humanoid.xml",
    "gymnasium/envs/mujoco/assets/half_cheetah.xml",
    "gymnasium/envs/mujoco/assets/pusher.xml",
]


def qpos_of(model, figure, q: np.ndarray) -> np.ndarray:
    """MuJoCo's qpos of nlpik's joint vector q, joint by joint (by name)."""
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        name, adr, kind = model.joint(j).name, model.jnt_qposadr[j], model.jnt_type[j]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            qpos[adr : adr + 3] = q[figure.dof_slice(f"{name or 'root'}_xyz")]
            qpos[adr + 3 : adr + 7] = rotvec_to_quat(q[figure.dof_slice(f"{name or 'root'}_rot")])
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            qpos[adr : adr + 4] = rotvec_to_quat(q[figure.dof_slice(name)])
        else:
            qpos[adr] = q[figure.dof_slice(name)][0]
    return qpos


@pytest.fixture(scope="module", params=MODELS, ids=[m.split("/")[-1] for m in MODELS])
def loaded(request):
    path = models_dir() / request.param
    model = mujoco.MjModel.from_xml_path(str(path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        figure = load_mjcf(path)
    return model, figure


def test_fk_of_every_body_and_site_equals_mujoco(loaded):
    model, figure = loaded
    data = mujoco.MjData(model)
    kin = kinematics(figure)
    names = [s.name for s in figure.sites]
    # nlpik's site of each body and each MJCF site, in MuJoCo's order (unnamed ones too)
    bodies = list(zip(figure.meta["mjcf_bodies"], range(1, model.nbody), strict=True))
    sites = list(zip(figure.meta["mjcf_sites"], range(model.nsite), strict=True))
    for name, b in bodies:
        assert model.body(b).name in (name, name.removesuffix("_body"), "")
    for name, s in sites:
        assert model.site(s).name in (name, "")
    for q in [figure.rest, *figure.random_q(np.random.default_rng(11), n=6)]:
        data.qpos[:] = qpos_of(model, figure, q)
        mujoco.mj_kinematics(model, data)
        P, R = kin.sites(q)
        for name, b in bodies:
            i = names.index(name)
            np.testing.assert_allclose(P[i], data.xpos[b], rtol=0, atol=1e-12, err_msg=name)
            np.testing.assert_allclose(
                R[i], data.xmat[b].reshape(3, 3), rtol=0, atol=1e-12, err_msg=name
            )
        for name, s in sites:
            i = names.index(name)
            np.testing.assert_allclose(P[i], data.site_xpos[s], rtol=0, atol=1e-12, err_msg=name)
            np.testing.assert_allclose(
                R[i], data.site_xmat[s].reshape(3, 3), rtol=0, atol=1e-12, err_msg=name
            )


def test_masses_and_centre_of_mass_equal_mujoco(loaded):
    model, figure = loaded
    masses = {m.name: m for m in figure.masses}
    if not all(m.declared for m in figure.masses):
        pytest.skip(f"{figure.name}: mesh geoms without a mass (their volume needs the mesh)")
    for b, site in enumerate(figure.meta["mjcf_bodies"], start=1):
        name = site if site in masses else site.removesuffix("_body")
        got = masses[name].mass if name in masses else 0.0
        assert got == pytest.approx(model.body_mass[b], rel=1e-12, abs=1e-12), name
    data = mujoco.MjData(model)
    kin = kinematics(figure)
    for q in figure.random_q(np.random.default_rng(2), n=4):
        data.qpos[:] = qpos_of(model, figure, q)
        mujoco.mj_fwdPosition(model, data)
        np.testing.assert_allclose(kin.com(q), data.subtree_com[0], rtol=0, atol=1e-12)
