"""Success rate per solver × group (figure, or figure/goal set where a figure has several) with
Wilson 95 % confidence intervals (grouped bars)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nlpik.experiments.problems import with_groups
from nlpik.reports.plots.base import Plot, figure_order, new_figure
from nlpik.reports.tables import REFUSED, success_table, taken


class SuccessPlot(Plot):
    """Bars: success rate [%] of each solver_label, grouped by figure (and goal set where a figure
    has several: :func:`~nlpik.experiments.problems.group_labels`); whiskers: Wilson CI.  Refused
    cases (a back end that does not take the problem) are left out of the rates."""

    name = "success"
    title = "Success rate"

    def __init__(self, confidence: float = 0.95, max_bars: int = 48, **kw) -> None:
        super().__init__(**kw)
        self.confidence = confidence
        self.max_bars = max_bars  # beyond this many solver × figure bars: a table of cells instead

    def heatmap(self, table: pd.DataFrame, figures: list[str], labels: list[str]) -> Figure:
        """Solvers (rows) × figures (columns), each cell coloured by its success rate and marked
        k/n: what grouped bars become when there are too many to read (a 7000-pixel-wide image
        for 23 solvers on 6 figures)."""
        t = table.set_index(["solver_label", "group"])
        rate = np.full((len(labels), len(figures)), np.nan)
        fig = new_figure(2.4 + 1.0 * len(figures), 1.0 + 0.24 * len(labels))
        ax = fig.add_subplot()
        for i, lab in enumerate(labels):
            for j, f in enumerate(figures):
                if (lab, f) in t.index:
                    r = t.loc[(lab, f)]
                    rate[i, j] = 100 * r["rate"]
                    ax.text(
                        j,
                        i,
                        f"{int(r['successes'])}/{int(r['n'])}",
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="white" if not 25 < rate[i, j] < 75 else "black",
                    )
        image = ax.imshow(rate, cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
        ax.set_xticks(range(len(figures)), figures, rotation=30, ha="right", fontsize=7)
        ax.set_yticks(range(len(labels)), labels, fontsize=7)
        ax.set_xlabel("figure (/goal set)")
        ax.set_ylabel("solver")
        fig.colorbar(image, ax=ax, label="success rate [%]", shrink=0.6)
        return fig

    def plot(self, df: pd.DataFrame) -> Figure:
        """Success-rate bars with Wilson intervals by group; a grid of counts when bars are many."""
        df = taken(with_groups(df))
        table = success_table(df, ("group", "solver_label"), self.confidence)
        figures = figure_order(df, "group")
        labels = sorted(df["solver_label"].unique())
        if len(figures) * len(labels) > self.max_bars:
            return self.heatmap(table, figures, labels)
        fig = new_figure(max(5.0, 1.2 + 0.45 * len(figures) * len(labels)), 3.8)
        ax = fig.add_subplot()
        width = 0.8 / len(labels)
        x0 = np.arange(len(figures))
        for j, label in enumerate(labels):
            t = table[table.solver_label == label].set_index("group").reindex(figures)
            x = x0 - 0.4 + width * (j + 0.5)
            rate = 100 * t["rate"].to_numpy(float)
            err = 100 * np.vstack([t["rate"] - t["ci_low"], t["ci_high"] - t["rate"]]).astype(float)
            ax.bar(
                x,
                rate,
                width,
                yerr=err,
                capsize=3,
                color=self.color(label, labels),
                label=label,
                error_kw={"elinewidth": 1},
            )
            if len(figures) * len(labels) <= 24:
                for xi, r in zip(x, t.itertuples(), strict=True):
                    if np.isfinite(r.rate):
                        ax.text(
                            xi,
                            1,
                            f"{r.successes}/{r.n}",
                            ha="center",
                            va="bottom",
                            fontsize=6,
                            rotation=90,
                            color="white" if r.rate > 0.15 else "black",
                        )
        ax.set_xticks(
            x0,
            figures,
            rotation=20 if len(figures) > 4 else 0,
            ha="right" if len(figures) > 4 else "center",
        )
        ax.set_xlabel("figure (/goal set)")
        ax.set_ylabel("success rate [%]")
        ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(1.0, 0.0), title="solver")
        return fig

    def caption(self, df: pd.DataFrame) -> str:
        """How many solves each bar counts, the confidence level and any refused cases."""
        refused = int((df["status"] == REFUSED).sum()) if "status" in df.columns else 0
        df = taken(with_groups(df))
        n = df.groupby(["group", "solver_label"]).size()
        span = f"{n.min()}" if n.min() == n.max() else f"{n.min()}–{n.max()}"
        text = (
            f"Share of solves judged successful on recomputed forward kinematics, per solver and "
            f"figure (and goal set, where a figure has several; {span} solves each"
        )
        text += f"; {refused} refused case(s) left out)" if refused else ")"
        if df["group"].nunique() * df["solver_label"].nunique() > self.max_bars:
            return text + (
                "; each cell gives successes/solves (too many solver × figure pairs for bars: "
                "the Wilson intervals are in the per-solver-and-figure table)."
            )
        return text + f"; whiskers are Wilson {100 * self.confidence:g} % confidence intervals."
