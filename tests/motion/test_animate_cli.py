"""``nlpik animate``: the shipped configs (short versions) end to end, outputs, failures, errors."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from nlpik.cli import main
from nlpik.figure.bvh import load_bvh
from nlpik.motion.clip import read_frames

SHORT = [
    "--set",
    "motion.duration=0.4",
    "--set",
    "motion.fps=10",
    "--set",
    "video.size=[96, 80]",
    "--quiet",
]


@pytest.mark.parametrize(
    "name,short,n",
    [
        # keys span 4 s
        (
            "keyframes",
            ["--set", "motion.fps=2", "--set", "video.size=[96, 80]", "--quiet"],
            9,
        ),
        ("reach", SHORT, 5),
        ("snake", SHORT, 5),
    ],
)
def test_shipped_configs_run_short(tmp_path, capsys, name, short, n):
    out = tmp_path / f"{name}.gif"
    rc = main(
        [
            "animate",
            name,
            "-o",
            str(out),
            "--bvh",
            str(tmp_path / "c.bvh"),
            "--frames",
            str(tmp_path / "f.parquet"),
            *short,
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0, text
    assert f"{n} frames" in text and "largest joint jump" in text and out.stat().st_size > 0
    frames = read_frames(tmp_path / "f.parquet")
    assert len(frames) == n and frames["ok"].all()
    bvh = load_bvh(tmp_path / "c.bvh")
    assert bvh.n_frames == n
    if name != "keyframes":
        assert f"IK: {n}/{n} frames solved" in text


def test_no_config_runs_the_default_and_fps_and_solver_override(tmp_path, capsys):
    rc = main(
        [
            "animate",
            "--no-video",
            "--frames",
            str(tmp_path / "f.csv"),
            "--fps",
            "5",
            "--solver",
            "dls",
            *SHORT,
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "reach: 3 frames" in out and "solved by dls" in out
    assert np.allclose(read_frames(tmp_path / "f.csv")["time"], [0, 0.2, 0.4])


@pytest.mark.skipif(
    importlib.util.find_spec("imageio_ffmpeg") is None, reason="imageio-ffmpeg not installed"
)
def test_mp4_is_written(tmp_path):
    import imageio.v2 as imageio

    out = tmp_path / "s.mp4"
    assert main(["animate", "snake", "-o", str(out), *SHORT]) == 0
    assert sum(1 for _ in imageio.get_reader(out)) == 5


def test_failed_ik_frames_are_flagged_and_exit_1(tmp_path, capsys):
    cfg = tmp_path / "far.toml"
    cfg.write_text("""
[motion]
duration = 1.0
fps = 5
[figure]
name = "chain-7"
[ik]
solver = "dls"
settings = { max_iter = 30 }
start = [20, 20, 20, 20, 20, 20, 20]
[[ik.goals]]
kind = "position"
site = "tip"
path = { kind = "linear", points = [[0.6, 0.3, 0.0], [3.0, 0.3, 0.0]] }
""")
    rc = main(
        ["animate", str(cfg), "--no-video", "--frames", str(tmp_path / "f.parquet"), "--quiet"]
    )
    text = capsys.readouterr().out
    assert rc == 1 and "IK FAILED on" in text
    table = read_frames(tmp_path / "f.parquet")
    assert not table["ok"].iloc[-1] and table["ok"].iloc[0]


@pytest.mark.parametrize(
    "args,needle",
    [
        (["-o", "x.avi"], "expected .mp4 or .gif; got '.avi'"),
        (["--bvh", "x.txt"], "expected .bvh"),
        (["--frames", "x.xlsx"], "expected .parquet or .csv"),
        (["--fps", "-1"], "--fps: must be a positive"),
        (["nosuch"], "no such motion config file; shipped motion configs: keyframes, reach, snake"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, args, needle):
    argv = ["animate", *(args if args[0] == "nosuch" else ["snake", *args]), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_every_output_is_checked_before_the_first_frame(capsys, tmp_path, monkeypatch):
    import sys

    animate_module = sys.modules["nlpik.motion.animate"]

    def no_frames(*a, **k):  # the refusals must come before any frame is made
        raise AssertionError("a frame was made")

    monkeypatch.setattr(animate_module, "animate", no_frames)
    for extra, code, words in (
        (["--bvh", str(tmp_path / "none" / "c.bvh")], 3, "does not exist"),
        (["--frames", str(tmp_path / "none" / "c.parquet")], 3, "does not exist"),
        (["--bvh", str(tmp_path / "c.txt")], 2, ".bvh"),
        (["-o", str(tmp_path / "none" / "c.gif")], 3, "does not exist"),
        (["--frames", str(tmp_path)], 3, "is a directory"),
    ):
        args = ["animate", "snake", "--quiet", *(["--no-video"] if "-o" not in extra else [])]
        assert main([*args, *extra]) == code, extra
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err


def test_a_failed_output_leaves_the_others_whole(capsys, tmp_path, monkeypatch):
    from nlpik.motion import clip as clip_module

    def broken(self, path, scale=0.01):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(clip_module.Clip, "write_bvh", broken)
    bvh, frames = tmp_path / "c.bvh", tmp_path / "c.parquet"
    argv = ["animate", "snake", "--quiet", "--no-video", "--fps", "5"]
    assert main([*argv, "--bvh", str(bvh), "--frames", str(frames)]) == 3
    err = capsys.readouterr().err
    assert "not written" in err and "No space left" in err and "written: frames" in err
    assert frames.exists() and not bvh.exists()
    assert not list(tmp_path.glob(".*part*"))  # no temporary file left behind
