"""(solver, goal set) pairs of a config that a back end does not take, found before anything runs.

A back end declares what it takes (:class:`~nlpik.solvers.takes.Takes`); a goal set demands soft
goal kinds, hard goals, linear rows and equalities (:class:`~nlpik.solvers.takes.Demands`), read
here from the config without building anything — except where only the built problem can tell
(a back end that takes inequality rows only, and hard goals whose rows may be equalities): then
that figure × goal set is built once to decide.  ``nlpik run --dry-run`` lists the refused pairs;
``nlpik run`` records their cases with status ``refused`` without running them, and reports show
them apart from failures.
"""

from __future__ import annotations

from dataclasses import dataclass

from nlpik.experiments.cases import ProblemSpec
from nlpik.experiments.specs import Config
from nlpik.solvers.takes import Demands


@dataclass(frozen=True)
class Refusal:
    """One refused pair: a solver label on one figure × goal set, and the back end's reason."""

    figure: str
    goal_set: str
    solver_label: str
    reason: str


def _goal_name(d: dict) -> str:
    site = d.get("site")
    return f"{d['kind']}:{site}" if site else str(d["kind"])


def spec_demands(spec: ProblemSpec) -> Demands:
    """What the goal set of ``spec`` demands, from the config alone; ``equalities`` is None when
    hard goals make it depend on the built problem."""
    gs = spec.goal_set
    if gs.generator == "file":
        goals = [dict(d) for d in gs.file_targets[0]]
        flags = [bool(d.get("hard", False)) for d in goals]
    else:
        goals = [
            dict(d) for d in gs.template for _ in range(2 if gs.generator == "conflict" else 1)
        ]
        flags = [False] * len(goals)
    hard = set(gs.hard) | {i for i, h in enumerate(flags) if h}
    equal_rows = [f"linear {r['name']!r}" for r in gs.linear if "eq" in r]
    equal_rows += [f"linear '{a} = {b}'" for g in gs.equal for a, b in zip(g, g[1:], strict=False)]
    n_linear = len(gs.linear) + sum(len(g) - 1 for g in gs.equal)
    return Demands(
        soft=tuple((_goal_name(d), str(d["kind"])) for i, d in enumerate(goals) if i not in hard),
        hard=tuple(_goal_name(d) for i, d in enumerate(goals) if i in hard),
        linear=n_linear,
        equalities=None if hard else tuple(equal_rows),
    )


def find_refusals(config: Config) -> list[Refusal]:
    """Every (figure × goal set, solver label) of ``config`` whose back end does not take it."""
    from nlpik.errors import ConfigError, SolverError
    from nlpik.experiments.cases import expand_problems
    from nlpik.experiments.worker import build
    from nlpik.solvers import get_solver
    from nlpik.solvers.base import refusal
    from nlpik.solvers.takes import unmet

    out = []
    for spec in expand_problems(config):
        demands = spec_demands(spec)
        for solver in config.solvers:
            backend = get_solver(solver.name)()
            try:
                _, takes = backend.capabilities(dict(solver.settings))
            except SolverError as exc:  # a wrapper's inner back end that is unknown or unavailable
                raise ConfigError(f"{config.path}: solver {solver.label!r}: {exc}") from None
            why = refusal(backend, dict(solver.settings), demands)
            inequality = takes.rows == "inequality" and unmet(takes, demands) is None
            if demands.equalities is None and (why is not None or inequality):
                # only the built rows tell equalities apart (and which back ends take them)
                demands = Demands.of(build(spec).problem)
                why = refusal(backend, dict(solver.settings), demands)
            if why is not None:
                out.append(Refusal(spec.figure.label, spec.goal_set.name, solver.label, why))
    return out


def refusal_table(refusals: list[Refusal]):
    """A rich Table of the refused pairs (``nlpik run --dry-run``)."""
    from rich.markup import escape
    from rich.table import Table

    table = Table(
        title=f"{len(refusals)} refused (figure, goal set, solver) pairs: recorded as "
        f"'refused', not run"
    )
    for col in ("figure", "goal set", "solver", "reason"):
        table.add_column(col, overflow="fold")
    for r in refusals:
        table.add_row(
            escape(r.figure),
            escape(r.goal_set),
            escape(r.solver_label),
            escape(r.reason.split(". Use one")[0]),
        )
    return table
