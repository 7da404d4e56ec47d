"""Redraw the rendered figures of a written report in place, its numbers untouched.

A report's "Figures" section shows each figure at rest and at a solved pose
(:mod:`nlpik.reports.figure_renders`), drawn from the joint vectors in the run's results.  When
the renderer changes (meshes, a legend, a larger image) a committed report can show the new
pictures without running its study again: :func:`redraw_figures` renders that section from the
run's data and puts it in place of the old one in ``README.md`` and ``report.html``; every other
line (tables, plots, the provenance) stays byte for byte as it was.
"""

from __future__ import annotations

from pathlib import Path

from nlpik.files import atomic_path
from nlpik.reports.document import Image, html_body, to_markdown
from nlpik.reports.run_data import ReportError, load_run

#: Where the section starts, and where the next section of its level starts, in each format.
_BOUNDS = {
    "README.md": ("## Figures\n", "\n## "),
    "report.html": ('<h2 id="figures">', "\n<h2 "),
}


def redraw_figures(run_dir: str | Path, report_dir: str | Path) -> list[Path]:
    """Re-render the figures of the report in ``report_dir`` from the run in ``run_dir`` (often
    the same folder: a committed report keeps its data beside it).

    Returns the files written.  Raises :class:`ReportError`, before anything is written, when the
    report has neither file or a file has no Figures section.
    """
    from nlpik.reports.figure_renders import figure_blocks

    report = Path(report_dir)
    texts = {
        name: (report / name).read_text(encoding="utf-8")
        for name in _BOUNDS
        if (report / name).exists()
    }
    if not texts:
        raise ReportError(f"{report}: no README.md or report.html to redraw the figures of")
    for name, text in texts.items():
        _section(text, name, report)  # every file has the section, before any work
    blocks = figure_blocks(load_run(run_dir))
    images = [b for b in blocks if isinstance(b, Image)]
    new = {"README.md": to_markdown(blocks), "report.html": html_body(blocks)}
    written = []
    for b in images:
        written.append(_write(report / f"{b.name}.png", b.png))
    for name, text in texts.items():
        start, end = _section(text, name, report)
        body = new[name]
        if name == "README.md" and end < len(text):
            body += "\n"  # a blank line before the next heading
        written.append(_write(report / name, (text[:start] + body + text[end:]).encode("utf-8")))
    keep = {f"{b.name}.png" for b in images}
    for stale in report.glob("figure-*.png"):  # a figure this run no longer draws
        if stale.name not in keep:
            stale.unlink()
    return written


def _section(text: str, name: str, report: Path) -> tuple[int, int]:
    """(start, end) of the Figures section of ``text``: from its heading to the next heading of
    its level (for HTML the line break before it stays), or to the end of the document."""
    head, nxt = _BOUNDS[name]
    start = 0 if text.startswith(head) else text.find("\n" + head) + 1
    if start == 0 and not text.startswith(head):
        raise ReportError(
            f"{report / name}: no Figures section; write the report with nlpik report first"
        )
    end = text.find(nxt, start + len(head))
    if end < 0:
        end = text.find("\n</body>", start) if name == "report.html" else len(text)
    elif name == "README.md":
        end += 1  # the next heading's line starts after the newline
    return start, end


def _write(path: Path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path
