"""Dolan–Moré performance profiles of solve time over the whole problem set."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nlpik.experiments.problems import PROBLEM_KEYS, problem_keys
from nlpik.reports.plots.base import LEGEND_WIDTH, Plot, legend_outside, new_figure
from nlpik.reports.stats import performance_profile, performance_ratios


class ProfilePlot(Plot):
    """ρ_s(τ): the fraction of problems solver s solves within a factor τ of the fastest solver.

    A problem is a case without its solver (:data:`~nlpik.experiments.problems.PROBLEM_KEYS`:
    figure, goal set, target, start and its seed, repetition); failures have ratio ∞, so ρ_s(∞)
    is the share of the problems solver s solved — its success rate when it ran every problem.
    """

    name = "profile"
    title = "Performance profile"

    def skip_reason(self, df):
        """The base reasons, or a single solver, no problem keys, or no success at all."""
        reason = super().skip_reason(df)
        if reason:
            return reason
        if df["solver_label"].nunique() < 2:
            return "a performance profile compares solvers; this run has only one"
        if not problem_keys(df):
            return f"the results have none of the problem keys {list(PROBLEM_KEYS)}"
        if not df["success"].any():
            return "no solve succeeded, so every curve is zero"
        return None

    def plot(self, df: pd.DataFrame) -> Figure:
        """ρ_s(τ) per solver label, τ on a log₂ axis."""
        ratios = performance_ratios(df)
        finite = ratios.to_numpy(float)
        finite = finite[np.isfinite(finite)]
        tau_max = max(2.0, float(finite.max()) * 1.5) if finite.size else 2.0
        taus = np.unique(np.concatenate([[1.0], finite, [tau_max]]))
        rho = performance_profile(ratios, taus)
        labels = list(ratios.columns)
        fig = new_figure(6.0 + (LEGEND_WIDTH if len(labels) > 8 else 1.6), 3.8)
        ax = fig.add_subplot()
        widths = np.linspace(3.0, 1.2, len(labels)) if len(labels) > 1 else [1.5]
        for lab, lw in zip(
            labels, widths, strict=True
        ):  # widest first: coinciding curves show as stripes
            ax.step(
                taus,
                rho[lab].to_numpy(),
                where="post",
                color=self.color(lab, labels),
                label=lab,
                lw=lw,
            )
        ax.set_xscale("log", base=2)
        ax.set_xlim(1.0, tau_max)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("τ: solve time relative to the fastest solver on the problem [-]")
        ax.set_ylabel("fraction of problems solved within τ [-]")
        ax.grid(which="both", alpha=0.25)
        legend_outside(fig, ax, "solver", len(labels))  # inside, a legend covers the curves' ends
        return fig

    def caption(self, df: pd.DataFrame) -> str:
        """What a problem is, how τ is measured and how many problems no solver solved."""
        ratios = performance_ratios(df)
        none = int(np.isinf(ratios.to_numpy(float)).all(axis=1).sum())
        keys = ", ".join(k.replace("_", " ") for k in problem_keys(df))
        return (
            f"Dolan–Moré profile over {len(ratios)} problems (a problem is a case without its "
            f"solver: {keys}). Failures, refusals and a solver missing a problem count as an "
            f"infinite ratio, so each curve ends at the share of the problems that solver "
            f"solved; {none} problem(s) no solver solved count against all."
        )
