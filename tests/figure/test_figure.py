"""Joints, sites and figures: validation errors, ordering, the θ layout, and the built-in
figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nlpik.errors import FigureError
from nlpik.figure import (
    BUILTIN_FIGURES,
    Figure,
    Joint,
    Site,
    builtin_figure,
    chain,
    fixed,
    humanoid,
    octopus,
    prismatic,
    revolute,
)
from nlpik.kinematics import kinematics

NAN, INF = float("nan"), float("inf")


# ---- joint and site validation ------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(axes=((0.0, 0.0, 0.0),)), r"joint 'elbow'.*axis 0 is zero"),
        (dict(axes=((1.0, 0, 0), (0, 0, 0))), r"joint 'elbow'.*axis 1 is zero"),
        (dict(axes=((NAN, 0.0, 1.0),)), r"joint 'elbow'.*axes must be finite"),
        (dict(axes=((INF, 0.0, 1.0),)), r"joint 'elbow'.*axes must be finite"),
        (dict(axes=((1.0, 0.0),)), r"joint 'elbow'.*axes must be 3-vectors"),
        (dict(axes=((1, 0, 0),) * 4), r"joint 'elbow'.*1 to 3 axes; got 4"),
        (dict(axes=()), r"joint 'elbow'.*1 to 3 axes; got 0"),
        (dict(lower=1.0, upper=-1.0), r"joint 'elbow'.*lower limit 1.0 > upper limit -1.0"),
        (dict(lower=NAN), r"joint 'elbow'.*NaN"),
        (dict(upper=NAN), r"joint 'elbow'.*NaN"),
        (dict(lower=(0.0, 0.0)), r"joint 'elbow'.*lower must be a number or 1 numbers"),
        (dict(upper="high"), r"joint 'elbow'.*upper must be a number"),
        (dict(lower=-1.0, upper=1.0, rest=2.0), r"joint 'elbow'.*rest value 2.0.*outside"),
        (dict(rest=NAN), r"joint 'elbow'.*rest value nan"),
        (dict(rest=INF), r"joint 'elbow'.*rest value inf"),
        (dict(lower=1.0, upper=INF), None),  # valid: the default rest is clipped into the limits
        (dict(origin_xyz=(0.0, NAN, 0.0)), r"joint 'elbow': origin_xyz must be finite"),
        (dict(origin_xyz=(0.0, INF, 0.0)), r"joint 'elbow': origin_xyz must be finite"),
        (dict(origin_xyz=(0.0, 1.0)), r"joint 'elbow': origin_xyz must have 3 numbers"),
        (
            dict(origin_quat=(0.0, 0.0, 0.0, 0.0)),
            r"joint 'elbow': origin_quat is a zero quaternion",
        ),
        (dict(origin_quat=(1.0, NAN, 0.0, 0.0)), r"joint 'elbow': origin_quat must be finite"),
        (
            dict(type="spherical"),
            r"joint 'elbow': unknown type 'spherical'; "
            r"valid types: revolute, prismatic, ball, fixed",
        ),
    ],
)
def test_bad_joint_raises_figure_error_naming_the_joint(kwargs, message):
    if message is None:
        j = Joint("elbow", None, **kwargs)
        assert j.rest == (1.0,)
        return
    with pytest.raises(FigureError, match=message):
        Joint("elbow", None, **kwargs)


@pytest.mark.parametrize("name", ["", None, 3])
def test_joint_and_site_names_must_be_non_empty_strings(name):
    with pytest.raises(FigureError, match="non-empty string"):
        Joint(name, None)
    with pytest.raises(FigureError, match="non-empty string"):
        Site(name, None)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(xyz=(0.0, 0.0, INF)), r"site 'hand': xyz must be finite"),
        (dict(xyz=(NAN, 0.0, 0.0)), r"site 'hand': xyz must be finite"),
        (dict(quat=(0.0, 0.0, 0.0, 0.0)), r"site 'hand': quat is a zero quaternion"),
    ],
)
def test_bad_site_raises_figure_error_naming_the_site(kwargs, message):
    with pytest.raises(FigureError, match=message):
        Site("hand", None, **kwargs)


def test_axis_letters_must_be_xyz():
    with pytest.raises(FigureError, match=r"axis letters.*'zq'"):
        revolute("j", None, "zq")


def test_joint_normalises_axes_and_quaternion():
    j = Joint("j", None, axes=((0.0, 3.0, 4.0),), origin_quat=(2.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(j.axes, [[0.0, 0.6, 0.8]])
    assert j.origin_quat == (1.0, 0.0, 0.0, 0.0)


def test_fixed_joint_has_no_dof_and_ignores_axes():
    j = Joint("f", None, "fixed", axes=((1.0, 0, 0),))
    assert j.dof == 0 and j.axes == () and j.dof_names == () and j.lower == ()


def test_per_axis_limits_broadcast_a_scalar():
    j = revolute("ball", None, "zxy", lower=-1.0, upper=(0.5, 1.0, 2.0), rest=(0.1, 0.2, 0.3))
    assert (
        j.lower == (-1.0, -1.0, -1.0) and j.upper == (0.5, 1.0, 2.0) and j.rest == (0.1, 0.2, 0.3)
    )
    assert j.dof_names == ("ball[0]", "ball[1]", "ball[2]")


# ---- figure validation ------------------------------------------------------------------------
def _two_links():
    return [revolute("a", None), revolute("b", "a", xyz=(1, 0, 0))]


@pytest.mark.parametrize(
    "joints, sites, message",
    [
        (_two_links() + [revolute("a", "b")], [], r"duplicate joint name 'a'; joint names must be"),
        (
            _two_links(),
            [Site("tip", "b"), Site("tip", "a")],
            r"duplicate site name 'tip'; site names",
        ),
        (
            _two_links() + [revolute("c", "nowhere")],
            [],
            r"joint 'c' has unknown parent 'nowhere'; valid parents: None",
        ),
        (
            _two_links(),
            [Site("tip", "bb")],
            r"site 'tip' has unknown parent joint 'bb' \(did you mean 'b'\?\); "
            r"valid: None .*'a', 'b'",
        ),
        (
            [revolute("a", "b"), revolute("b", "c"), revolute("c", "a")],
            [],
            r"cycle: a -> b -> c -> a",
        ),
        ([revolute("root", None), revolute("self", "self")], [], r"cycle: self -> self"),
    ],
)
def test_bad_figure_raises_figure_error_naming_the_item(joints, sites, message):
    with pytest.raises(FigureError, match=message):
        Figure("f", tuple(joints), tuple(sites))


def test_unknown_parent_message_lists_valid_parents():
    with pytest.raises(FigureError) as err:
        Figure("f", (revolute("hip", None), revolute("knee", "hip"), revolute("ankle", "kne")))
    assert "'hip'" in str(err.value) and "'knee'" in str(err.value) and "'kne'" in str(err.value)


def test_joints_given_children_first_are_ordered_parents_first():
    given = (
        revolute("hand", "forearm"),
        revolute("forearm", "upper"),
        revolute("upper", None),
        revolute("toe", "foot"),
        revolute("foot", None),
    )
    fig = Figure("f", given)
    order = [j.name for j in fig.joints]
    assert sorted(order) == sorted(j.name for j in given)
    for j in fig.joints:
        if j.parent is not None:
            assert order.index(j.parent) < order.index(j.name), order
    assert order == ["upper", "forearm", "hand", "foot", "toe"]


def test_siblings_keep_the_given_order():
    fig = Figure(
        "f",
        (
            revolute("root", None),
            revolute("c2", "root"),
            revolute("c1", "root"),
            revolute("c3", "root"),
        ),
    )
    assert fig.children["root"] == ("c2", "c1", "c3")
    assert fig.children[None] == ("root",)


# ---- θ layout ---------------------------------------------------------------------------------
@pytest.fixture
def small_tree() -> Figure:
    return Figure(
        "tree",
        (
            revolute(
                "shoulder",
                "torso",
                "yxz",
                lower=(-1, -2, -3),
                upper=(1, 2, 3),
                rest=(0.1, 0.2, 0.3),
            ),
            fixed("torso", None, xyz=(0, 0, 1)),
            revolute("elbow", "shoulder", "y", lower=-2.5, upper=0.0),
            prismatic("slide", "torso", "x", lower=0.0, upper=0.4, rest=0.1),
        ),
        (Site("hand", "elbow", (0, 0, -0.3)), Site("origin", None)),
    )


def test_dof_layout_follows_topological_joint_order(small_tree):
    fig = small_tree
    assert [j.name for j in fig.joints] == ["torso", "shoulder", "elbow", "slide"]
    assert fig.dof == 5
    assert fig.dof_slice("torso") == slice(0, 0)
    assert fig.dof_slice("shoulder") == slice(0, 3)
    assert fig.dof_slice("elbow") == slice(3, 4)
    assert fig.dof_slice("slide") == slice(4, 5)
    assert fig.dof_names == ("shoulder[0]", "shoulder[1]", "shoulder[2]", "elbow", "slide")
    assert fig.dof_index == {
        "shoulder[0]": 0,
        "shoulder[1]": 1,
        "shoulder[2]": 2,
        "elbow": 3,
        "slide": 4,
    }
    np.testing.assert_array_equal(fig.lower, [-1, -2, -3, -2.5, 0.0])
    np.testing.assert_array_equal(fig.upper, [1, 2, 3, 0.0, 0.4])
    np.testing.assert_array_equal(fig.rest, [0.1, 0.2, 0.3, 0.0, 0.1])


def test_lookups_of_unknown_names_list_valid_names(small_tree):
    with pytest.raises(
        FigureError, match=r"no joint 'wrist'; valid joints: 'torso', 'shoulder', 'elbow', 'slide'"
    ):
        small_tree.dof_slice("wrist")
    with pytest.raises(FigureError, match=r"no site 'foot'; valid sites: 'hand', 'origin'"):
        small_tree.site("foot")


def test_chain_to_lists_joints_from_root(small_tree):
    assert small_tree.chain_to("hand") == ("torso", "shoulder", "elbow")
    assert small_tree.chain_to("slide") == ("torso", "slide")
    assert small_tree.chain_to("origin") == ()


@pytest.mark.parametrize(
    "q, message",
    [
        (np.zeros(4), r"5 entries.*shape \(4,\)"),
        (np.zeros((3, 6)), r"5 entries.*shape \(3, 6\)"),
        ([0, 0, NAN, 0, INF], r"non-finite entries at \[2, 4\]"),
    ],
)
def test_check_q_rejects_wrong_length_and_non_finite(small_tree, q, message):
    with pytest.raises(FigureError, match=message):
        small_tree.check_q(q)


def test_random_q_lies_within_limits_and_bounds_unlimited_axes():
    fig = Figure("f", (revolute("a", None, "z", lower=-0.5, upper=0.2), revolute("b", "a")))
    q = fig.random_q(0, n=500, unbounded_range=1.0)
    assert q.shape == (500, 2)
    assert np.all((q[:, 0] >= -0.5) & (q[:, 0] <= 0.2))
    assert np.all(np.abs(q[:, 1]) <= 1.0) and q[:, 1].std() > 0.4
    np.testing.assert_array_equal(fig.random_q(3), fig.random_q(3))


# ---- built-in figures -------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 7, 1000])
def test_chain_has_n_dof_and_base_mid_tip_sites(n):
    fig = chain(n)
    assert fig.dof == n and len(fig.joints) == n
    assert [s.name for s in fig.sites] == ["base", "mid", "tip"]
    assert fig.chain_to("tip") == tuple(f"j{i}" for i in range(n))


@pytest.mark.parametrize("n", [0, -3, 2.5])
def test_chain_rejects_bad_n(n):
    with pytest.raises(FigureError, match="positive integer"):
        chain(n)


_BODY_SITES = ["left_hand", "right_hand", "left_foot", "right_foot", "head_top", "eyes"]
_FINGERS = ["thumb", "index", "middle", "ring", "pinky"]


def test_humanoid_has_at_least_50_dof_and_body_sites():
    fig = humanoid()
    assert fig.dof >= 50
    names = {s.name for s in fig.sites}
    assert set(_BODY_SITES) <= names


def test_humanoid_with_hands_has_at_least_90_dof_and_fingertip_sites():
    fig = humanoid(hands=True)
    assert fig.dof >= 90
    names = {s.name for s in fig.sites}
    assert set(_BODY_SITES) <= names
    assert {f"{side}_{f}_tip" for side in ("left", "right") for f in _FINGERS} <= names


def test_floating_humanoid_adds_six_dof_at_the_root():
    fixed_root, floating = humanoid(), humanoid(root="floating")
    assert floating.dof == fixed_root.dof + 6
    assert floating.joints[0].parent is None and floating.dof_slice("root_xyz") == slice(0, 3)
    with pytest.raises(FigureError, match=r"'fixed' and 'floating'"):
        humanoid(root="hovering")


def test_octopus_branches_into_eight_arms_with_tips():
    fig = octopus()
    tips = [s.name for s in fig.sites if s.name.endswith("_tip")]
    assert tips == [f"arm{a}_tip" for a in range(8)]
    assert len(fig.children["body_link"]) == 8
    assert fig.dof == 8 * 12
    chains = [fig.chain_to(t) for t in tips]
    assert all(c[0] == "body_link" and len(c) == 13 for c in chains)
    assert len({c[1] for c in chains}) == 8  # eight distinct branches from the body


def test_builtin_figure_parses_size_suffixes():
    assert builtin_figure("chain-30").dof == 30
    fig = builtin_figure("octopus-4x5")
    assert fig.dof == 20 and len([s for s in fig.sites if s.name.endswith("_tip")]) == 4
    assert builtin_figure("octopus-3").dof == 3 * 12
    assert builtin_figure("chain", n=4, length=2.0).dof == 4
    assert builtin_figure("humanoid-hands").dof == humanoid(hands=True).dof


@pytest.mark.parametrize("spec", ["banana", "chains-3", "", "chain-"])
def test_unknown_builtin_names_raise_listing_valid_names(spec):
    with pytest.raises(FigureError) as err:
        builtin_figure(spec)
    for name in BUILTIN_FIGURES:
        assert repr(name) in str(err.value)


def test_builtin_figure_rejects_suffix_and_parameters_it_does_not_take():
    with pytest.raises(FigureError, match="takes no size suffix"):
        builtin_figure("humanoid-3")
    with pytest.raises(FigureError, match="bad parameters for built-in figure 'chain'"):
        builtin_figure("chain", legs=4)


def _all_builtins() -> list[Figure]:
    figs = [
        chain(1),
        chain(7),
        chain(30, axes="zyx"),
        humanoid(),
        humanoid(hands=True),
        humanoid(root="floating"),
        octopus(),
        octopus(3, 4),
    ]
    try:
        figs.append(builtin_figure("panda"))
    except ImportError:  # pragma: no cover - the URDF importer is a separate module
        pass
    return figs


@pytest.mark.parametrize("fig", _all_builtins(), ids=lambda f: f.name)
def test_builtin_rest_pose_lies_within_limits(fig):
    assert fig.rest.shape == (fig.dof,)
    assert np.all(np.isfinite(fig.rest))
    assert np.all(fig.lower <= fig.rest) and np.all(fig.rest <= fig.upper)
    assert np.all(fig.lower < fig.upper)  # every coordinate can move


# ---- left/right symmetry of the humanoid ------------------------------------------------------
_S = np.diag([1.0, -1.0, 1.0])  # the mirror y -> -y (sagittal plane)


def _swap(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


def _mirror_map(fig: Figure) -> tuple[np.ndarray, np.ndarray]:
    """Index permutation and signs with q' = sign * q[perm] the mirror image of pose q.

    A reflection S maps the rotation about axis a by θ to the rotation about −S a by θ (axial
    vectors flip under a reflection) and the translation along a to the one along S a; so a
    coordinate maps to its counterpart's with sign −a'·S a (revolute) or +a'·S a (prismatic).
    """
    perm = np.empty(fig.dof, dtype=int)
    sign = np.empty(fig.dof)
    for j in fig.joints:
        other = fig.joint(_swap(j.name))
        np.testing.assert_allclose(other.origin_xyz, _S @ np.array(j.origin_xyz), err_msg=j.name)
        for k, (a, b) in enumerate(zip(j.axes, other.axes, strict=True)):
            d = float(np.array(b) @ _S @ np.array(a))
            assert abs(abs(d) - 1.0) < 1e-12, (
                f"{j.name}: axis {k} does not mirror onto {other.name}'s"
            )
            i = fig.dof_slice(other.name).start + k
            perm[i] = fig.dof_slice(j.name).start + k
            sign[i] = -d if j.type in ("revolute", "ball") else d  # a rotation vector is axial too
    return perm, sign


@pytest.mark.parametrize(
    "fig", [humanoid(), humanoid(hands=True), humanoid(root="floating")], ids=lambda f: f.name
)
def test_humanoid_limits_are_mirrored_left_right(fig):
    perm, sign = _mirror_map(fig)
    lo = np.minimum(sign * fig.lower[perm], sign * fig.upper[perm])
    hi = np.maximum(sign * fig.lower[perm], sign * fig.upper[perm])
    np.testing.assert_allclose(fig.lower, lo, atol=1e-12)
    np.testing.assert_allclose(fig.upper, hi, atol=1e-12)
    # so the mirror image of any pose within the limits is within the limits too
    q = fig.random_q(0, n=200)
    qm = sign * q[:, perm]
    assert np.all((qm >= fig.lower - 1e-12) & (qm <= fig.upper + 1e-12))


@pytest.mark.parametrize(
    "fig", [humanoid(hands=True), humanoid(root="floating")], ids=lambda f: f.name
)
def test_humanoid_mirrored_pose_gives_mirrored_sites(fig):
    perm, sign = _mirror_map(fig)
    site_perm = [fig.site_index[_swap(s.name)] for s in fig.sites]
    kin = kinematics(fig)
    q = fig.random_q(1, n=5)
    P, R = kin.sites(q)
    Pm, Rm = kin.sites(sign * q[:, perm])
    # site s of the mirrored pose is the mirror image of its counterpart in the original pose
    np.testing.assert_allclose(Pm, P[:, site_perm] @ _S, atol=1e-12)
    np.testing.assert_allclose(Rm, _S @ R[:, site_perm] @ _S, atol=1e-12)
    assert not np.allclose(P[:, site_perm] @ _S, P, atol=1e-3)  # the random pose is not symmetric


def test_humanoid_rest_pose_stands_with_pelvis_one_metre_up():
    fig = humanoid()
    P, _ = kinematics(fig).sites(fig.rest)
    pos = {s.name: P[i] for i, s in enumerate(fig.sites)}
    np.testing.assert_allclose(pos["pelvis"], [0, 0, 1.0], atol=1e-12)
    assert (
        pos["head_top"][2]
        > pos["eyes"][2]
        > pos["chest"][2]
        > pos["pelvis"][2]
        > pos["left_foot"][2]
    )
    assert pos["left_hand"][1] > 0 > pos["right_hand"][1]
    assert pos["left_foot"][2] == pytest.approx(1.0 - 0.08 - 0.43 - 0.42 - 0.07)
    assert math.isclose(pos["left_foot"][1], -pos["right_foot"][1])
