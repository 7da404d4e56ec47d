"""Contact sheets: the tiles are the picked frames in order, under one camera that frames the
whole clip (the tip's pixel, projected with VTK's own camera matrices, is drawn in its tile and
empty in the others); picks spread over the clip; bad requests are one-line errors."""

from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest
from viz_helpers import SIZE, foreground, project

from nlpik.errors import FigureError, MotionError
from nlpik.figure import builtin_figure
from nlpik.kinematics import kinematics
from nlpik.motion.clip import Clip
from nlpik.motion.video import write_clip_sheet
from nlpik.viz.backend import VizError
from nlpik.viz.sheet import clip_renderer, contact_sheet, sheet_picks


def _swing(fig, n):
    """chain-7 swinging its base joint through 2.4 rad: the tip sweeps far across the view."""
    q = np.repeat(fig.rest[None], n, axis=0)
    q[:, 0] = np.linspace(-1.2, 1.2, n)
    q[:, 1] = 0.9
    return q


def test_picks_spread_evenly_first_and_last_included():
    p = sheet_picks(121, 8)
    assert p[0] == 0 and p[-1] == 120 and len(p) == 8
    assert set(np.diff(p)) <= {17, 18}
    np.testing.assert_array_equal(sheet_picks(5, 8), np.arange(5))
    with pytest.raises(VizError, match="at least 1 tile"):
        sheet_picks(10, 0)


def test_each_tile_shows_its_own_frame_under_one_camera():
    fig = builtin_figure("chain-7")
    q = _swing(fig, 9)
    picks = [0, 4, 8]
    w, h = SIZE
    sheet = contact_sheet(fig, q, picks, SIZE, columns=2, ground=False)
    assert sheet.shape == (2 * h, 2 * w, 3) and sheet.dtype == np.uint8
    assert (sheet[h + 2 :, w + 2 :] == 255).all()  # the fourth cell is empty
    tips = kinematics(fig).sites(q[picks])[0][:, fig.site_index["tip"]]
    with clip_renderer(fig, q, SIZE, ground=False) as r:
        r.frame(q[0])
        pixels = project(r, tips)  # the same camera for every frame of the clip
    assert np.all((pixels >= 0) & (pixels < [w, h]))
    for k in range(len(picks)):
        y, x = (k // 2) * h, (k % 2) * w
        tile = foreground(sheet[y : y + h, x : x + w])
        for j, (col, row) in enumerate(pixels.round().astype(int)):
            near = tile[max(row - 2, 0) : row + 3, max(col - 2, 0) : col + 3]
            if j == k:
                assert near.any(), f"tile {k}: its frame's tip is not drawn at {(col, row)}"
            else:
                assert not near.any(), f"tile {k}: frame {picks[j]}'s tip is drawn there"


def test_bad_sheet_requests_are_one_line_errors(tmp_path):
    fig = builtin_figure("chain-3")
    q = np.zeros((4, 3))
    for kwargs, match in (
        ({"picks": [0, 4]}, r"0\.\.3"),
        ({"picks": []}, "non-empty"),
        ({"picks": [0], "columns": 0}, "columns"),
        ({"picks": [0, 1], "captions": ["one"]}, "2 strings"),
    ):
        with pytest.raises(VizError, match=match):
            contact_sheet(fig, q, **kwargs)
    with pytest.raises(FigureError, match="no site 'nowhere'"):
        contact_sheet(fig, q, [0], trails=("nowhere",))
    with pytest.raises(VizError, match=r"\(N, 3\)"):
        contact_sheet(fig, np.zeros((4, 5)), [0])
    clip = Clip("c", fig, np.arange(4) / 10, q)
    with pytest.raises(MotionError, match=r"\.png"):
        write_clip_sheet(clip, tmp_path / "sheet.jpg")


def test_a_clip_sheet_is_a_png_of_its_tiles(tmp_path):
    fig = builtin_figure("chain-7")
    q = _swing(fig, 30)
    ok = np.ones(30, bool)
    ok[10] = False
    clip = Clip("swing", fig, np.arange(30) / 30, q, {"ok": ok})
    path = write_clip_sheet(clip, tmp_path / "sheet.png", tiles=6, columns=3, tile=SIZE)
    img = matplotlib.image.imread(path)
    assert img.shape[:2] == (2 * SIZE[1], 3 * SIZE[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sheet.png"]  # no temporary left
