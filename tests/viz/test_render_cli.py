"""``nlpik render``: images and videos read back and checked, errors in one line."""

from __future__ import annotations

import imageio.v2 as imageio
import matplotlib.image
import numpy as np
from viz_helpers import foreground

from nlpik.cli import main


def _png(path):
    img = matplotlib.image.imread(path)
    return (img[..., :3] * 255).round().astype(np.uint8)


def test_render_a_pose_to_png(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert (
        main(
            [
                "render",
                "humanoid",
                "--joint",
                "left_shoulder[1]=80deg",
                "-o",
                str(out),
                "--size",
                "160x120",
            ]
        )
        == 0
    )
    img = _png(out)
    assert img.shape == (120, 160, 3) and foreground(img).mean() > 0.01
    rest = tmp_path / "rest.png"
    assert main(["render", "humanoid", "-o", str(rest), "--size", "160x120"]) == 0
    assert np.any(_png(rest) != img)


def test_render_with_goals_solves_and_shows_start_and_result(tmp_path, capsys):
    out = tmp_path / "solve.png"
    assert (
        main(
            [
                "render",
                "chain-7",
                "--goal",
                "position:tip:0.3,0.5,0.2",
                "--solver",
                "dls",
                "-o",
                str(out),
                "--size",
                "320x120",
            ]
        )
        == 0
    )
    assert "dls: success" in capsys.readouterr().out
    img = _png(out)
    assert img.shape == (120, 320, 3)
    assert np.any(img[:, :150] != img[:, 170:320])


def test_render_iterations_writes_a_video_of_the_solve(tmp_path, capsys):
    out = tmp_path / "solve.gif"
    assert (
        main(
            [
                "render",
                "chain-7",
                "--goal",
                "position:tip:0.3,0.5,0.2",
                "--solver",
                "dls",
                "--iterations",
                "-o",
                str(out),
                "--size",
                "320x120",
            ]
        )
        == 0
    )
    frames = imageio.mimread(out)
    assert len(frames) >= 2 and np.asarray(frames[0]).shape[:2] == (120, 320)


def test_render_errors_are_one_line(tmp_path, capsys):
    cases = [
        (["render", "chain-7", "-o", str(tmp_path / "x.mp4")], "--iterations"),
        (["render", "chain-7", "--iterations", "-o", str(tmp_path / "x.gif")], "give goals"),
        (["render", "chain-7", "-o", str(tmp_path / "x.png"), "--size", "big"], "WIDTHxHEIGHT"),
        (
            ["render", "chain-7", "--joint", "j9=1", "-o", str(tmp_path / "x.png")],
            "no coordinate 'j9'",
        ),
        (
            ["render", "chain-7", "--goal", "position:nose:0,0,0", "-o", str(tmp_path / "x.png")],
            "no site 'nose'",
        ),
    ]
    for argv, text in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert text in err and len(err.splitlines()) == 1, err


def test_demo_renders_the_two_poses_side_by_side(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    img = _png(tmp_path / "humanoid_poses.png")
    h, w, _ = img.shape
    left, right = img[:, : w // 2 - 2], img[:, w // 2 + 2 :]
    assert foreground(left).mean() > 0.01 and foreground(right).mean() > 0.01
    assert np.any(left[:, : right.shape[1]] != right[:, : left.shape[1]])  # rest and wave differ


def test_an_output_in_a_missing_folder_is_refused_before_the_solve(capsys, tmp_path):
    out = tmp_path / "none" / "x.png"
    assert main(["render", "chain-7", "--goal", "position:tip:0.5,0.3,0.2", "-o", str(out)]) == 3
    err = capsys.readouterr()
    assert "does not exist" in err.err and "iterations" not in err.out  # nothing was solved
