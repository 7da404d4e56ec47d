"""BVH import: FK of the figure against scipy's Euler angles, the shipped walk, error lines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.errors import FileFormatError
from nlpik.figure import load_figure, sample_path
from nlpik.figure.bvh import load_bvh
from nlpik.kinematics.fk import kinematics

# A skeleton with unusual channel orders: (name, parent, offset, channels, end-site offset).
SKELETON = [
    (
        "Pelvis",
        None,
        (1.0, 2.0, 3.0),
        ["Zposition", "Xposition", "Yposition", "Yrotation", "Xrotation", "Zrotation"],
        None,
    ),
    ("Chest", "Pelvis", (0.0, 10.0, 2.0), ["Xrotation", "Zrotation", "Yrotation"], None),
    ("Head", "Chest", (0.0, 8.0, 0.0), ["Zrotation", "Xrotation", "Yrotation"], (0.0, 5.0, 1.0)),
    (
        "Leg",
        "Pelvis",
        (-4.0, -9.0, 0.0),
        ["Zrotation", "Yrotation", "Xrotation"],
        (0.0, -40.0, 0.0),
    ),
    ("Tail", "Pelvis", (0.0, 0.0, -5.0), [], (0.0, 0.0, -10.0)),
]


def _write_bvh(skeleton, frames: np.ndarray, frame_time: float = 0.04) -> str:
    kids: dict = {}
    for entry in skeleton:
        kids.setdefault(entry[1], []).append(entry)
    out = ["HIERARCHY"]

    def emit(entry):
        name, parent, off, chans, end = entry
        out.append(f"{'ROOT' if parent is None else 'JOINT'} {name}")
        out.append("{")
        out.append("OFFSET " + " ".join(repr(v) for v in off))
        out.append(f"CHANNELS {len(chans)} " + " ".join(chans))
        for child in kids.get(name, []):
            emit(child)
        if end is not None:
            out.extend(["End Site", "{", "OFFSET " + " ".join(repr(v) for v in end), "}"])
        out.append("}")

    emit(kids[None][0])
    out += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time}"]
    out += [" ".join(repr(float(v)) for v in row) for row in frames]
    return "\n".join(out) + "\n"


def _expected_world(
    skeleton, values: np.ndarray, scale: float
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World (R, p) of each joint and end site from one motion line, via scipy intrinsic Euler."""
    world: dict = {}
    col = 0
    for name, parent, off, chans, end in skeleton:
        vals = dict(zip(chans, values[col : col + len(chans)], strict=True))
        col += len(chans)
        rot = [c for c in chans if c.endswith("rotation")]
        # upper-case letters: intrinsic, in the given order
        R_local = (
            Rotation.from_euler(
                "".join(c[0] for c in rot), [vals[c] for c in rot], degrees=True
            ).as_matrix()
            if rot
            else np.eye(3)
        )
        t = scale * np.array([off[i] + vals.get(a + "position", 0.0) for i, a in enumerate("XYZ")])
        if parent is None:
            R, p = R_local, t
        else:
            Rp, pp = world[parent]
            R, p = Rp @ R_local, pp + Rp @ t
        world[name] = (R, p)
        if end is not None:
            world[name + "_end"] = (R, p + R @ (scale * np.asarray(end)))
    return world


def test_figure_fk_matches_scipy_euler_chain(tmp_path):
    rng = np.random.default_rng(11)
    width = sum(len(e[3]) for e in SKELETON)
    frames = rng.uniform(-170, 170, size=(5, width))
    path = tmp_path / "odd.bvh"
    path.write_text(_write_bvh(SKELETON, frames))
    scale = 0.025
    clip = load_bvh(path, scale=scale)
    fig = clip.figure
    assert fig.dof == width == 15
    assert (
        fig.joint("Pelvis_position").type == "prismatic" and fig.joint("Pelvis").type == "revolute"
    )
    assert fig.joint("Pelvis").axes == ((0, 1, 0), (1, 0, 0), (0, 0, 1))
    assert fig.joint("Tail").type == "fixed"
    kin = kinematics(fig)
    for k in range(len(frames)):
        expected = _expected_world(SKELETON, frames[k], scale)
        P, R = kin.sites(clip.frames[k])
        for name, (Re, pe) in expected.items():
            site = name if name.endswith("_end") else name + "_site"
            i = fig.site_index[site]
            np.testing.assert_allclose(P[i], pe, atol=1e-12, err_msg=site)
            np.testing.assert_allclose(R[i], Re, atol=1e-12, err_msg=site)


def test_channel_mapping_and_units(tmp_path):
    frames = np.arange(15, dtype=float)[None, :] + 1.0
    path = tmp_path / "m.bvh"
    path.write_text(_write_bvh(SKELETON, frames, frame_time=0.05))
    clip = load_bvh(path, scale=0.5)
    assert clip.frame_time == 0.05 and clip.n_frames == 1 and clip.duration == 0.0
    assert [c.channel for c in clip.channels[:6]] == SKELETON[0][3]
    assert [c.column for c in clip.channels] == list(range(15))
    pelvis = clip.channels[0]
    assert (pelvis.joint, pelvis.figure_joint, pelvis.kind) == (
        "Pelvis",
        "Pelvis_position",
        "position",
    )
    # Zposition is column 0 and the prismatic joint's first axis is z
    assert clip.figure.joint("Pelvis_position").axes[0] == (0.0, 0.0, 1.0)
    for c in clip.channels:
        raw = frames[0, c.column]
        want = 0.5 * raw if c.kind == "position" else math.radians(raw)
        assert clip.frames[0, c.dof] == pytest.approx(want, rel=1e-15)
    with pytest.raises(ValueError):
        clip.frames[0, 0] = 1.0  # read-only


def test_walk_sample_is_a_plausible_walk():
    path = sample_path("walk.bvh")
    clip = load_bvh(path)
    fig = clip.figure
    assert clip.n_frames == 30 and clip.frame_time == pytest.approx(1 / 30, abs=1e-7)
    assert fig.dof == 6 + 3 * 20  # root + 20 three-channel joints
    assert load_figure(path) == fig
    # The first motion line, read by plain splitting, converted by hand (cm -> m, deg -> rad).
    lines = path.read_text().splitlines()
    first = np.array(lines[lines.index("MOTION") + 3].split(), dtype=float)
    np.testing.assert_allclose(clip.frames[0, :3], 0.01 * first[:3], rtol=1e-15)
    np.testing.assert_allclose(clip.frames[0, 3:], np.radians(first[3:]), rtol=1e-15)
    P, _ = kinematics(fig).sites(clip.frames)
    ix = fig.site_index
    hips, head = P[:, ix["Hips_site"]], P[:, ix["Head_end"]]
    speed = (hips[-1, 2] - hips[0, 2]) / clip.duration
    assert speed == pytest.approx(1.2, rel=0.01)  # forward along +z (the generator's 120 cm/s)
    assert np.all(head[:, 1] > hips[:, 1] + 0.6)
    toes = np.minimum(P[:, ix["LeftToe_end"], 1], P[:, ix["RightToe_end"], 1])
    assert np.all(np.abs(toes) < 0.03)  # one foot on the ground (y = 0) in every frame
    # the left leg is ahead of the right in the first quarter of the cycle and behind later
    lead = P[:, ix["LeftFoot_site"], 2] - P[:, ix["RightFoot_site"], 2]
    assert lead[7] > 0.2 and lead[22] < -0.2


def test_rotation_before_position_channels_translate_in_the_rotated_frame(tmp_path):
    text = BASE.replace(
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "CHANNELS 6 Yrotation Xrotation Zrotation Xposition Yposition Zposition",
    )
    path = tmp_path / "rot_first.bvh"
    path.write_text(text)
    clip = load_bvh(path, scale=1.0)
    fig = clip.figure
    assert fig.joint("Hips_rotation").type == "revolute" and fig.joint("Hips").type == "prismatic"
    assert fig.joint("Hips").parent == "Hips_rotation"
    q = np.zeros(fig.dof)
    q[fig.dof_slice("Hips_rotation")] = [math.pi / 2, 0.0, 0.0]  # 90 deg about y
    q[fig.dof_slice("Hips")] = [2.0, 0.0, 0.0]  # 2 along the rotated x axis = -z
    p = kinematics(fig).pose(q, "Hips_site")[:3, 3]
    np.testing.assert_allclose(p, [0.0, 0.0, -2.0], atol=1e-12)


BASE = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Leg
  {
    OFFSET 0 -40 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -40 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
0 90 0 0 0 0 10 20 30
1 90 0 0 0 0 10 20 30
"""


def _line_of(text: str, needle: str) -> int:
    return next(i + 1 for i, line in enumerate(text.splitlines()) if needle in line)


def test_base_text_loads(tmp_path):
    # guards the error cases below: each differs from a valid file by one defect
    path = tmp_path / "ok.bvh"
    path.write_text(BASE)
    clip = load_bvh(path)
    assert clip.figure.dof == 9 and clip.n_frames == 2
    assert [s.name for s in clip.figure.sites] == ["Hips_site", "Leg_site", "Leg_end"]


@pytest.mark.parametrize(
    ("edit", "line_of", "needles"),
    [
        (
            lambda t: t[: t.index("    End Site")],
            -1,
            ["unexpected end", "JOINT 'Leg' (line 6)", "truncated"],
        ),
        (
            lambda t: t.replace("JOINT Leg\n  {\n", "JOINT Leg\n"),
            "OFFSET 0 -40 0",
            ["expected '{'", "JOINT 'Leg'"],
        ),
        (
            lambda t: t.replace("CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Wrotation"),
            "Wrotation",
            ["unknown channel 'Wrotation'", "JOINT 'Leg'", "Xposition, Yposition"],
        ),
        (
            lambda t: t.replace("CHANNELS 3", "CHANNELS 4"),
            "CHANNELS 4",
            ["lists only 3 channel name(s)"],
        ),
        (
            lambda t: t.replace("CHANNELS 3", "CHANNELS three"),
            "CHANNELS three",
            ["'three' in JOINT 'Leg'", "integer"],
        ),
        (
            lambda t: t.replace("OFFSET 0 -40 0\n    CHANNELS", "OFFSET 0 -4o 0\n    CHANNELS"),
            "-4o",
            ["bad number '-4o'", "JOINT 'Leg'"],
        ),
        (
            lambda t: t.replace("1 90 0 0 0 0 10 20 30", "1 90 0 0 0 0 10 20"),
            "1 90 0 0 0 0 10 20",
            ["frame 2 has 8 values", "9 channels"],
        ),
        (
            lambda t: t.replace("1 90 0 0 0 0 10 20 30", "1 90 0 0 x 0 10 20 30"),
            "1 90 0 0 x",
            ["bad number 'x' in frame 2"],
        ),
        (
            lambda t: t.replace("Frames: 2", "Frames: 3"),
            -1,
            ["2 frame lines", "'Frames: 3' (line 17)"],
        ),
        (
            lambda t: t.replace("Frames: 2", "Frames: 1"),
            "1 90 0",
            ["more frame lines than 'Frames: 1'"],
        ),
        (
            lambda t: t.replace("Frames: 2", "Frames: two"),
            "Frames: two",
            ["Frames: 'two' is not a whole number"],
        ),
        (
            lambda t: t.replace("Frame Time: 0.1", "Frame Time: -0.1"),
            "Frame Time",
            ["must be a positive"],
        ),
        (
            lambda t: t.replace("Frame Time: 0.1", "FrameTime 0.1"),
            "FrameTime",
            ["expected 'Frame Time: <value>'"],
        ),
        (lambda t: t[: t.index("MOTION")], -1, ["expected a MOTION section"]),
        (
            lambda t: t.replace("JOINT Leg", "JOINT Hips"),
            "JOINT Hips",
            ["'Hips' is used twice (first at line 2)"],
        ),
        (lambda t: t.replace("HIERARCHY", "HIERARCHIE"), "HIERARCHIE", ["expected 'HIERARCHY'"]),
        (lambda t: t.replace("    End Site", "    End Sight"), "End Sight", ["expected 'Site'"]),
        (lambda t: "", 1, ["empty file"]),
        (
            lambda t: t.replace("JOINT Leg", "JOINT Hips_site"),
            "ROOT Hips",
            ["'Hips_site'", "already taken (line 6)"],
        ),
    ],
)
def test_malformed_bvh_names_file_and_line(tmp_path, edit, line_of, needles):
    text = edit(BASE)
    assert text != BASE
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    if line_of == -1:
        line = len(text.splitlines())
    elif isinstance(line_of, int):
        line = line_of
    else:
        line = _line_of(text, line_of)
    with pytest.raises(FileFormatError) as info:
        load_bvh(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: line {line}: "), msg
    for needle in needles:
        assert needle in msg, msg


def test_missing_file_and_bad_scale(tmp_path):
    with pytest.raises(FileFormatError, match=r"nothing\.bvh: no such BVH file"):
        load_bvh(tmp_path / "nothing.bvh")
    with pytest.raises(FileFormatError, match="scale must be a positive number"):
        load_bvh(sample_path("walk.bvh"), scale=0.0)
