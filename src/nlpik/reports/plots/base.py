"""The plot contract: a small class per plot that takes a DataFrame and returns a Figure.

Report writers ask :meth:`Plot.skip_reason` first (data absent → a note instead of a plot), then
:meth:`Plot.plot` for the Figure and :meth:`Plot.caption` for the text under it.  Figures are
made with :class:`matplotlib.figure.Figure` directly (no pyplot state, any backend).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import ClassVar

import pandas as pd
from matplotlib.figure import Figure


class Plot(ABC):
    """Base of the report plots.

    Args:
        name: file stem of the saved images (default: the class's ``name``).
        title: heading in the report (default: the class's ``title``).
        colors: solver_label -> colour, so every plot of a report uses the same colours.
    """

    name: ClassVar[str] = ""
    title: ClassVar[str] = ""
    #: Which table the plot reads: "results" or "history".
    source: ClassVar[str] = "results"

    def __init__(
        self,
        *,
        name: str | None = None,
        title: str | None = None,
        colors: dict[str, str] | None = None,
    ) -> None:
        self.name = name or type(self).name
        self.title = title or type(self).title
        self.colors = dict(colors or {})

    def skip_reason(self, df: pd.DataFrame | None) -> str | None:
        """Why this plot cannot be drawn from ``df`` (``None`` when it can)."""
        if df is None or len(df) == 0:
            return f"no {self.source} rows"
        return None

    @abstractmethod
    def plot(self, df: pd.DataFrame) -> Figure:
        """Draw the plot of ``df``."""

    def caption(self, df: pd.DataFrame) -> str:
        """What the plot shows, in a sentence or two (units, aggregation, caveats)."""
        return ""

    def color(self, label: str, labels: Iterable[str]) -> str:
        """The colour of ``label``: the shared mapping if given, else its place among ``labels``."""
        if label in self.colors:
            return self.colors[label]
        order = sorted(set(labels))
        return solver_colors(order)[label]


def solver_colors(labels: Iterable[str]) -> dict[str, str]:
    """A stable colour per solver label: tab10, tab20 beyond ten labels, and tab20 + tab20b +
    tab20c (60 colours) beyond twenty, so two labels share a colour only beyond sixty."""
    import matplotlib

    labels = list(dict.fromkeys(labels))
    names = (
        ["tab10"]
        if len(labels) <= 10
        else ["tab20"]
        if len(labels) <= 20
        else ["tab20", "tab20b", "tab20c"]
    )
    palette = [matplotlib.colors.to_hex(c) for n in names for c in matplotlib.colormaps[n].colors]
    return {lab: palette[i % len(palette)] for i, lab in enumerate(labels)}


#: Width [in] added to a figure whose legend goes outside its axes (two columns of solver labels).
LEGEND_WIDTH = 3.5


def legend_outside(fig: Figure, ax, title: str, n: int) -> None:
    """The legend of ``ax``'s labelled artists to the right of ``fig`` (in two columns beyond 16
    entries), so that many solvers do not cover the data."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside right upper",
        fontsize=7,
        title=title,
        title_fontsize=7,
        ncols=2 if n > 16 else 1,
    )


def figure_order(df: pd.DataFrame, column: str = "figure") -> list[str]:
    """Labels of ``column`` (``figure`` or ``group``) ordered by DoF (when known), then by name."""
    if "dof" in df.columns:
        d = df.groupby(column)["dof"].min()
        return sorted(d.index, key=lambda f: (d[f], f))
    return sorted(df[column].unique())


def new_figure(width: float, height: float) -> Figure:
    """A Figure with constrained layout."""
    return Figure(figsize=(width, height), layout="constrained")


def log_axis(ax, which: str = "y", base: float = 10, numticks: int = 7) -> None:
    """Log scale on ``which`` axis with at most ``numticks`` labelled decades; minor ticks only when
    the range spans at most two decades (many minor ticks make drawing slow and the axis noisy)."""
    from matplotlib.ticker import LogLocator, NullLocator

    getattr(ax, f"set_{which}scale")("log", base=base)
    axis = ax.yaxis if which == "y" else ax.xaxis
    axis.set_major_locator(LogLocator(base=base, numticks=numticks))
    lo, hi = ax.get_ylim() if which == "y" else ax.get_xlim()
    if not (lo > 0 and hi / lo <= base**2):
        axis.set_minor_locator(NullLocator())
