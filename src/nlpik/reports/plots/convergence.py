"""Convergence curves from the per-iteration history: median and interquartile band over solves."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nlpik.measures import GOAL_MEASURES
from nlpik.reports.plots.base import LEGEND_WIDTH, Plot, legend_outside, log_axis, new_figure
from nlpik.reports.stats import clip_floor

#: Series drawn (if present and not all NaN): column -> axis label with unit.
METRICS = {
    "objective": "objective f [-]",
    **{m.column: m.label for m in GOAL_MEASURES if m.name in ("position", "orientation")},
}


def by_iteration(hist: pd.DataFrame, column: str) -> pd.DataFrame:
    """Solves (rows, by case_id) × iteration (columns) of ``column``; a solve that stopped keeps
    its last value in later columns.
    """
    wide = hist.pivot_table(index="case_id", columns="iteration", values=column, aggfunc="last")
    return wide.sort_index(axis=1).ffill(axis=1)


def on_time_grid(hist: pd.DataFrame, column: str, grid: np.ndarray) -> np.ndarray:
    """Solves × ``grid`` [s]: each solve's latest recorded value at or before each time; before
    its first record a solve is still at its start, so it counts at its first recorded value
    (a late first record — a warm-up — must not drop it from the median); after it stopped, at
    its last value.
    """
    out = np.full((hist["case_id"].nunique(), grid.size), np.nan)
    for i, (_, g) in enumerate(hist.groupby("case_id", sort=True)):
        g = g.sort_values("elapsed", kind="stable")
        t, v = g["elapsed"].to_numpy(float), g[column].to_numpy(float)
        idx = np.searchsorted(t, grid, side="right") - 1
        out[i] = v[np.clip(idx, 0, None)]
    return out


def quartiles(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q1, median, q3) over axis 0, ignoring NaN; NaN where a column has no value."""
    values = np.asarray(values, dtype=float)
    q = np.full((3, values.shape[1]), np.nan)
    has = np.isfinite(values).any(axis=0)
    if has.any():
        q[:, has] = np.nanpercentile(values[:, has], [25, 50, 75], axis=0)
    return q[0], q[1], q[2]


def wrapper_labels(df: pd.DataFrame) -> set[str]:
    """Solver labels whose back end (column ``solver``) wraps another (``restarts`` around
    ``ipopt``): drawn dashed so the inner back end's line stays visible where the two coincide.
    """
    if "solver" not in df.columns:
        return set()
    from nlpik.errors import SolverError
    from nlpik.solvers import get_solver

    out = set()
    for label, name in df.groupby("solver_label")["solver"].first().items():
        try:
            if get_solver(str(name)).family == "wrapper":
                out.add(label)
        except SolverError:
            pass
    return out


class ConvergencePlot(Plot):
    """Median over solves (line) and interquartile band per solver_label.

    Up to ``max_lines`` solver labels: rows objective, position error, orientation error; columns
    against iteration and against wall time (elapsed); wrappers dashed; the legend beside the
    panels.  More labels: one small panel per solver label (objective against wall time, or
    against iteration when no time was recorded), its own median and band in colour over the
    other labels' medians in grey, so that every line can be read.
    """

    name = "convergence"
    title = "Convergence"
    source = "history"

    def __init__(self, floor: float = 1e-16, n_times: int = 200, max_lines: int = 6, **kw) -> None:
        super().__init__(**kw)
        self.floor = floor
        self.n_times = n_times
        self.max_lines = max_lines

    def metrics(self, hist: pd.DataFrame) -> list[str]:
        """The :data:`METRICS` columns that have at least one finite value."""
        return [
            c for c in METRICS if c in hist.columns and np.isfinite(hist[c].to_numpy(float)).any()
        ]

    def skip_reason(self, df):
        """The base reasons, or no history, or no finite objective or goal-error values."""
        reason = super().skip_reason(df)
        if reason:
            return "the run recorded no per-iteration history"
        if not self.metrics(df):
            return "the history has no finite objective or goal-error values"
        return None

    def time_grid(self, df: pd.DataFrame) -> np.ndarray | None:
        """Log-spaced wall times [s] spanning the recorded elapsed times (None: none recorded)."""
        elapsed = df["elapsed"].to_numpy(float)
        pos = elapsed[elapsed > 0]
        return (
            np.geomspace(pos.min(), max(pos.max(), pos.min() * 1.01), self.n_times)
            if pos.size
            else None
        )

    def faceted(self, df: pd.DataFrame) -> bool:
        """True when there are too many solver labels for one set of axes."""
        return df["solver_label"].nunique() > self.max_lines

    def plot(self, df: pd.DataFrame) -> Figure:
        """One facet per solver label when there are many, else every label on shared axes."""
        return self.facets(df) if self.faceted(df) else self.overlay(df)

    def overlay(self, df: pd.DataFrame) -> Figure:
        """Every label on shared axes: metrics × (iteration, wall time)."""
        metrics = self.metrics(df)
        labels = sorted(df["solver_label"].unique())
        wrappers = wrapper_labels(df)
        fig = new_figure(10.0 + LEGEND_WIDTH * 0.6, 2.6 * len(metrics) + 0.6)
        axes = fig.subplots(len(metrics), 2, squeeze=False)
        grid = self.time_grid(df)
        for lab in labels:
            h = df[df.solver_label == lab]
            c = self.color(lab, labels)
            ls = "--" if lab in wrappers else "-"
            n = h["case_id"].nunique()
            for row, col in enumerate(metrics):
                wide = by_iteration(h, col)
                q1, med, q3 = quartiles(np.maximum(wide.to_numpy(float), self.floor))
                ax = axes[row, 0]
                it = wide.columns.to_numpy(float)
                ax.plot(
                    it,
                    med,
                    color=c,
                    lw=1.5,
                    ls=ls,
                    label=f"{lab} (n={n})",
                    zorder=3 if ls == "--" else 2,
                )
                ax.fill_between(it, q1, q3, color=c, alpha=0.15, lw=0)
                if grid is not None:
                    q1, med, q3 = quartiles(np.maximum(on_time_grid(h, col, grid), self.floor))
                    ax = axes[row, 1]
                    ax.plot(grid, med, color=c, lw=1.5, ls=ls, zorder=3 if ls == "--" else 2)
                    ax.fill_between(grid, q1, q3, color=c, alpha=0.15, lw=0)
        for row, col in enumerate(metrics):
            for k, xlabel in enumerate(("iteration [-]", "wall time since solve start [s]")):
                ax = axes[row, k]
                log_axis(ax, "y")
                if k == 1 and grid is not None:
                    log_axis(ax, "x")
                ax.set_ylabel(METRICS[col])
                ax.set_xlabel(xlabel)
                ax.grid(which="major", alpha=0.25)
        legend_outside(fig, axes[0, 0], "solver (solves)", len(labels))
        return fig

    def facets(self, df: pd.DataFrame) -> Figure:
        """One panel per label: its median and band in colour, every other median in grey."""
        labels = sorted(df["solver_label"].unique())
        wrappers = wrapper_labels(df)
        grid = self.time_grid(df)
        ncol = 4 if len(labels) > 9 else 3
        nrow = -(-len(labels) // ncol)
        fig = new_figure(3.0 * ncol, 2.2 * nrow + 0.4)
        axes = fig.subplots(nrow, ncol, squeeze=False, sharex=True, sharey=True)
        curves = {}
        for lab in labels:
            h = df[df.solver_label == lab]
            if grid is not None:
                x, values = grid, on_time_grid(h, "objective", grid)
            else:
                wide = by_iteration(h, "objective")
                x, values = wide.columns.to_numpy(float), wide.to_numpy(float)
            curves[lab] = (x, *quartiles(np.maximum(values, self.floor)), h["case_id"].nunique())
        for ax, lab in zip(axes.flat, labels, strict=False):  # the grid may have spare cells
            for other, (x, _, med, _, _) in curves.items():
                if other != lab:
                    ax.plot(x, med, color="0.8", lw=0.8, zorder=1)
            x, q1, med, q3, n = curves[lab]
            c = self.color(lab, labels)
            ax.fill_between(x, q1, q3, color=c, alpha=0.25, lw=0, zorder=2)
            ax.plot(x, med, color=c, lw=1.8, ls="--" if lab in wrappers else "-", zorder=3)
            ax.set_title(f"{lab} (n={n})", fontsize=7)
            ax.grid(which="major", alpha=0.25)
        for ax in axes.flat:
            log_axis(ax, "y")
            if grid is not None:
                log_axis(ax, "x")
        for ax in list(axes.flat)[len(labels) :]:
            ax.set_visible(False)
        for ax in axes[-1, :]:
            ax.set_xlabel(
                "wall time since solve start [s]" if grid is not None else "iteration [-]",
                fontsize=7,
            )
        for ax in axes[:, 0]:
            ax.set_ylabel(METRICS["objective"], fontsize=7)
        return fig

    def clipped(self, df: pd.DataFrame) -> int:
        """How many history values lie below the floor (drawn at the floor)."""
        return sum(clip_floor(df[c].to_numpy(float), self.floor)[1] for c in self.metrics(df))

    def caption(self, df: pd.DataFrame) -> str:
        """What the curves show: median and interquartile band, layout, values at the floor."""
        n = self.clipped(df)
        if self.faceted(df):
            x = "wall time" if self.time_grid(df) is not None else "iteration"
            text = (
                f"One panel per solver ({df['solver_label'].nunique()} of them, too many for "
                f"shared axes): median (line) and interquartile band of the objective against {x} "
                "over its solves, the other solvers' medians in grey behind it"
            )
        else:
            text = "Median (line) and interquartile band over the solves of each solver"
        if wrapper_labels(df):
            text += (
                "; dashed: a back end wrapping another (restarts), drawn over its inner one's line"
            )
        text += (
            "; a solve that has stopped keeps its final value at later iterations and times, and "
            "one not yet recorded counts at its first value. Log scale: values below "
            f"{self.floor:g} (including exact zeros) are drawn at {self.floor:g}"
        )
        return text + (f" — {n} value(s) here." if n else "; none were.")
