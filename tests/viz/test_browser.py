"""The HTML a user opens, in a real headless browser (Playwright driving Debian's Chromium,
offline): the report of a run and the interactive 3D view of a solve and of a clip load without
any request leaving the file and without console errors, every image decodes, the 3D canvas is
not blank."""

from __future__ import annotations

import numpy as np
import pytest
from browser import chromium, open_page

from nlpik.cli import main
from nlpik.figure import builtin_figure
from nlpik.goals import PositionGoal

TINY = """
[experiment]
name = "tiny-browser"
time_limit = 2.0

[[figures]]
name = "chain-3"

[[goal_sets]]
name = "tip"
goals = ["position:tip"]
targets = 2
seed = 11

[[solvers]]
name = "ipopt"
"""


@pytest.fixture(scope="module")
def browser():
    """One Chromium for this module's pages."""
    with chromium() as b:
        yield b


def _clean(report):
    assert report.network == [], f"requests left the file: {report.network[:3]}"
    assert report.console_errors == [] and report.page_errors == [], (
        report.console_errors[:3],
        report.page_errors[:3],
    )


def _not_blank(canvas):
    assert canvas is not None, "no canvas"
    pixels = canvas.reshape(-1, 3).astype(int)
    drawn = (np.abs(pixels - pixels[0]).max(axis=1) > 30).mean()
    assert drawn > 0.01 and len(np.unique(pixels, axis=0)) > 50, f"canvas blank ({drawn:.2%})"


def test_the_html_report_loads_offline_and_every_image_decodes(browser, tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    run, out = tmp_path / "run", tmp_path / "report"
    assert main(["run", str(config), "--out", str(run), "--quiet"]) == 0
    assert main(["report", str(run), "--out", str(out)]) == 0
    capsys.readouterr()
    page = open_page(browser, out / "report.html", wait_ms=500)
    _clean(page)
    assert len(page.images) >= 3
    broken = [src for src, width in page.images if width == 0]
    assert not broken, f"images that do not decode: {broken}"


def test_the_3d_view_of_a_solve_loads_offline_and_draws(browser, tmp_path, capsys):
    out = tmp_path / "solve.html"
    argv = ["render", "chain-7", "--goal", "position:tip:0.5,0.3,0.2", "-o", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    text = out.read_text()
    assert "position:tip" in text and "http://" not in text.split("<script")[0]
    page = open_page(browser, out, wait_ms=2500)
    _clean(page)
    _not_blank(page.canvas)


def test_the_3d_view_of_a_clip_loads_offline_and_draws(browser, tmp_path):
    from nlpik.viz.html_view import write_view_html

    fig = builtin_figure("chain-7")
    t = np.linspace(0, 1, 12)[:, None]
    frames = (1 - t) * fig.rest + t * np.clip(fig.rest + 0.6, fig.lower, fig.upper)
    out = write_view_html(
        fig, tmp_path / "clip.html", frames=frames, goals=[PositionGoal("tip", (0.3, 0.5, 0.2))]
    )
    page = open_page(browser, out, wait_ms=2500)
    _clean(page)
    _not_blank(page.canvas)


def test_a_view_needs_an_html_name():
    from nlpik.viz.backend import VizError
    from nlpik.viz.html_view import write_view_html

    with pytest.raises(VizError, match=r"\.html"):
        write_view_html(builtin_figure("chain-3"), "view.png")
