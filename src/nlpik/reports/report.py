"""``write_report``: a run directory -> Markdown (README.md + PNG/SVG beside it) and one
self-contained HTML page (report.html, images embedded).

Both open with versions, machine, settings and tolerances, then the results: success rates with
Wilson intervals, shifted geometric mean times, status counts, errors of the failures, setup
times, and the plots — each skipped with a note when its data is absent.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
from pathlib import Path

import pandas as pd

from nlpik.experiments.problems import with_groups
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
from nlpik.reports.provenance import history_subset, provenance_block, write_data
from nlpik.reports.run_data import ERROR_COLUMNS, VIOLATION_COLUMNS, ReportError, RunData, load_run
from nlpik.reports.setup_tables import run_summary, setup_blocks
from nlpik.reports.tables import (
    budgets,
    build_times,
    cap_stops,
    error_messages,
    failure_errors,
    refusals,
    setup_times,
    status_counts,
    summary_table,
    taken,
    time_split,
)

FORMATS = ("md", "html")


def write_report(
    run_dir: str | Path,
    out_dir: str | Path | None = None,
    formats=FORMATS,
    *,
    shift: float = 0.010,
    failures: str = "time_limit",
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
        shift: shift of the geometric mean of times [s] (qpbenchmark style).
        failures: ``"time_limit"`` (failed solves count at their time limit) or ``"measured"``.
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
    shift: float = 0.010,
    failures: str = "time_limit",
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
    blocks += result_blocks(res, shift, failures)
    blocks += plot_blocks(data, dpi, shift, max_convergence_figures)
    return blocks


def figure_section(data: RunData) -> list[Block]:
    """Each figure rendered at rest and at a solved pose
    (:func:`nlpik.reports.figure_renders.figure_blocks`), or a note saying why not."""
    try:
        from nlpik.reports.figure_renders import figure_blocks
    except ImportError as exc:  # pyvista missing: the rest of the report does not need it
        return [Heading(2, "Figures"), Note(f"The figures are not drawn: {exc}.")]
    return figure_blocks(data)


# ---- result tables ---------------------------------------------------------------------------
def result_blocks(res: pd.DataFrame, shift: float, failures: str) -> list[Block]:
    """The Results section: counts, per-solver and per-group tables, budgets, statuses, failures."""
    ran = taken(res)
    refused = len(res) - len(ran)
    blocks: list[Block] = [
        Heading(2, "Results"),
        Paragraph(
            f"{len(ran)} solves: {res['figure'].nunique()} figure(s), "
            f"{res['goal_set'].nunique() if 'goal_set' in res else 1} goal set(s), "
            f"{res['solver_label'].nunique()} solver label(s)"
            + (
                f"; {refused} case(s) refused (not run, not counted as failures: see below)."
                if refused
                else "."
            )
        ),
    ]
    head = [
        "success [%]",
        "95 % CI [%]",
        "shifted geom. mean [ms]",
        "relative [-]",
        "median time [ms]",
        "median iterations",
    ]

    def rows(t: pd.DataFrame, keys: list[str]) -> list[list[str]]:
        return [
            [
                *(str(r[k]) for k in keys),
                str(r["n"]),
                fmt.pct(r["rate"]),
                fmt.interval(r["ci_low"], r["ci_high"]),
                fmt.ms(r["shgeom"]),
                fmt.sig(r["relative"]),
                fmt.ms(r["median"]),
                fmt.sig(r.get("median_iterations")),
            ]
            for _, r in t.iterrows()
        ]

    overall, how = summary_table(res, ("solver_label",), shift, failures)
    caption = (
        f"Success judged on recomputed forward kinematics, with Wilson 95 % intervals. Times are "
        f"per solve (setup and build excluded); the shifted geometric mean uses a shift of "
        f"{shift * 1e3:g} ms and {how}; relative is to the fastest solver (1.0 is the best). The "
        f"median time is of the measured times of all solves, failures included."
    )
    blocks += [
        Heading(3, "Per solver"),
        Table(
            ["solver", "solves", *head],
            rows(overall, ["solver_label"]),
            caption,
            numeric=set(range(1, 8)),
        ),
    ]
    blocks += budget_blocks(res)
    grouped = with_groups(res)
    if grouped["group"].nunique() > 1:
        by_fig, _ = summary_table(grouped, ("group", "solver_label"), shift, failures)
        order = {f: i for i, f in enumerate(figure_order(grouped, "group"))}
        by_fig = by_fig.sort_values(
            ["group", "solver_label"], key=lambda s: s.map(order) if s.name == "group" else s
        )
        several = (grouped["group"] != grouped["figure"]).any()
        what = "figure and goal set" if several else "figure"
        blocks += [
            Heading(3, f"Per solver and {what}"),
            Table(
                [what, "solver", "solves", *head],
                rows(by_fig, ["group", "solver_label"]),
                f"As above within each {what} (figure/goal set where a figure has several goal "
                f"sets, which are never pooled); relative is to the fastest solver there.",
                numeric=set(range(2, 9)),
            ),
        ]
    counts = status_counts(res)
    blocks += [
        Heading(3, "Status counts"),
        Table(
            ["solver", *counts.columns],
            [
                [lab, *map(str, row)]
                for lab, row in zip(counts.index, counts.to_numpy().tolist(), strict=True)
            ],
            "Unified status of every solve (success is judged on recomputed FK; the back end's "
            "own status is kept in `raw_status`).",
            numeric=set(range(1, counts.shape[1] + 1)),
        ),
    ]
    rf = refusals(res)
    if len(rf):
        blocks += [
            Heading(3, "Refused"),
            Table(
                ["solver", "goal set", "cases", "reason"],
                [[r.solver_label, r.goal_set, str(r.cases), r.reason] for r in rf.itertuples()],
                "Cases whose back end does not take the problem (a goal kind, hard goals or "
                "constraint rows it cannot handle), found before anything ran. They are not "
                "failures: they are left out of the success rates and times above.",
                numeric={2},
            ),
        ]
    em = error_messages(res)
    if len(em):
        blocks.append(
            Table(
                ["solver", "status", "solves", "message (first line)"],
                [[r.solver_label, r.status, str(r.count), r.message] for r in em.itertuples()],
                "The commonest messages of solves that raised or were killed.",
                numeric={2},
            )
        )
    fe = failure_errors(res)
    units = {**ERROR_COLUMNS, **VIOLATION_COLUMNS}
    cols = [c for c in fe.columns if c != "failures" and fe[c].notna().any()]
    blocks += [
        Heading(3, "Errors of the failures"),
        Table(
            ["solver", "failures", *(f"{c} [{units.get(c, '-')}]" for c in cols)],
            [
                [lab, str(int(r["failures"])), *(fmt.sig(r[c]) for c in cols)]
                for lab, r in fe.iterrows()
            ],
            "Median over the failed solves of each solver of the largest per-goal error "
            "(position, orientation, ...) and of the largest violation; – where none failed.",
            numeric=set(range(1, len(cols) + 2)),
        ),
    ]
    st = setup_times(res)
    has_setup = "total_setup" in st.columns
    blocks += [
        Heading(3, "Setup and build times"),
        Table(
            [
                "solver",
                "solves",
                *(["total setup [ms]", "largest setup [ms]"] if has_setup else []),
                "median solve [ms]",
            ],
            [
                [
                    lab,
                    str(int(r["solves"])),
                    *([fmt.ms(r["total_setup"]), fmt.ms(r["max_setup"])] if has_setup else []),
                    fmt.ms(r["median_solve"]),
                ]
                for lab, r in st.iterrows()
            ],
            "Preparing a back end for a problem (compilation, solver construction) is timed as "
            "setup, apart from the solves; a prepared back end is reused for later solves.",
            numeric=set(range(1, 5 if has_setup else 3)),
        ),
    ]
    blocks += time_split_blocks(res)
    bt = build_times(res)
    if len(bt):
        keys = [c for c in ("figure", "goal_set") if c in bt.columns]
        blocks.append(
            Table(
                [*(k.replace("_", " ") for k in keys), "builds", "total build [ms]"],
                [
                    [*(str(r[k]) for k in keys), str(int(r["builds"])), fmt.ms(r["total_build"])]
                    for _, r in bt.iterrows()
                ],
                "Building the NLP of a figure × goal set (symbols, CasADi functions) is timed "
                "once per build and not included in any solve or setup time.",
                numeric={len(keys), len(keys) + 1},
            )
        )
    return blocks


def time_split_blocks(res: pd.DataFrame) -> list[Block]:
    """Where the solve time goes: function evaluations against the back end's own work."""
    ts = time_split(res)
    if ts.empty:
        return []
    blocks: list[Block] = [Heading(3, "Where the time goes")]
    timed = ts[ts["timed"] > 0]
    untimed = ts[ts["timed"] == 0]["solver_label"].tolist()
    if timed.empty:
        return blocks + [
            Note(
                "No solve's evaluations were timed: back ends on CasADi's nlpsol (IPOPT, SQP, "
                "fatrop) report theirs, the others with `time_evals = true` in [experiment]."
            )
        ]
    blocks.append(
        Table(
            [
                "solver",
                "timed solves",
                "median solve [ms]",
                "median in evaluations [ms]",
                "in evaluations [%]",
                "largest parts (share of the solve time)",
            ],
            [
                [
                    r.solver_label,
                    f"{r.timed}/{r.solves}",
                    fmt.ms(r.median_solve),
                    fmt.ms(r.median_eval),
                    fmt.pct(r.eval_share, 0),
                    r.parts or "–",
                ]
                for r in timed.itertuples()
            ],
            "A solve's time split into CasADi function evaluations (f, gradient, Hessian, "
            "Jacobians, the residual; CasADi's per-function `t_wall_*` for nlpsol back ends, each "
            "buffered call timed for the others) and the back end's own work (its linear algebra, "
            "QPs, line search and bookkeeping, and the history callback); the share is the median "
            "over solves of evaluation time / solve time. Timing each call adds about 0.3 µs to "
            "it.",
            numeric={1, 2, 3, 4},
        )
    )
    if untimed:
        blocks.append(
            Paragraph(
                f"Not timed: {', '.join(untimed)} (a back end with its own loop is timed with "
                f"`time_evals = true`)."
            )
        )
    return blocks


def _budget_text(max_iter: float, time_limit: float) -> str:
    its = "no iteration cap" if math.isnan(max_iter) else f"at most {max_iter:.0f} iterations"
    tl = "no time limit" if math.isnan(time_limit) else f"{time_limit:g} s"
    return f"{its} and {tl} per solve"


def budget_blocks(res: pd.DataFrame) -> list[Block]:
    """The budget every solver ran with (the same for all unless an entry set its own), and a note
    for each solver whose failures stopped on its iteration cap."""
    b = budgets(res)
    if b.empty:
        return []
    pairs = list(zip(b["max_iter"], b["time_limit"], strict=True))
    common = max(set(pairs), key=pairs.count, default=None)
    if len(set(pairs)) == 1:
        text = f"Budget: every solver ran with the same budget, {_budget_text(*common)}."
    else:
        others = [
            f"{lab}: {_budget_text(m, t)}"
            for lab, m, t in zip(b.index, b["max_iter"], b["time_limit"], strict=True)
            if (m, t) != common
        ]
        text = (
            f"Budget: {_budget_text(*common)} for every solver but {len(others)}, whose entries "
            f"set their own ({'; '.join(others)})."
        )
    text += (
        " An iteration is each back end's own (an IPOPT or SQP iteration, a CCD or FABRIK sweep "
        "over the joints, NLopt's evals_per_iter evaluations; summed over the attempts of "
        "restarts)."
    )
    blocks: list[Block] = [Paragraph(text)]
    caps = cap_stops(res)
    for lab, r in caps[caps["at_cap"] > 0].iterrows():
        blocks.append(
            Note(
                f"{lab} stopped on its iteration cap (max_iter = {r['max_iter']:.0f}) in "
                f"{int(r['at_cap'])} of its {int(r['solves'])} solves ({int(r['at_cap'])} of its "
                f"{int(r['failures'])} failures): its success rate is bounded by the budget, "
                f"not only by its method."
            )
        )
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
