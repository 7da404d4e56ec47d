"""``write_report``: a run directory -> Markdown (README.md + PNG/SVG beside it) and one
self-contained HTML page (report.html, images embedded).

Both open with versions, machine, settings and tolerances, then the results: success rates with
Wilson intervals, shifted geometric mean times, status counts, errors of the failures, setup
times, and the plots — each skipped with a note when its data is absent.
"""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path

import pandas as pd

from nlpik.experiments.problems import with_groups
from nlpik.reports.document import (
    Block,
    Heading,
    Image,
    Note,
    to_html,
    to_markdown,
)
from nlpik.reports.plots import (
    ConvergencePlot,
    Plot,
    ProfilePlot,
    ScalingPlot,
    SuccessPlot,
    TimesPlot,
)
from nlpik.reports.plots.base import figure_order, solver_colors
from nlpik.reports.provenance import history_subset, provenance_block, write_data
from nlpik.reports.results_section import result_blocks, study_rule
from nlpik.reports.run_data import ReportError, RunData, load_run
from nlpik.reports.setup_tables import run_summary, setup_blocks

FORMATS = ("md", "html")


def write_report(
    run_dir: str | Path,
    out_dir: str | Path | None = None,
    formats=FORMATS,
    *,
    shift: float | None = None,
    failures: str = "time_limit",
    penalty: float | None = None,
    dpi: int = 110,
    max_convergence_figures: int = 4,
    svg: bool = True,
    data: bool | str | Path = True,
) -> Path:
    """Write the report of ``run_dir`` into ``out_dir`` (default ``reports/<run name>``).

    Args:
        run_dir: a run directory in the results schema (``docs/results-schema.md``).
        out_dir: where to write; created if needed.
        formats: any of ``"md"`` (``README.md``) and ``"html"`` (``report.html``).  The plots are
            written as ``<name>.png`` (and ``<name>.svg`` unless ``svg=False``).
        shift: shift of the geometric mean of times [s] (qpbenchmark style); None takes the
            study config's ``[report] shift``, else the study's rule
            (:func:`~nlpik.reports.stats.study_shift`).
        failures: ``"time_limit"`` (every failed solve counts at the study's one penalty) or
            ``"measured"``.
        penalty: the time [s] a failed solve counts at; None takes the study config's
            ``[report] penalty``, else the study's time limit
            (:func:`~nlpik.reports.rates.time_rule`).
        dpi: resolution of the PNGs.
        max_convergence_figures: convergence plots are drawn per figure, for at most this many.
        svg: also write (and link) each plot as SVG; False keeps a committed report small.
        data: True writes the data the report is made from beside it (``results.parquet``,
            ``run.json``, ``history.parquet`` — a documented subset when large, which the plots
            are then drawn from: :mod:`nlpik.reports.provenance`); a directory says the data
            lies there already (linked, not written); False writes and links none.

    Returns:
        The output directory.
    """
    formats = tuple(formats)
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ReportError(f"unknown report format(s) {bad}; valid: {', '.join(FORMATS)}")
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path("reports") / run.name
    out.mkdir(parents=True, exist_ok=True)
    note = ""
    if (
        data is True
        and out.resolve() == Path(run_dir).resolve()
        and not (out / "README.md").exists()
    ):
        data = out  # a report written into its own run directory: its data is there, keep it whole
    if data is True:
        history, note = history_subset(run.history)
        run = dataclasses.replace(run, history=history)
        write_data(out, run.results, run.history, run.meta)
    where = "." if data is True else None if data is False else os.path.relpath(Path(data), out)
    if where not in (None, ".") and run.history is not None:
        note = (
            f"`history.parquet` there ({len(run.history)} rows) is what the convergence plots are "
            "drawn from."
        )
    blocks = build_blocks(
        run,
        shift=shift,
        failures=failures,
        penalty=penalty,
        dpi=dpi,
        max_convergence_figures=max_convergence_figures,
    )
    blocks.insert(1, provenance_block(run.meta, note, where))
    if not svg:
        blocks = [dataclasses.replace(b, svg=None) if isinstance(b, Image) else b for b in blocks]
    images = [b for b in blocks if isinstance(b, Image)]
    remove_stale_plots(out, {b.name for b in images})
    for b in images:
        (out / f"{b.name}.png").write_bytes(b.png)
        if b.svg is not None:
            (out / f"{b.name}.svg").write_bytes(b.svg)
    title = f"{run.name} — nlpik benchmark report"
    if "md" in formats:
        (out / "README.md").write_text(to_markdown(blocks), encoding="utf-8")
    if "html" in formats:
        (out / "report.html").write_text(to_html(blocks, title), encoding="utf-8")
    return out


def remove_stale_plots(out: Path, keep: set[str]) -> list[Path]:
    """Delete plot images of an earlier report in ``out`` that this one does not draw (so a
    regenerated report shows no leftover plot); only files named like nlpik's plots are touched."""
    stems = {cls.name for cls in (SuccessPlot, TimesPlot, ProfilePlot, ScalingPlot)}
    removed = []
    for f in [*out.glob("*.png"), *out.glob("*.svg")]:
        ours = (
            f.stem in stems
            or f.stem == ConvergencePlot.name
            or f.stem.startswith(ConvergencePlot.name + "-")
        )
        if ours and f.stem not in keep:
            f.unlink()
            removed.append(f)
    return removed


def build_blocks(
    data: RunData,
    *,
    shift: float | None = None,
    failures: str = "time_limit",
    penalty: float | None = None,
    dpi: int = 110,
    max_convergence_figures: int = 4,
) -> list[Block]:
    """The whole report as blocks (see :mod:`nlpik.reports.document`)."""
    res = data.results
    blocks: list[Block] = [
        Heading(1, f"{data.name} — nlpik benchmark report"),
        run_summary(data.meta, str(data.path)),
    ]
    blocks += [Note(n) for n in data.notes]
    blocks += setup_blocks(data.meta, res)
    blocks += figure_section(data)
    blocks += result_blocks(res, study_rule(data, shift, penalty, failures))
    blocks += plot_blocks(data, dpi, max_convergence_figures)
    return blocks


def figure_section(data: RunData) -> list[Block]:
    """Each figure rendered at rest and at a solved pose
    (:func:`nlpik.reports.figure_renders.figure_blocks`), or a note saying why not."""
    try:
        from nlpik.reports.figure_renders import figure_blocks
    except ImportError as exc:  # pyvista missing: the rest of the report does not need it
        return [Heading(2, "Figures"), Note(f"The figures are not drawn: {exc}.")]
    return figure_blocks(data)


# ---- plots -----------------------------------------------------------------------------------
def render(fig, dpi: int) -> tuple[bytes, bytes]:
    """(PNG, SVG) bytes of ``fig``; the SVG is reproducible (fixed hash salt, no date)."""
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "nlpik", "svg.fonttype": "path"}):
        png, svg = io.BytesIO(), io.BytesIO()
        fig.savefig(png, format="png", dpi=dpi)
        fig.set_layout_engine("none")  # keep the layout just computed; it does not depend on dpi
        fig.savefig(svg, format="svg", metadata={"Date": None})
    return png.getvalue(), svg.getvalue()


def plot_block(plot: Plot, df: pd.DataFrame | None, dpi: int) -> list[Block]:
    """Heading, then the image and caption — or a note saying why the plot is skipped."""
    blocks: list[Block] = [Heading(3, plot.title)]
    reason = plot.skip_reason(df)
    if reason:
        return blocks + [Note(f"No {plot.title.lower()} plot: {reason}.")]
    fig = plot.plot(df)
    png, svg = render(fig, dpi)
    return blocks + [Image(plot.name, plot.title, png, plot.caption(df), svg)]


def plot_blocks(data: RunData, dpi: int, max_convergence_figures: int) -> list[Block]:
    """The Plots section: success, times, profile, scaling and convergence figures."""
    res, hist = data.results, data.history
    colors = solver_colors(sorted(res["solver_label"].unique()))
    blocks: list[Block] = [Heading(2, "Plots")]
    for cls in (SuccessPlot, TimesPlot, ProfilePlot, ScalingPlot):
        blocks += plot_block(cls(colors=colors), res, dpi)
    if hist is None:
        return blocks + plot_block(ConvergencePlot(colors=colors), None, dpi)
    grouped = with_groups(res)
    hist = with_groups(hist, like=res)
    groups = [g for g in figure_order(grouped, "group") if g in set(hist["group"])]
    if len(groups) > max_convergence_figures:
        blocks.append(
            Note(
                f"Convergence is drawn for {max_convergence_figures} of {len(groups)} figures "
                f"(the smallest and the largest by DoF)."
            )
        )
        half = max_convergence_figures // 2
        groups = groups[: max_convergence_figures - half] + groups[len(groups) - half :]
    for g in groups:
        sub = hist[hist["group"] == g]
        single = grouped["group"].nunique() == 1
        title = "Convergence" if single else f"Convergence: {g}"
        slug = "convergence-" + "".join(c if c.isalnum() else "-" for c in g)
        blocks += plot_block(ConvergencePlot(colors=colors, name=slug, title=title), sub, dpi)
    return blocks
