"""``nlpik report RUN --figures-only``: the rendered figures of a written report are drawn again
in place, and every other line of README.md and report.html stays as it was."""

from __future__ import annotations

import re

import matplotlib.image
import pytest
from test_report_e2e import TINY

from nlpik.cli import main
from nlpik.viz.backend import rendering_problem

pytestmark = pytest.mark.skipif(bool(rendering_problem()), reason="no off-screen rendering")
OLD_PARAGRAPH = "Each figure at its rest pose (left) and at a solved pose (right): an old text."
B64 = re.compile(r'(<img alt="chain-3 rendered" src="data:image/png;base64,)[^"]*"')


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("redraw")
    cfg = tmp / "tiny.toml"
    cfg.write_text(TINY)
    run, out = tmp / "run", tmp / "report"
    assert main(["run", str(cfg), "--out", str(run), "--quiet"]) == 0
    assert main(["report", str(run), "--out", str(out)]) == 0
    return run, out


def _age(out) -> None:
    """Make the report's Figures section look like one of an older renderer."""
    md, html = (out / "README.md").read_text(), (out / "report.html").read_text()
    para = next(line for line in md.splitlines() if line.startswith("Each figure at its rest"))
    (out / "README.md").write_text(md.replace(para, OLD_PARAGRAPH))
    html = B64.sub(r'\1iVBORw0KGgo="', html).replace(para.replace("'", "&#x27;"), OLD_PARAGRAPH)
    (out / "report.html").write_text(html)
    (out / "figure-chain-3.png").write_bytes(b"old")
    (out / "figure-gone.png").write_bytes(b"a figure this run does not draw")


def test_figures_are_redrawn_and_nothing_else_changes(report, capsys):
    run, out = report
    md, html = (out / "README.md").read_text(), (out / "report.html").read_text()
    _age(out)
    aged_md = (out / "README.md").read_text()
    assert _outside(aged_md) == _outside(md)
    assert main(["report", str(run), "--out", str(out), "--figures-only"]) == 0
    capsys.readouterr()
    new_md, new_html = (out / "README.md").read_text(), (out / "report.html").read_text()
    # the section is the current renderer's again, as a fresh report writes it; the rest of both
    # files was never rewritten
    assert OLD_PARAGRAPH not in new_md and OLD_PARAGRAPH not in new_html
    assert _outside(new_md) == _outside(aged_md) and _outside_html(new_html) == _outside_html(html)
    assert new_md == md and B64.sub("", new_html) == B64.sub("", html)
    img = matplotlib.image.imread(out / "figure-chain-3.png")
    assert img.shape[1] == 1600 and img.shape[0] == 600
    assert not (out / "figure-gone.png").exists()
    assert new_html.count("data:image/png;base64,") == html.count("data:image/png;base64,")


def test_a_report_without_a_figures_section_is_refused_before_any_work(report, tmp_path, capsys):
    run, _ = report
    (tmp_path / "README.md").write_text("# a report\n\n## Tables\n\nnone\n")
    assert main(["report", str(run), "--out", str(tmp_path), "--figures-only"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no Figures section" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md"]


def _outside(md: str) -> str:
    """README.md without its Figures section."""
    start = md.index("## Figures\n")
    end = md.find("\n## ", start + 1)
    return md[:start] + (md[end:] if end >= 0 else "")


def _outside_html(html: str) -> str:
    start = html.index('<h2 id="figures">')
    end = html.find("\n<h2 ", start + 1)
    return html[:start] + (html[end:] if end >= 0 else "")
