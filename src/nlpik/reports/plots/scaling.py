"""Scaling with problem size: time per solve and per iteration against DoF, log–log, with slopes.

A slope is fitted only along a *family* the run sweeps — figures of one built-in kind that differ
in one size parameter (``chain-N``; ``octopus-AxL`` with A or L fixed) under the same goal set —
never across unrelated figures (a 32-DoF robot and the 90-DoF hands).  Points and fits use the
successful solves only: a failure's time says when the back end stopped (often at the time
limit), not how its cost grows; how many were left out is said in the caption.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nlpik.reports.plots.base import LEGEND_WIDTH, Plot, log_axis, new_figure
from nlpik.reports.stats import fit_power_law
from nlpik.reports.tables import taken

_CHAIN = re.compile(r"^chain-(\d+)$")
_OCTOPUS = re.compile(r"^octopus-(\d+)x(\d+)$")


def families(df: pd.DataFrame) -> dict[tuple[str, str], str]:
    """(figure, goal set) -> family label, for the figures that lie along a family the run sweeps
    (two or more sizes of one kind under one goal set): ``chain-N``, ``octopus-8xL`` (arms fixed),
    ``octopus-Ax12`` (links fixed); a ``/goal set`` suffix where families of several goal sets
    exist.  Figures in no family are absent."""
    pairs = (
        df[["figure", "goal_set"]].drop_duplicates()
        if "goal_set" in df.columns
        else df[["figure"]].drop_duplicates().assign(goal_set="")
    )
    found: dict[tuple[str, str], str] = {}
    chains: dict[str, list[str]] = {}
    octo: dict[str, list[tuple[str, int, int]]] = {}
    for fig, gs in pairs.itertuples(index=False):
        if m := _CHAIN.match(str(fig)):
            chains.setdefault(gs, []).append(fig)
        elif m := _OCTOPUS.match(str(fig)):
            octo.setdefault(gs, []).append((fig, int(m.group(1)), int(m.group(2))))
    for gs, figs in chains.items():
        if len(set(figs)) >= 2:
            found.update({(f, gs): "chain-N" for f in figs})
    for gs, figs in octo.items():
        for fixed, name in ((1, "octopus-{}xL"), (2, "octopus-Ax{}")):
            groups: dict[int, list[str]] = {}
            for f in figs:
                if (f[0], gs) not in found:
                    groups.setdefault(f[fixed], []).append(f[0])
            for value, members in groups.items():
                if len(members) >= 2:
                    found.update({(f, gs): name.format(value) for f in members})
    if len({gs for _, gs in found}) > 1:
        found = {(f, gs): f"{fam}/{gs}" for (f, gs), fam in found.items()}
    return found


def family_column(df: pd.DataFrame) -> pd.Series:
    """Each row's family (:func:`families`), or its figure label where it is in none."""
    fam = families(df)
    gs = df["goal_set"] if "goal_set" in df.columns else pd.Series("", index=df.index)
    return pd.Series(
        [fam.get((f, g), f) for f, g in zip(df["figure"], gs, strict=True)],
        index=df.index,
        name="family",
    )


def scaling_points(df: pd.DataFrame, per_iteration: bool = False) -> pd.DataFrame:
    """Per (solver_label, family, dof): median, first and third quartile of the time [s] of the
    successful solves, ``n`` of them and ``excluded`` (failures left out).  ``family`` is the
    figure's family (:func:`families`) or the figure itself.

    ``per_iteration`` divides each solve's time by its iteration count (solves with 0 iterations
    are left out).
    """
    df = taken(df)
    t = df["solve_time"].astype(float)
    if per_iteration:
        it = df["iterations"].astype(float)
        t = t / it.where(it > 0)
    ok = df["success"].astype(bool)
    frame = df[["solver_label", "dof"]].assign(family=family_column(df), t=t.where(ok), failed=~ok)
    keys = ["solver_label", "family", "dof"]
    g = frame.groupby(keys)
    out = pd.DataFrame(
        {
            "median": g["t"].median(),
            "q1": g["t"].quantile(0.25),
            "q3": g["t"].quantile(0.75),
            "n": g["t"].count(),
            "excluded": g["failed"].sum(),
        }
    ).reset_index()
    return out


def scaling_slopes(
    df: pd.DataFrame, per_iteration: bool = False
) -> dict[tuple[str, str], tuple[float, float]]:
    """(solver_label, family) -> (k, c) of the fit median time = c·dof^k over the family's DoF
    values (successful solves only; families with fewer than two DoF values with a median are left
    out, and so are figures in no family)."""
    fam = set(families(df).values())
    pts = scaling_points(df, per_iteration)
    out = {}
    for (lab, family), g in pts.groupby(["solver_label", "family"]):
        g = g[g["median"] > 0]
        if family in fam and g["dof"].nunique() >= 2:
            out[(lab, family)] = fit_power_law(g["dof"], g["median"])
    return out


#: Neighbouring DoF labels on the log axis are at least this factor apart.
MIN_TICK_RATIO = 1.25


def dof_ticks(ax, dofs) -> None:
    """Log x axis labelled at the DoF values themselves (plain numbers, no minor labels)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator, ScalarFormatter

    ax.set_xscale("log")
    shown = (
        dofs
        if len(dofs) <= 8
        else list(np.unique(np.geomspace(dofs[0], dofs[-1], 8).round().astype(int)))
    )
    spaced = [shown[-1]]  # labels closer than a factor 1.25 overlap (90, 96, 100): keep the larger
    for d in reversed(shown[:-1]):
        if spaced[0] / d >= MIN_TICK_RATIO:
            spaced.insert(0, d)
    ax.xaxis.set_major_locator(FixedLocator(spaced))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


class ScalingPlot(Plot):
    """Left: median time per solve; right: median time per iteration; both against DoF, log–log,
    over the successful solves, quartiles as whiskers; along each family the run sweeps the
    least-squares line on the logs dashed, its slope in the legend; figures in no family hollow."""

    name = "scaling"
    title = "Scaling with degrees of freedom"

    def skip_reason(self, df):
        """The base reasons, or no dof column, a single DoF, or no successful solve."""
        reason = super().skip_reason(df)
        if reason:
            return reason
        if "dof" not in df.columns:
            return "the results have no dof column"
        n = df["dof"].nunique()
        if n < 2:
            return f"the run has a single DoF ({df['dof'].iloc[0]}); scaling needs two or more"
        if not taken(df)["success"].astype(bool).any():
            return "no solve succeeded, and scaling is measured on successful solves"
        return None

    def plot(self, df: pd.DataFrame) -> Figure:
        """Median successful solve time [s] (and per iteration) against DoF, log–log, with fits."""
        df = taken(df)
        labels = sorted(df["solver_label"].unique())
        fam = set(families(df).values())
        panels = [(False, "successful solve time [s]")]
        if "iterations" in df.columns and (df["iterations"] > 0).any():
            panels.append((True, "successful solve time per iteration [s]"))
        # a legend per panel would cover it: panels stacked, legends beside them
        many = len(labels) > 8
        if many:
            fig = new_figure(6.2 + LEGEND_WIDTH, 3.8 * len(panels))
            axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
        else:
            fig = new_figure(4.6 * len(panels) + 1.6 + LEGEND_WIDTH * 0.7, 3.8)
            axes = fig.subplots(1, len(panels), squeeze=False)[0]
        for ax, (per_it, ylabel) in zip(axes, panels, strict=True):
            pts = scaling_points(df, per_it)
            slopes = scaling_slopes(df, per_it)
            for lab in labels:
                mine = pts[(pts.solver_label == lab) & (pts["median"] > 0)]
                if mine.empty:
                    continue
                c = self.color(lab, labels)
                fits = {f: k for (lb, f), k in slopes.items() if lb == lab}
                legend = (
                    f"{lab} (slope {next(iter(fits.values()))[0]:.2f})"
                    if len(fits) == 1
                    else f"{lab} ("
                    + ", ".join(f"{f} {k:.2f}" for f, (k, _) in sorted(fits.items()))
                    + ")"
                    if fits
                    else f"{lab} (no fit)"
                )
                first = True
                for family, g in mine.sort_values("dof").groupby("family", sort=True):
                    err = np.vstack([g["median"] - g["q1"], g["q3"] - g["median"]])
                    member = family in fam
                    ax.errorbar(
                        g["dof"],
                        g["median"],
                        yerr=err,
                        fmt="o" if member else "s",
                        ms=4,
                        color=c,
                        mfc=c if member else "none",
                        capsize=2,
                        label=legend if first else None,
                    )
                    first = False
                    if family in fits:
                        k, cc = fits[family]
                        x = np.geomspace(g["dof"].min(), g["dof"].max(), 50)
                        ax.plot(x, cc * x**k, "--", color=c, lw=1)
            dof_ticks(ax, sorted(df["dof"].unique()))
            log_axis(ax, "y")
            ax.set_xlabel("degrees of freedom [-]")
            ax.set_ylabel(ylabel)
            ax.grid(which="both", alpha=0.25)
            ax.legend(
                fontsize=7,
                title="solver (fitted slope)",
                title_fontsize=7,
                loc="upper left",
                bbox_to_anchor=(1.02, 1.0),
                ncols=2 if len(labels) > 16 else 1,
            )
        return fig

    def caption(self, df: pd.DataFrame) -> str:
        """The fitted log–log slopes per solver label and family, and what was left out."""
        df = taken(df)
        slopes = scaling_slopes(df)
        fam = sorted(set(families(df).values()))
        fits = ", ".join(
            f"{lab}{'' if len(fam) == 1 else ' on ' + f}: t ∝ dof^{k:.2f}"
            for (lab, f), (k, _) in sorted(slopes.items())
        )
        failed = int((~df["success"].astype(bool)).sum())
        per = fam[0] if len(fam) == 1 else "each family"
        text = (
            f"Median over the successful solves at each DoF, whiskers the quartiles; the {failed} "
            f"failed solve(s) of {len(df)} are left out (a failure's time says when the back end "
            "stopped, often at the time limit, not how its cost grows). "
        )
        if fam:
            text += (
                "Dashed: least-squares fits of log t = k·log dof + log c to the medians along "
                f"{per} ({', '.join(fam)}: sizes of one figure kind under one goal set), "
                f"{fits or 'none'}. "
            )
        else:
            text += (
                "No fit: the run sweeps no family of figures (chain-N, octopus-AxL) under one "
                "goal set. "
            )
        others = sorted(set(df["figure"]) - {f for f, _ in families(df)})
        if others:
            text += (
                f"Figures in no family ({', '.join(others)}) are drawn as hollow squares without a "
                "fit: a slope across unrelated figures is not a scaling law."
            )
        return text.strip()
