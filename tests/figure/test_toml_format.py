"""nlpik TOML figure files: exact round trips, hand-written files, error key paths."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from nlpik.errors import FileFormatError
from nlpik.figure import Figure, Joint, Site, builtin_figure, humanoid, load_figure, save_figure
from nlpik.figure.toml_format import figure_to_toml, load_figure_toml, save_figure_toml
from nlpik.kinematics.fk import kinematics


@pytest.mark.parametrize("name", ["chain-7", "humanoid", "humanoid-hands", "octopus", "panda"])
def test_builtin_figures_round_trip_exactly(tmp_path, name):
    fig = builtin_figure(name)
    path = save_figure(fig, tmp_path / f"{name}.toml")
    back = load_figure(path)
    assert back.name == fig.name
    assert back.joints == fig.joints
    assert back.sites == fig.sites
    assert back == fig
    assert back.meta["source"] == str(path)


def test_floating_humanoid_round_trips_and_keeps_scalar_meta(tmp_path):
    fig = humanoid(root="floating")
    back = load_figure_toml(save_figure_toml(fig, tmp_path / "h.toml"))
    assert back == fig
    assert back.meta["root"] == "floating" and back.meta["hands"] is False


def test_infinite_limits_round_trip(tmp_path):
    fig = Figure(
        "inf",
        (
            Joint("free", None, "revolute", ((0, 0, 1), (1, 0, 0))),
            Joint("half", "free", "prismatic", ((0, 1, 0),), lower=0.0),
        ),
    )
    text = figure_to_toml(fig)
    assert "lower = [-inf, -inf]" in text and "upper = [inf]" in text
    back = load_figure_toml(save_figure_toml(fig, tmp_path / "inf.toml"))
    assert back.joint("free").lower == (-math.inf, -math.inf)
    assert back.joint("half").upper == (math.inf,)
    assert back.joint("half").lower == (0.0,)


def test_random_figures_round_trip_to_the_last_bits(tmp_path):
    # Arbitrary (not power-of-two friendly) numbers; quaternions and axes are renormalised on
    # load, so they may move by an ulp, everything else must be bit-identical.
    rng = np.random.default_rng(3)
    joints, sites = [], []
    for i in range(12):
        parent = None if i == 0 else f"j{rng.integers(0, i)}"
        k = int(rng.integers(1, 4))
        lo = -rng.uniform(0.1, 3, k)
        hi = rng.uniform(0.1, 3, k)
        jtype = ["revolute", "prismatic", "fixed"][i % 3]
        limits = (None, None) if jtype == "fixed" else (lo, hi)
        joints.append(
            Joint(
                f"j{i}",
                parent,
                jtype,
                tuple(map(tuple, rng.normal(size=(k, 3)))),
                rng.normal(size=3),
                rng.normal(size=4),
                *limits,
            )
        )
        sites.append(Site(f"s{i}", f"j{i}", rng.normal(size=3), rng.normal(size=4)))
    fig = Figure('random "quoted" \\ name ü', tuple(joints), tuple(sites))
    back = load_figure_toml(save_figure_toml(fig, tmp_path / "r.toml"))
    assert back.name == fig.name
    for a, b in zip(fig.joints, back.joints, strict=True):
        assert (a.name, a.parent, a.type, a.origin_xyz, a.lower, a.upper, a.rest) == (
            b.name,
            b.parent,
            b.type,
            b.origin_xyz,
            b.lower,
            b.upper,
            b.rest,
        )
        np.testing.assert_allclose(b.origin_quat, a.origin_quat, rtol=0, atol=4e-16)
        np.testing.assert_allclose(
            np.reshape(b.axes, (-1, 3)), np.reshape(a.axes, (-1, 3)), rtol=0, atol=4e-16
        )
    q = fig.random_q(1)
    np.testing.assert_allclose(
        kinematics(back).sites(q)[0], kinematics(fig).sites(q)[0], atol=1e-12
    )


def test_written_text_is_plain_toml_with_expected_tables():
    doc = tomllib.loads(figure_to_toml(builtin_figure("chain-3")))
    assert doc["format"] == "nlpik-figure" and doc["version"] == 1
    assert doc["figure"]["name"] == "chain-3"
    assert [j["name"] for j in doc["joint"]] == ["j0", "j1", "j2"]
    assert "parent" not in doc["joint"][0] and doc["joint"][1]["parent"] == "j0"
    assert doc["joint"][1]["axes"] == [[0.0, 1.0, 0.0]]
    assert [s["name"] for s in doc["site"]] == ["base", "mid", "tip"]


def test_hand_written_file_with_defaults_letters_and_scalar_limits(tmp_path):
    path = tmp_path / "hand.toml"
    path.write_text("""
[figure]
name = "arm"

[[joint]]
name = "shoulder"
axes = "zy"
xyz = [0.0, 0.0, 1.0]
lower = [-1.0, -0.5]
upper = [1.0, 0.5]

[[joint]]
name = "elbow"
parent = "shoulder"
axes = "y"
xyz = [0.3, 0.0, 0.0]
lower = -2.0
upper = 0.0

[[site]]
name = "hand"
parent = "elbow"
xyz = [0.25, 0.0, 0.0]
""")
    fig = load_figure(path)
    assert fig.dof == 3
    assert fig.joint("shoulder").axes == ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
    assert fig.joint("elbow").lower == (-2.0,) and fig.joint("elbow").rest == (0.0,)
    # pitch about +y by t maps x to (cos t, 0, -sin t)
    p = kinematics(fig).pose([0.0, 0.0, -0.5], "hand")[:3, 3]
    np.testing.assert_allclose(
        p, [0.3 + 0.25 * math.cos(-0.5), 0, 1.0 + 0.25 * math.sin(0.5)], atol=1e-12
    )


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ('[[joint]]\nname = "a"\naxes = "zq"\n', ["joint[0].axes", "'zq'", "letters are x, y, z"]),
        (
            '[[joint]]\nname = "a"\n[[joint]]\nname = "b"\naxes = [[1.0, 0.0]]\n',
            ["joint[1].axes", "1 to 3 axes"],
        ),
        (
            '[[joint]]\nname = "a"\ntype = "spherical"\n',
            ["joint[0].type", "'spherical'", "revolute, prismatic, ball, fixed"],
        ),
        (
            '[[joint]]\nname = "a"\nxyz = [0.0, "one", 0.0]\n',
            ["joint[0].xyz", "list of 3 finite numbers"],
        ),
        ('[[joint]]\nname = "a"\nquat = [1.0, 0.0, 0.0]\n', ["joint[0].quat", "list of 4"]),
        ('[[joint]]\nname = "a"\naxes = "zy"\nlower = [-1.0]\n', ["joint[0].lower", "list of 2"]),
        ('[[joint]]\nname = "a"\nrest = [inf]\n', ["joint[0].rest", "finite"]),
        (
            '[[joint]]\nname = "a"\nlower = 1.0\nupper = 0.0\n',
            ["joint[0]", "lower limit 1.0 > upper limit 0.0"],
        ),
        ('[[joint]]\nparent = "x"\n', ["joint[0].name is missing"]),
        (
            '[[joint]]\nname = "a"\nlimit = 3\n',
            ["unknown key 'limit' in joint[0]", "'lower'", "'upper'"],
        ),
        ('[[joint]]\nname = "a"\nparent = "ghost"\n', ["joint 'a' has unknown parent 'ghost'"]),
        (
            '[[joint]]\nname = "a"\ntype = "fixed"\naxes = "z"\n',
            ["joint[0].axes", "fixed joint has no axes"],
        ),
        ('[[site]]\nname = "s"\nxyz = [1.0]\n', ["site[0].xyz", "list of 3"]),
        ("[[site]]\nname = 5\n", ["site[0].name = 5", "non-empty string"]),
        (
            '[[shape]]\nname = "c"\nradius = -0.1\n',
            ["shape[0]", "capsule 'c': radius must be finite and >= 0 [m]; got -0.1"],
        ),
        ('[[mass]]\nname = "m"\nmass = -1.0\n', ["mass[0]", "mass must be finite and >= 0"]),
        ('[[mass]]\nname = "m"\nmass = 1.0\nparent = "ghost"\n', ["unknown parent joint"]),
        ("joints = []\n", ["unknown key 'joints' in top level", "'joint'"]),
        ('format = "urdf"\n', ["format = 'urdf'", "'nlpik-figure'"]),
        ("version = 7\n", ["version = 7", "reads version 1"]),
        ('[figure]\nname = "x"\ncolour = "red"\n', ["unknown key 'colour' in figure"]),
        ("[[joint]\nname = 'a'\n", ["not valid TOML", "line 1"]),
    ],
)
def test_malformed_toml_names_file_key_path_and_valid_values(tmp_path, text, needles):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        load_figure_toml(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ")
    for needle in needles:
        assert needle in msg


def test_missing_file(tmp_path):
    with pytest.raises(FileFormatError, match=r"gone\.toml: no such"):
        load_figure_toml(tmp_path / "gone.toml")
