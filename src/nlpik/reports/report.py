"""``write_report``: a run directory -> Markdown (README.md + PNG/SVG beside it) and one
self-contained HTML page (report.html, images embedded).

Both open with versions, machine, settings and tolerances, then the results: success rates with
Wilson intervals, shifted geometric mean times, status counts, errors of the failures, setup
times, and the plots — each skipped with a note when its data is absent.
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import pandas as pd

from nlpik.reports import fmt
from nlpik.reports.document import (
    Block,
    Heading,
    Image,
    Note,
    Paragraph,
    Table,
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
from nlpik.reports.run_data import ERROR_COLUMNS, VIOLATION_COLUMNS, ReportError, RunData, load_run
from nlpik.reports.setup_tables import run_summary, setup_blocks
from nlpik.reports.tables import (
    build_times,
    error_messages,
    failure_errors,
    setup_times,
    status_counts,
    summary_table,
)

FORMATS = ("md", "html")


def write_report(run_dir: str | Path, out_dir: str | Path | None = None, formats=FORMATS, *,
                 shift: float = 0.010, failures: str = "time_limit", dpi: int = 110,
                 max_convergence_figures: int = 4, svg: bool = True) -> Path:
    """Write the report of ``run_dir`` into ``out_dir`` (default ``reports/<run name>``).

    Args:
        run_dir: a run directory in the results schema (``docs/results-schema.md``).
        out_dir: where to write; created if needed.
        formats: any of ``"md"`` (``README.md``) and ``"html"`` (``report.html``).  The plots are
            written as ``<name>.png`` (and ``<name>.svg`` unless ``svg=False``).
        shift: shift of the geometric mean of times [s] (qpbenchmark style).
        failures: ``"time_limit"`` (failed solves count at their time limit) or ``"measured"``.
        dpi: resolution of the PNGs.
        max_convergence_figures: convergence plots are drawn per figure, for at most this many.
        svg: also write (and link) each plot as SVG; False keeps a committed report small.

    Returns:
        The output directory.
    """
    formats = tuple(formats)
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ReportError(f"unknown report format(s) {bad}; valid: {', '.join(FORMATS)}")
    data = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path("reports") / data.name
    out.mkdir(parents=True, exist_ok=True)
    blocks = build_blocks(data, shift=shift, failures=failures, dpi=dpi,
                          max_convergence_figures=max_convergence_figures)
    if not svg:
        blocks = [dataclasses.replace(b, svg=None) if isinstance(b, Image) else b for b in blocks]
    images = [b for b in blocks if isinstance(b, Image)]
    remove_stale_plots(out, {b.name for b in images})
    for b in images:
        (out / f"{b.name}.png").write_bytes(b.png)
        if b.svg is not None:
            (out / f"{b.name}.svg").write_bytes(b.svg)
    title = f"{data.name} — nlpik benchmark report"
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
        ours = f.stem in stems or f.stem == ConvergencePlot.name or f.stem.startswith(ConvergencePlot.name + "-")
        if ours and f.stem not in keep:
            f.unlink()
            removed.append(f)
    return removed


def build_blocks(data: RunData, *, shift: float = 0.010, failures: str = "time_limit", dpi: int = 110,
                 max_convergence_figures: int = 4) -> list[Block]:
    """The whole report as blocks (see :mod:`nlpik.reports.document`)."""
    res = data.results
    blocks: list[Block] = [Heading(1, f"{data.name} — nlpik benchmark report"),
                           run_summary(data.meta, str(data.path))]
    blocks += [Note(n) for n in data.notes]
    blocks += setup_blocks(data.meta, res)
    blocks += figure_section(data)
    blocks += result_blocks(res, shift, failures)
    blocks += plot_blocks(data, dpi, shift, max_convergence_figures)
    return blocks


def figure_section(data: RunData) -> list[Block]:
    """Each figure rendered at rest and at a solved pose (:func:`nlpik.viz.figure_blocks`), or a
    note saying why not."""
    try:
        from nlpik.viz.report_figures import figure_blocks
    except ImportError as exc:  # pyvista missing: the rest of the report does not need it
        return [Heading(2, "Figures"), Note(f"The figures are not drawn: {exc}.")]
    return figure_blocks(data)


# ---- result tables ---------------------------------------------------------------------------
def result_blocks(res: pd.DataFrame, shift: float, failures: str) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Results"),
                           Paragraph(f"{len(res)} solves: {res['figure'].nunique()} figure(s), "
                                     f"{res['solver_label'].nunique()} solver label(s).")]
    head = ["success [%]", "95 % CI [%]", "shifted geom. mean [ms]", "relative [-]", "median time [ms]",
            "median iterations"]

    def rows(t: pd.DataFrame, keys: list[str]) -> list[list[str]]:
        return [[*(str(r[k]) for k in keys), str(r["n"]), fmt.pct(r["rate"]), fmt.interval(r["ci_low"], r["ci_high"]),
                 fmt.ms(r["shgeom"]), fmt.sig(r["relative"]), fmt.ms(r["median"]),
                 fmt.sig(r.get("median_iterations"))] for _, r in t.iterrows()]

    overall, how = summary_table(res, ("solver_label",), shift, failures)
    caption = (f"Success judged on recomputed forward kinematics, with Wilson 95 % intervals. Times are "
               f"per solve (setup and build excluded); the shifted geometric mean uses a shift of "
               f"{shift * 1e3:g} ms and {how}; relative is to the fastest solver (1.0 is the best). The "
               f"median time is of the measured times of all solves, failures included.")
    blocks += [Heading(3, "Per solver"),
               Table(["solver", "solves", *head], rows(overall, ["solver_label"]), caption,
                     numeric=set(range(1, 8)))]
    if res["figure"].nunique() > 1:
        by_fig, _ = summary_table(res, ("figure", "solver_label"), shift, failures)
        order = {f: i for i, f in enumerate(figure_order(res))}
        by_fig = by_fig.sort_values(["figure", "solver_label"], key=lambda s: s.map(order) if s.name == "figure" else s)
        blocks += [Heading(3, "Per solver and figure"),
                   Table(["figure", "solver", "solves", *head], rows(by_fig, ["figure", "solver_label"]),
                         "As above within each figure; relative is to the fastest solver on that figure.",
                         numeric=set(range(2, 9)))]
    counts = status_counts(res)
    blocks += [Heading(3, "Status counts"),
               Table(["solver", *counts.columns], [[lab, *map(str, row)] for lab, row in
                                                   zip(counts.index, counts.to_numpy().tolist())],
                     "Unified status of every solve (success is judged on recomputed FK; the back end's "
                     "own status is kept in `raw_status`).", numeric=set(range(1, counts.shape[1] + 1)))]
    em = error_messages(res)
    if len(em):
        blocks.append(Table(["solver", "status", "solves", "message (first line)"],
                            [[r.solver_label, r.status, str(r.count), r.message] for r in em.itertuples()],
                            "The commonest messages of solves that raised or were killed.", numeric={2}))
    fe = failure_errors(res)
    units = {**ERROR_COLUMNS, **VIOLATION_COLUMNS}
    cols = [c for c in fe.columns if c != "failures" and fe[c].notna().any()]
    blocks += [Heading(3, "Errors of the failures"),
               Table(["solver", "failures", *(f"{c} [{units.get(c, '-')}]" for c in cols)],
                     [[lab, str(int(r["failures"])), *(fmt.sig(r[c]) for c in cols)] for lab, r in fe.iterrows()],
                     "Median over the failed solves of each solver of the largest per-goal error "
                     "(position, orientation, ...) and of the largest violation; – where none failed.",
                     numeric=set(range(1, len(cols) + 2)))]
    st = setup_times(res)
    has_setup = "total_setup" in st.columns
    blocks += [Heading(3, "Setup and build times"),
               Table(["solver", "solves", *(["total setup [ms]", "largest setup [ms]"] if has_setup else []),
                      "median solve [ms]"],
                     [[lab, str(int(r["solves"])),
                       *([fmt.ms(r["total_setup"]), fmt.ms(r["max_setup"])] if has_setup else []),
                       fmt.ms(r["median_solve"])] for lab, r in st.iterrows()],
                     "Preparing a back end for a problem (compilation, solver construction) is timed as "
                     "setup, apart from the solves; a prepared back end is reused for later solves.",
                     numeric=set(range(1, 5 if has_setup else 3)))]
    bt = build_times(res)
    if len(bt):
        keys = [c for c in ("figure", "goal_set") if c in bt.columns]
        blocks.append(Table([*(k.replace("_", " ") for k in keys), "builds", "total build [ms]"],
                            [[*(str(r[k]) for k in keys), str(int(r["builds"])), fmt.ms(r["total_build"])]
                             for _, r in bt.iterrows()],
                            "Building the NLP of a figure × goal set (symbols, CasADi functions) is timed "
                            "once per build and not included in any solve or setup time.",
                            numeric={len(keys), len(keys) + 1}))
    return blocks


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


def plot_blocks(data: RunData, dpi: int, shift: float, max_convergence_figures: int) -> list[Block]:
    res, hist = data.results, data.history
    colors = solver_colors(sorted(res["solver_label"].unique()))
    blocks: list[Block] = [Heading(2, "Plots")]
    for cls in (SuccessPlot, TimesPlot, ProfilePlot, ScalingPlot):
        blocks += plot_block(cls(colors=colors), res, dpi)
    figures = figure_order(res)
    if hist is None:
        return blocks + plot_block(ConvergencePlot(colors=colors), None, dpi)
    shown = [f for f in figures if f in set(hist["figure"])] if "figure" in hist.columns else [None]
    if len(shown) > max_convergence_figures:
        blocks.append(Note(f"Convergence is drawn for {max_convergence_figures} of {len(shown)} figures "
                           f"(the smallest and the largest by DoF)."))
        half = max_convergence_figures // 2
        shown = shown[:max_convergence_figures - half] + shown[len(shown) - half:]
    for f in shown:
        sub = hist if f is None else hist[hist["figure"] == f]
        title = "Convergence" if f is None or len(figures) == 1 else f"Convergence: {f}"
        slug = "convergence" if f is None else "convergence-" + "".join(c if c.isalnum() else "-" for c in f)
        blocks += plot_block(ConvergencePlot(colors=colors, name=slug, title=title), sub, dpi)
    return blocks
