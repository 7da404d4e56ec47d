"""Forward kinematics against closed forms, an independent numpy/scipy FK, and finite
differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FigureError
from nlpik.figure import Figure, Joint, Site, chain, fixed, humanoid, octopus, prismatic, revolute
from nlpik.kinematics import kinematics


# ---- an independent FK: 4×4 products of scipy rotation matrices ------------------------------
def _T(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def reference_fk(fig: Figure, q: np.ndarray) -> tuple[dict, dict]:
    """World transforms {name: 4×4} of links and sites, written without nlpik's spatial code."""
    links: dict[str, np.ndarray] = {}
    k = 0
    for j in fig.joints:  # parents first
        parent = np.eye(4) if j.parent is None else links[j.parent]
        T = parent @ _T(
            Rotation.from_quat(j.origin_quat, scalar_first=True).as_matrix(), j.origin_xyz
        )
        for a in j.axes:
            if j.type == "revolute":
                T = T @ _T(Rotation.from_rotvec(np.array(a) * q[k]).as_matrix(), np.zeros(3))
            else:
                T = T @ _T(np.eye(3), np.array(a) * q[k])
            k += 1
        links[j.name] = T
    sites = {}
    for s in fig.sites:
        parent = np.eye(4) if s.parent is None else links[s.parent]
        sites[s.name] = parent @ _T(
            Rotation.from_quat(s.quat, scalar_first=True).as_matrix(), s.xyz
        )
    return links, sites


def random_tree(seed: int, n: int = 12) -> Figure:
    """A random tree of revolute (1–3 oblique axes), prismatic and fixed joints, given shuffled."""
    rng = np.random.default_rng(seed)
    joints, names = [], []
    for i in range(n):
        parent = None if i == 0 or rng.random() < 0.1 else names[rng.integers(len(names))]
        kind = rng.choice(["revolute", "revolute", "prismatic", "fixed"])
        k = 0 if kind == "fixed" else int(rng.integers(1, 4))
        joints.append(
            Joint(
                f"j{i}",
                parent,
                kind,
                tuple(map(tuple, rng.normal(size=(k, 3)))),
                tuple(rng.normal(size=3) * 0.3),
                tuple(rng.normal(size=4)),
            )
        )
        names.append(f"j{i}")
    sites = [
        Site(
            f"s{i}",
            names[rng.integers(n)],
            tuple(rng.normal(size=3) * 0.2),
            tuple(rng.normal(size=4)),
        )
        for i in range(5)
    ] + [Site("world_site", None, (0.1, 0.2, 0.3), (0.0, 1.0, 0.0, 0.0))]
    order = rng.permutation(n)
    return Figure(f"random-{seed}", tuple(joints[i] for i in order), tuple(sites))


def _fd_jacobian(f, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(len(q)):
        dq = np.zeros_like(q)
        dq[i] = h
        cols.append((f(q + dq) - f(q - dq)) / (2 * h))
    return np.stack(cols, axis=1)


# ---- closed form ---------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 3, 7])
def test_planar_chain_tip_is_sum_of_link_vectors(n):
    length = 1.3
    fig = chain(n, length=length, axes="z")
    L = length / n
    kin = kinematics(fig)
    rng = np.random.default_rng(n)
    for q in rng.uniform(-2.5, 2.5, size=(5, n)):
        phi = np.cumsum(q)
        P, R = kin.sites(q)
        tip = P[fig.site_index["tip"]]
        np.testing.assert_allclose(
            tip, [L * np.cos(phi).sum(), L * np.sin(phi).sum(), 0.0], atol=1e-12
        )
        np.testing.assert_allclose(
            R[fig.site_index["tip"]], Rotation.from_rotvec([0, 0, phi[-1]]).as_matrix(), atol=1e-12
        )
        m = n // 2 + 1  # the mid site sits at the end of link n//2
        np.testing.assert_allclose(
            P[fig.site_index["mid"]][:2],
            [L * np.cos(phi[:m]).sum(), L * np.sin(phi[:m]).sum()],
            atol=1e-12,
        )


def test_straight_chain_at_zero_reaches_its_length_along_x():
    fig = chain(20, length=2.0)
    P, _ = kinematics(fig).sites(np.zeros(20))
    np.testing.assert_allclose(P[fig.site_index["tip"]], [2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(P[fig.site_index["base"]], [0.0, 0.0, 0.0])


# ---- against the independent FK ----------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_random_trees_match_independent_fk(seed):
    fig = random_tree(seed)
    kin = kinematics(fig)
    rng = np.random.default_rng(100 + seed)
    for q in rng.uniform(-3, 3, size=(3, fig.dof)):
        links, sites = reference_fk(fig, q)
        P, R = kin.links(q)
        for i, j in enumerate(fig.joints):
            np.testing.assert_allclose(P[i], links[j.name][:3, 3], atol=1e-12, err_msg=j.name)
            np.testing.assert_allclose(R[i], links[j.name][:3, :3], atol=1e-12, err_msg=j.name)
        P, R = kin.sites(q)
        for i, s in enumerate(fig.sites):
            np.testing.assert_allclose(P[i], sites[s.name][:3, 3], atol=1e-12, err_msg=s.name)
            np.testing.assert_allclose(R[i], sites[s.name][:3, :3], atol=1e-12, err_msg=s.name)
            np.testing.assert_allclose(
                kin.pose(q, s.name), sites[s.name], atol=1e-12, err_msg=s.name
            )


@pytest.mark.parametrize(
    "fig",
    [chain(7), chain(12, axes="zyx"), octopus(3, 4), humanoid(hands=True)],
    ids=lambda f: f.name,
)
def test_builtin_figures_match_independent_fk(fig):
    q = fig.random_q(5)
    _, sites = reference_fk(fig, q)
    P, R = kinematics(fig).sites(q)
    for i, s in enumerate(fig.sites):
        np.testing.assert_allclose(P[i], sites[s.name][:3, 3], atol=1e-12, err_msg=s.name)
        np.testing.assert_allclose(R[i], sites[s.name][:3, :3], atol=1e-12, err_msg=s.name)


def test_world_site_does_not_move():
    fig = random_tree(0)
    kin = kinematics(fig)
    T0, T1 = kin.pose(fig.random_q(1), "world_site"), kin.pose(fig.random_q(2), "world_site")
    np.testing.assert_array_equal(T0, T1)
    np.testing.assert_allclose(T0[:3, 3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(T0[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-15)


# ---- joint motions -----------------------------------------------------------------------------
def test_prismatic_joints_translate_along_their_axes_in_the_joint_frame():
    R0 = Rotation.from_rotvec([0.3, -0.5, 0.9])
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    fig = Figure(
        "slides",
        (
            prismatic("xyz", None, "xyz", xyz=(0.5, 0, 0), quat=R0.as_quat(scalar_first=True)),
            prismatic("oblique", "xyz", [axis], xyz=(0, 0, 0.1)),
        ),
        (Site("end", "oblique"),),
    )
    kin = kinematics(fig)
    q = np.array([0.2, -0.3, 0.7, 0.4])
    P, R = kin.sites(q)
    # the slides translate; they never turn the frame
    expected = np.array([0.5, 0, 0]) + R0.apply(q[:3] + np.array([0, 0, 0.1]) + q[3] * axis)
    np.testing.assert_allclose(P[0], expected, atol=1e-12)
    np.testing.assert_allclose(R[0], R0.as_matrix(), atol=1e-12)
    P2, _ = kin.sites(q + np.array([0, 0, 0, 0.25]))
    np.testing.assert_allclose(P2[0] - P[0], R0.apply(0.25 * axis), atol=1e-12)


@pytest.mark.parametrize("letters", ["zxy", "yxz", "xyz", "zyx", "zyz"])
def test_multi_axis_revolute_rotates_intrinsically_in_axis_order(letters):
    fig = Figure("ball", (revolute("ball", None, letters),), (Site("s", "ball"),))
    kin = kinematics(fig)
    angles = np.array([0.4, -1.1, 0.7])
    _, R = kin.sites(angles)
    np.testing.assert_allclose(
        R[0], Rotation.from_euler(letters.upper(), angles).as_matrix(), atol=1e-12
    )
    # the test can tell the order apart: extrinsic (fixed-axis) composition is a different rotation
    assert not np.allclose(R[0], Rotation.from_euler(letters, angles).as_matrix(), atol=1e-3)


def test_fixed_joint_is_a_rigid_offset():
    R0 = Rotation.from_rotvec([0, 0, np.pi / 2])
    fig = Figure(
        "f",
        (
            revolute("a", None, "z"),
            fixed("b", "a", xyz=(1, 0, 0), quat=R0.as_quat(scalar_first=True)),
        ),
        (Site("s", "b", (1, 0, 0)),),
    )
    P, R = kinematics(fig).sites(np.array([np.pi / 2]))
    # out along y, then back along −x
    np.testing.assert_allclose(P[0], [-1.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(R[0], Rotation.from_rotvec([0, 0, np.pi]).as_matrix(), atol=1e-12)


# ---- the 9D end effector, poses, links vs sites ------------------------------------------------
@pytest.mark.parametrize(
    "fig, site",
    [(chain(7), "tip"), (humanoid(), "eyes"), (octopus(), "arm5_tip")],
    ids=lambda x: getattr(x, "name", x),
)
def test_end_effector_9d_is_position_and_two_orthonormal_axes(fig, site):
    kin = kinematics(fig)
    for q in fig.random_q(3, n=4):
        e = kin.end_effector(q, site)
        T = reference_fk(fig, q)[1][site]
        assert e.shape == (9,)
        np.testing.assert_allclose(e[:3], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(e[3:6], T[:3, 0], atol=1e-12)
        np.testing.assert_allclose(e[6:9], T[:3, 1], atol=1e-12)
        x, y = e[3:6], e[6:9]
        assert abs(x @ x - 1) < 1e-12 and abs(y @ y - 1) < 1e-12 and abs(x @ y) < 1e-12


@pytest.mark.parametrize("fig", [chain(7), humanoid(), random_tree(3)], ids=lambda f: f.name)
def test_pose_is_a_proper_homogeneous_transform(fig):
    kin = kinematics(fig)
    q = fig.random_q(4)
    P, R = kin.sites(q)
    for i, s in enumerate(fig.sites):
        T = kin.pose(q, s.name)
        assert T.shape == (4, 4)
        np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(T[:3, :3], R[i], atol=1e-14)
        np.testing.assert_allclose(T[:3, 3], P[i], atol=1e-14)


def test_site_frames_are_link_frames_times_site_offsets():
    fig = humanoid(hands=True)
    kin = kinematics(fig)
    q = fig.random_q(8)
    PL, RL = kin.links(q)
    PS, RS = kin.sites(q)
    assert PL.shape == (len(fig.joints), 3) and RL.shape == (len(fig.joints), 3, 3)
    assert PS.shape == (len(fig.sites), 3) and RS.shape == (len(fig.sites), 3, 3)
    for i, s in enumerate(fig.sites):
        li = fig.joint_index[s.parent]
        Rs = Rotation.from_quat(s.quat, scalar_first=True).as_matrix()
        np.testing.assert_allclose(
            PS[i], PL[li] + RL[li] @ np.array(s.xyz), atol=1e-12, err_msg=s.name
        )
        np.testing.assert_allclose(RS[i], RL[li] @ Rs, atol=1e-12, err_msg=s.name)


# ---- batches -----------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 4])
def test_batched_fk_equals_per_sample_fk(n):
    fig = random_tree(4)
    kin = kinematics(fig)
    Q = fig.random_q(9, n=n)
    PS, RS = kin.sites(Q)
    PL, RL = kin.links(Q)
    T = kin.pose(Q, "s2")
    E = kin.end_effector(Q, "s2")
    assert PS.shape == (n, len(fig.sites), 3) and RS.shape == (n, len(fig.sites), 3, 3)
    assert PL.shape == (n, len(fig.joints), 3) and RL.shape == (n, len(fig.joints), 3, 3)
    assert T.shape == (n, 4, 4) and E.shape == (n, 9)
    for a, q in enumerate(Q):
        links, sites = reference_fk(fig, q)
        for i, s in enumerate(fig.sites):
            np.testing.assert_allclose(PS[a, i], sites[s.name][:3, 3], atol=1e-12)
            np.testing.assert_allclose(RS[a, i], sites[s.name][:3, :3], atol=1e-12)
        for i, j in enumerate(fig.joints):
            np.testing.assert_allclose(PL[a, i], links[j.name][:3, 3], atol=1e-12)
            np.testing.assert_allclose(RL[a, i], links[j.name][:3, :3], atol=1e-12)
        np.testing.assert_allclose(T[a], sites["s2"], atol=1e-12)
        np.testing.assert_allclose(E[a], kin.end_effector(q, "s2"), atol=1e-14)


def test_batched_jacobian_equals_per_sample_jacobian():
    fig = random_tree(2)
    kin = kinematics(fig)
    Q = fig.random_q(10, n=3)
    J = kin.jacobian(Q, "s0")
    assert J.shape == (3, 9, fig.dof)
    for a, q in enumerate(Q):
        np.testing.assert_allclose(
            J[a], _fd_jacobian(lambda x: kin.end_effector(x, "s0"), q), atol=1e-7
        )
    assert kin.jacobian(Q[:1], "s0").shape == (1, 9, fig.dof)


# ---- Jacobian ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "fig, site",
    [
        (chain(7), "tip"),
        (humanoid(), "left_hand"),
        (humanoid(), "eyes"),
        (octopus(), "arm3_tip"),
        (random_tree(5), "s1"),
    ],
    ids=lambda x: getattr(x, "name", x),
)
def test_jacobian_matches_central_finite_differences(fig, site):
    kin = kinematics(fig)
    q = fig.random_q(11)
    J = kin.jacobian(q, site)
    assert J.shape == (9, fig.dof)
    Jfd = _fd_jacobian(lambda x: kin.end_effector(x, site), q)
    np.testing.assert_allclose(J, Jfd, atol=1e-7)
    # joints off the site's chain do not move it
    on_chain = np.zeros(fig.dof, dtype=bool)
    for name in fig.chain_to(site):
        on_chain[fig.dof_slice(name)] = True
    assert np.all(J[:, ~on_chain] == 0.0)
    assert np.abs(J[:3, on_chain]).sum() > 0


def test_position_jacobian_of_planar_chain_matches_closed_form():
    n, L = 5, 0.2
    fig = chain(n, length=n * L, axes="z")
    q = np.array([0.3, -0.7, 1.1, 0.2, -0.4])
    phi = np.cumsum(q)
    # ∂tip/∂q_i = Σ_{k ≥ i} L (−sin φ_k, cos φ_k)
    expected = np.array(
        [
            [-L * np.sin(phi[i:]).sum() for i in range(n)],
            [L * np.cos(phi[i:]).sum() for i in range(n)],
        ]
    )
    np.testing.assert_allclose(kinematics(fig).jacobian(q, "tip")[:2], expected, atol=1e-12)


# ---- caching, errors, symbols ------------------------------------------------------------------
def test_kinematics_is_cached_per_figure():
    fig = chain(5)
    assert kinematics(fig) is kinematics(fig)
    assert kinematics(chain(5)) is not kinematics(fig)
    with pytest.raises(FigureError, match="needs a Figure; got str"):
        kinematics("chain-5")


@pytest.mark.parametrize("call", ["sites", "links", "pose", "end_effector", "jacobian"])
@pytest.mark.parametrize("q", [np.zeros(6), np.zeros(8), np.zeros((3, 6))])
def test_wrong_length_q_raises_figure_error(call, q):
    kin = kinematics(chain(7))
    args = (q,) if call in ("sites", "links") else (q, "tip")
    with pytest.raises(FigureError, match="7 entries"):
        getattr(kin, call)(*args)


def test_unknown_site_raises_figure_error_listing_sites():
    kin = kinematics(chain(3))
    with pytest.raises(FigureError, match=r"no site 'hand'; valid sites: 'base', 'mid', 'tip'"):
        kin.pose(np.zeros(3), "hand")
    with pytest.raises(FigureError, match="no site 'hand'"):
        kin.site_sym("hand", ca.SX.sym("q", 3))


@pytest.mark.parametrize("sym", [ca.SX.sym, ca.MX.sym], ids=["SX", "MX"])
def test_symbolic_site_evaluates_to_numeric_fk(sym):
    fig = humanoid()
    kin = kinematics(fig)
    x = sym("x", fig.dof)  # a fresh symbol, not the one the Kinematics was built with
    R, p = kin.site_sym("right_hand", x)
    f = ca.Function("f", [x], [R, p])
    for q in fig.random_q(12, n=3):
        Rn, pn = f(q)
        T = reference_fk(fig, q)[1]["right_hand"]
        np.testing.assert_allclose(np.array(Rn), T[:3, :3], atol=1e-12)
        np.testing.assert_allclose(np.array(pn).ravel(), T[:3, 3], atol=1e-12)
    # derivatives flow through the symbols
    Jf = ca.Function("J", [x], [ca.jacobian(p, x)])
    q = fig.random_q(13)
    np.testing.assert_allclose(np.array(Jf(q)), kin.jacobian(q, "right_hand")[:3], atol=1e-12)
