"""Solve-time distributions per solver and group (figure, or figure/goal set): box plots of every
solve, failures marked."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nlpik.experiments.problems import with_groups
from nlpik.reports.plots.base import Plot, figure_order, log_axis, new_figure
from nlpik.reports.tables import taken, time_limits

#: Times below this are drawn at it on the log axis [s].
TIME_FLOOR = 1e-7
#: Widest figure [in] that still gets panels side by side (each panel grows with the solvers).
MAX_WIDTH = 16.0


class TimesPlot(Plot):
    """One panel per group (figure, or figure/goal set where a figure has several); per solver a box
    plot of all solve times [s] (failures included), with each solve as a dot (success) or a red
    cross (failure); dashed: the time limit."""

    name = "times"
    title = "Solve times"

    def __init__(self, max_points: int = 400, seed: int = 0, **kw) -> None:
        super().__init__(**kw)
        self.max_points = max_points
        self.seed = seed

    def plot(self, df: pd.DataFrame) -> Figure:
        """One panel per group: box plots of the solve times [s] per solver label."""
        df = taken(with_groups(df))
        figures = figure_order(df, "group")
        labels = sorted(df["solver_label"].unique())
        panel = 1.0 + 0.55 * len(labels)  # [in] a panel's width: room for each solver's box
        ncol = max(1, min(3, len(figures), int(MAX_WIDTH // panel)))  # many solvers: fewer columns
        nrow = math.ceil(len(figures) / ncol)
        fig = new_figure(max(4.0, panel * ncol), 3.3 * nrow)
        axes = fig.subplots(nrow, ncol, squeeze=False, sharey=True)
        rng = np.random.default_rng(self.seed)
        limits = time_limits(df)
        for ax, figure in zip(axes.flat, figures, strict=False):  # the grid may have spare cells
            sub = df[df.group == figure]
            # no solve ran: no time to show (the caption counts them)
            sub = sub[sub["solve_time"].notna()]
            data = [
                np.maximum(
                    sub.loc[sub.solver_label == lab, "solve_time"].to_numpy(float), TIME_FLOOR
                )
                for lab in labels
            ]
            pos = np.arange(1, len(labels) + 1)
            keep = [i for i, d in enumerate(data) if d.size]
            box = ax.boxplot(
                [data[i] for i in keep],
                positions=pos[keep],
                widths=0.6,
                showfliers=False,
                patch_artist=True,
                medianprops={"color": "black"},
            )
            for patch, i in zip(box["boxes"], keep, strict=True):
                patch.set_facecolor(self.color(labels[i], labels))
                patch.set_alpha(0.35)
            for i, lab in enumerate(labels):
                s = sub[sub.solver_label == lab]
                if len(s) > self.max_points:
                    s = s.sample(self.max_points, random_state=self.seed)
                t = np.maximum(s["solve_time"].to_numpy(float), TIME_FLOOR)
                ok = s["success"].to_numpy(bool)
                x = pos[i] + rng.uniform(-0.18, 0.18, t.size)
                ax.plot(x[ok], t[ok], ".", ms=3, color=self.color(lab, labels), alpha=0.7)
                ax.plot(x[~ok], t[~ok], "x", ms=4, color="tab:red", alpha=0.9)
            tl = limits[df.group == figure].dropna()
            if len(tl):
                ax.axhline(tl.max(), ls="--", lw=0.8, color="gray")
            log_axis(ax, "y")
            ax.set_xticks(pos, labels, rotation=30, ha="right", fontsize=7)
            ax.set_title(figure, fontsize=9)
            ax.set_xlabel("solver")
            ax.grid(axis="y", which="both", alpha=0.25)
        for ax in axes[:, 0]:
            ax.set_ylabel("solve time [s]")
        for ax in list(axes.flat)[len(figures) :]:
            ax.set_visible(False)
        handles = [
            axes.flat[0].plot([], [], ".", color="gray", label="success")[0],
            axes.flat[0].plot([], [], "x", color="tab:red", label="failure")[0],
        ]
        if limits.notna().any():
            handles.append(
                axes.flat[0].plot([], [], "--", color="gray", lw=0.8, label="time limit")[0]
            )
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=7)
        return fig

    def caption(self, df: pd.DataFrame) -> str:
        """What the boxes and dots show, failures, times below the floor and the limit."""
        df = taken(df)
        failed = int((~df["success"]).sum())
        tiny = int((df["solve_time"] < TIME_FLOOR).sum())
        text = (
            "Wall-clock time of every solve [s], log scale; boxes span the quartiles of all "
            "solves with the median as a line, whiskers 1.5 IQR. Failures are included in the "
            f"boxes and drawn as red crosses ({failed} of {len(df)} solves failed); setup and "
            "build times are not included (see the setup table)."
        )
        if tiny:
            text += f" {tiny} time(s) below {TIME_FLOOR:g} s are drawn at {TIME_FLOOR:g} s."
        untimed = int(df["solve_time"].isna().sum())
        if untimed:
            text += f" {untimed} solve(s) have no time (no solve ran) and are not drawn."
        return text
