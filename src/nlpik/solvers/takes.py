"""What a back end takes (:class:`Takes`) against what a problem demands (:class:`Demands`).

Every back end takes the joint limits.  Beside them it declares the soft goal kinds it handles and
which constraint rows (hard goals, linear rows, equalities) it takes.  :func:`unmet` compares the
two, and is the one check both :func:`~nlpik.solvers.solve` (on a built problem) and experiment
validation (on a config, before anything is built or run) use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nlpik.errors import SolverError, choices

#: What constraint rows a back end takes beside the joint limits (which every back end takes).
ROWS: dict[str, str] = {
    "all": "hard goals and linear rows, equalities and inequalities",
    "linear": "linear rows (equalities and inequalities), no hard goals",
    "inequality": "inequality rows only (hard goals or linear), no equalities",
    "none": "joint limits only: no hard goals, no linear rows",
}


@dataclass(frozen=True)
class Takes:
    """What a back end takes: soft ``goal_kinds`` (None: every kind) and constraint ``rows`` (a
    key of :data:`ROWS`)."""

    goal_kinds: tuple[str, ...] | None = None
    rows: str = "all"

    def __post_init__(self) -> None:
        if self.rows not in ROWS:
            raise SolverError(f"Takes.rows must be one of {choices(ROWS)}; got {self.rows!r}")

    def describe(self) -> str:
        """What it takes, in words (``nlpik solvers``, refusals)."""
        kinds = (
            f"goal kinds {choices(self.goal_kinds)} only; " if self.goal_kinds is not None else ""
        )
        return kinds + ROWS[self.rows]


@dataclass(frozen=True)
class Demands:
    """What a problem asks of a back end.

    Attributes:
        soft: (name, kind) of each soft goal, e.g. ("pose:tip", "pose").
        hard: names of the hard goals.
        linear: number of linear constraint rows.
        equalities: names of the constraint parts with equality rows (lbg = ubg), or None when
            they are not known without building the problem (hard goals of a config).
    """

    soft: tuple[tuple[str, str], ...]
    hard: tuple[str, ...] = ()
    linear: int = 0
    equalities: tuple[str, ...] | None = ()

    @classmethod
    def of(cls, problem) -> Demands:
        """The demands of a built :class:`~nlpik.problem.Problem`."""
        eq = np.flatnonzero(np.isfinite(problem.lbg) & (problem.lbg == problem.ubg))
        return cls(
            soft=tuple((g.name, g.kind) for g in problem.goals),
            hard=tuple(g.name for g in problem.hard_goals),
            linear=0 if problem.linear is None else int(problem.linear.m),
            equalities=tuple(_row_names(problem, eq)),
        )

    @property
    def has_constraints(self) -> bool:
        """Whether there is any constraint row (hard goals or linear rows)."""
        return bool(self.hard) or self.linear > 0


def _row_names(problem, rows: np.ndarray) -> list[str]:
    """Which hard goal or linear row each constraint row belongs to, for messages."""
    names: list[str] = []
    lin = problem.linear_rows
    for r in rows:
        name = f"row {r}"
        for b in problem.blocks:
            if b.g_slice is not None and b.g_slice.start <= r < b.g_slice.stop:
                name = f"hard {b.goal.name}"
        if problem.linear is not None and lin.start <= r < lin.stop:
            name = f"linear {problem.linear.names[r - lin.start]!r}"
        if name not in names:
            names.append(name)
    return names


def unmet(takes: Takes, demands: Demands) -> tuple[str, str] | None:
    """(what a back end that takes ``takes`` takes, what of ``demands`` it does not), or None when
    it takes them — also when that depends on equality rows not yet known (``equalities`` None)."""
    kinds = takes.goal_kinds
    if kinds is not None:
        bad = [name for name, kind in demands.soft if kind not in kinds]
        if bad:
            return f"goal kinds {choices(kinds)} only", f"goals of other kinds {bad}"
    if takes.rows == "all" or not demands.has_constraints:
        return None
    if takes.rows == "inequality":
        if demands.equalities:
            return (
                "inequality constraints only",
                f"equality rows ({', '.join(demands.equalities)})",
            )
        return None
    linear = takes.rows == "linear"
    has = []
    if demands.hard:
        has.append(f"hard goals {list(demands.hard)}")
    if demands.linear and not linear:
        has.append(f"{demands.linear} linear constraint rows")
    if not has:
        return None
    return (
        "soft goals and joint limits" + (" and linear constraints" if linear else "") + " only",
        " and ".join(has),
    )
