"""The error measures a solve is judged by, defined once.

A goal reports its error in one or more *goal measures* (a position goal in ``position`` [m], a
pose goal in ``position`` and ``orientation`` [rad], ...); a solve succeeds when every goal's
errors are within the tolerance of their measure and no joint limit, linear row or hard-goal row
is violated by more than the ``constraint`` tolerance.  Everything that names a measure — the
goals, the problem's success test, the experiment config's ``tolerances`` table, the result and
history columns (``err_<measure>``), the report labels and the docs — takes it from here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Measure:
    """One error measure.

    Attributes:
        name: the key in goal errors and in ``tolerances`` tables (``"position"``).
        unit: its unit (``"m"``, ``"rad"``).
        tolerance: the default success tolerance, in ``unit``.
        meaning: what it measures, for tables and docs.
    """

    name: str
    unit: str
    tolerance: float
    meaning: str

    @property
    def column(self) -> str:
        """The results/history column of the largest error over the goals: ``err_<name>``."""
        return f"err_{self.name}"

    @property
    def label(self) -> str:
        """An axis or table label such as ``position error [m]``."""
        return f"{self.name} error [{self.unit}]"


#: Goal measures, in report order.
GOAL_MEASURES: tuple[Measure, ...] = (
    Measure("position", "m", 1e-3, "distance of a site's origin from its target point"),
    Measure(
        "orientation", "rad", 1e-2, "geodesic angle between a site's frame and its target frame"
    ),
    Measure("aim", "rad", 1e-2, "angle between a site's aim axis and the direction to its target"),
    Measure("distance", "m", 1e-3, "distance of a site from its line, plane or region"),
    Measure(
        "com",
        "m",
        1e-3,
        "distance of the centre of mass (or its ground projection) from its target",
    ),
    Measure(
        "support",
        "m",
        1e-3,
        "how far the ground projection of the centre of mass lies outside the support polygon "
        "shrunk by its margin",
    ),
    Measure(
        "penetration",
        "m",
        1e-3,
        "how far the closest collision pair is inside its minimum distance (d_min minus the "
        "least distance, if positive)",
    ),
)

#: Violations of the limits and constraints, judged against one tolerance.
CONSTRAINT = Measure(
    "constraint",
    "rad, m or row units",
    1e-6,
    "largest violation of a joint limit, linear row or hard-goal row beyond its bounds",
)


@dataclass(frozen=True)
class Violation:
    """One kind of constraint violation a solve reports (``viol_<name>`` in the results)."""

    name: str
    unit: str
    meaning: str

    @property
    def column(self) -> str:
        """The results column ``viol_<name>``."""
        return f"viol_{self.name}"


#: The violations a solve reports, each judged against :data:`CONSTRAINT`'s tolerance.
VIOLATIONS: tuple[Violation, ...] = (
    Violation("bounds", "rad or m", "largest joint-limit violation"),
    Violation("linear", "row units", "largest linear-constraint violation"),
    Violation("hard", "row units", "largest hard-goal constraint violation"),
)

#: Every measure with a tolerance: the goal measures and ``constraint``.
MEASURES: dict[str, Measure] = {m.name: m for m in (*GOAL_MEASURES, CONSTRAINT)}
#: Default success tolerances by measure name.
DEFAULT_TOLERANCES: dict[str, float] = {m.name: m.tolerance for m in MEASURES.values()}
#: Units by goal-measure name.
ERROR_UNITS: dict[str, str] = {m.name: m.unit for m in GOAL_MEASURES}
