"""Report plots: each a small :class:`~nlpik.reports.plots.base.Plot` class in its own module,
taking a pandas DataFrame and returning a matplotlib Figure."""

from __future__ import annotations

from nlpik.reports.plots.base import Plot, solver_colors
from nlpik.reports.plots.convergence import ConvergencePlot
from nlpik.reports.plots.profiles import ProfilePlot
from nlpik.reports.plots.scaling import ScalingPlot
from nlpik.reports.plots.success import SuccessPlot
from nlpik.reports.plots.times import TimesPlot

__all__ = [
    "ConvergencePlot",
    "Plot",
    "ProfilePlot",
    "ScalingPlot",
    "SuccessPlot",
    "TimesPlot",
    "solver_colors",
]
