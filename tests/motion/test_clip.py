"""Clips: frames tables (Parquet, CSV) read back exactly, the summary, BVH through the clip."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from nlpik.errors import MotionError
from nlpik.figure import chain
from nlpik.figure.bvh import load_bvh
from nlpik.motion.clip import Clip, read_frames


def clip():
    fig = chain(5)
    t = np.arange(12) / 24
    Q = 0.4 * np.sin(np.outer(t, np.arange(1, 6)))
    diag = {
        "ok": np.array([True] * 11 + [False]),
        "status": np.array(["success"] * 11 + ["max_iter"]),
        "iterations": np.arange(12.0),
        "solve_time": np.full(12, 1e-3),
    }
    return Clip("c", fig, t, Q, diag)


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_frames_table_round_trips(tmp_path, suffix):
    c = clip()
    back = read_frames(c.write_frames(tmp_path / f"f{suffix}"))
    assert list(back.columns[:2]) == ["frame", "time"]
    assert np.array_equal(back[list(c.figure.dof_names)].to_numpy(), c.frames)
    assert np.array_equal(back["time"].to_numpy(), c.times)
    assert back["ok"].tolist() == c.diagnostics["ok"].tolist()
    assert isinstance(back, pd.DataFrame)


def test_summary_counts_failed_frames_and_the_largest_jump():
    c = clip()
    s = c.summary()
    assert s["frames"] == 12 and s["ik_successes"] == 11 and s["failed_frames"] == [11]
    assert s["largest_jump"] == pytest.approx(np.max(np.abs(np.diff(c.frames, axis=0))))
    assert c.fps == pytest.approx(24)


def test_bvh_through_the_clip(tmp_path):
    c = clip()
    back = load_bvh(c.write_bvh(tmp_path / "c.bvh"))
    assert np.max(np.abs(back.frames - c.frames)) < 1e-9 and back.frame_time == 1 / 24
    assert "Frame Time: 0.041666666666666664" in (tmp_path / "c.bvh").read_text()


def test_bad_clips_and_formats():
    c = clip()
    with pytest.raises(MotionError, match="one frame per time"):
        Clip("x", c.figure, c.times[:3], c.frames)
    with pytest.raises(MotionError, match="valid: .parquet, .csv"):
        c.write_frames("frames.xlsx")
