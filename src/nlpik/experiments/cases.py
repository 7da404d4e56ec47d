"""Case expansion: figure × applicable goal set × target × start × solver setting × repetition.

A :class:`Case` is everything a worker needs to run one solve: plain, picklable data (the
:class:`ProblemSpec` it shares with every case of the same figure × goal set, and its own keys).
Its ``case_id`` is ``figure/goal_set/t<target>/<start>/<solver_label>/r<rep>``, stable across runs
of the same config, which is what ``--resume`` relies on.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from dataclasses import asdict, dataclass
from functools import cached_property

from nlpik.experiments.specs import Config, FigureSpec, GoalSetSpec, SolverSpec, StartSpec


@dataclass(frozen=True)
class ProblemSpec:
    """One figure × goal set: what a worker builds once and reuses for all its cases."""

    figure: FigureSpec
    goal_set: GoalSetSpec
    tolerances: dict  # experiment tolerances updated by the goal set's

    @property
    def key(self) -> tuple[str, str]:
        """(figure label, goal-set name)."""
        return (self.figure.label, self.goal_set.name)

    @cached_property
    def digest(self) -> str:
        """A digest of everything the built problem depends on (figure source and params, the
        goal set, the tolerances): a worker that outlives one run (a Dask worker, a notebook's
        serial runs) never reuses a problem built for another config under the same labels."""
        text = json.dumps(asdict(self), sort_keys=True, default=repr)
        return hashlib.sha1(text.encode(), usedforsecurity=False).hexdigest()


@dataclass(frozen=True, slots=True)
class Case:
    """One solve of an experiment."""

    case_id: str
    index: int
    problem: ProblemSpec
    target: int
    target_seed: int
    start: StartSpec
    solver: SolverSpec
    repetition: int

    @property
    def key(self) -> tuple[str, str]:
        """The problem this case solves: (figure label, goal-set name)."""
        return self.problem.key

    def keys(self) -> dict:
        """The identifying fields (JSON-ready): what ``cases.json`` lists."""
        return {
            "case_id": self.case_id,
            "figure": self.problem.figure.label,
            "goal_set": self.problem.goal_set.name,
            "target": self.target,
            "target_seed": self.target_seed,
            "start": self.start.kind,
            "start_seed": self.start.seed,
            "solver": self.solver.name,
            "solver_label": self.solver.label,
            "settings": self.solver.settings_json,
            "repetition": self.repetition,
            "case_index": self.index,
        }


def target_seed(goal_set: GoalSetSpec, target: int) -> int:
    """The seed target ``target`` is generated from: the goal set's seed + the target index (-1 for
    file targets)."""
    return -1 if goal_set.generator == "file" else goal_set.seed + target


def case_id(
    figure: str, goal_set: str, target: int, start: StartSpec, solver_label: str, repetition: int
) -> str:
    """``figure/goal_set/t<target>/<start>/<solver_label>/r<rep>``."""
    return f"{figure}/{goal_set}/t{target}/{start.token}/{solver_label}/r{repetition}"


def expand_problems(config: Config) -> list[ProblemSpec]:
    """Every figure × applicable goal set of ``config``, in a stable order."""
    return [
        ProblemSpec(fig, gs, {**config.experiment.tolerances, **gs.tolerances})
        for fig in config.figures
        for gs in config.goal_sets
        if fig.label in gs.figures
    ]


def expand(config: Config) -> list[Case]:
    """Every case of ``config``, grouped by problem (figure × goal set), in a stable order."""
    cases: list[Case] = []
    for spec in expand_problems(config):
        fig, gs = spec.figure, spec.goal_set
        for t in range(gs.targets):
            for start in config.starts:
                for solver in config.solvers:
                    for rep in range(config.experiment.repetitions):
                        cid = case_id(fig.label, gs.name, t, start, solver.label, rep)
                        cases.append(
                            Case(cid, len(cases), spec, t, target_seed(gs, t), start, solver, rep)
                        )
    return cases


def count_table(cases: list[Case]) -> list[tuple[str, str, str, int]]:
    """(figure, goal set, solver label, number of cases), in expansion order."""
    counts = Counter(
        (c.problem.figure.label, c.problem.goal_set.name, c.solver.label) for c in cases
    )
    return [(f, g, s, n) for (f, g, s), n in counts.items()]
