"""Direct manipulation: the state behind ``nlpik drag``, without any window.

A :class:`DragSession` holds a figure, its goals (each soft or hard), the current pose and a back
end.  Moving a goal's handle (:meth:`DragSession.move_handle`) sets that goal's new target and
re-solves IK warm-started from the current pose within a small time budget; the pose follows
whatever the back end returns (an interactive tool shows its best effort, met or not).  The
viewer (:mod:`nlpik.viz.viewer`) only forwards handle positions and keys here and redraws the
resulting state; it runs no solver code of its own.

Problems are built once per hard/soft pattern (a goal switched hard needs a new NLP) and
re-targeted per move with :meth:`~nlpik.problem.Problem.pack`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from nlpik.errors import GoalError, SolverError, choices
from nlpik.figure.figure import Figure
from nlpik.goals.base import Goal
from nlpik.goals.marker import format_errors
from nlpik.problem import Problem, build_problem
from nlpik.solvers import get_solver, resolve_settings, solve
from nlpik.solvers.base import check_takes
from nlpik.solvers.result import SolveResult
from nlpik.viz.backend import VizError
from nlpik.viz.goals import goal_pairs, handle_point, is_met, with_handle

#: Back ends ``nlpik drag`` cycles through, fastest warm-started first (see
#: reports/direct_manipulation: auto 0.043 ms a step on the humanoid circle, dls 0.43 ms); those
#: unavailable or not taking the problem are skipped.
DRAG_SOLVERS = (
    "auto", "dls", "sqp-gauss-newton", "ipopt", "zhao-badler", "nlopt-lbfgs", "nlopt-slsqp",
)  # fmt: skip
POSE_SUFFIXES = (".toml", ".json")


class DragSession:
    """Goals a user moves, and the pose that follows them.

    Args:
        figure: the figure.
        goals: goals or (goal, hard) pairs.
        solver: the back end to start with.
        budget: time limit of one re-solve [s].
        q0: the start pose (default: rest); :meth:`reset` returns to it.
        settings: further settings of the back end (``time_limit`` is the budget).
        solvers: the back ends :meth:`next_solver` cycles through.
        tolerances: success tolerances per error measure (met / missed).
    """

    def __init__(
        self,
        figure: Figure,
        goals,
        solver: str = "auto",
        budget: float = 0.02,
        q0=None,
        settings: dict | None = None,
        solvers=DRAG_SOLVERS,
        tolerances: dict | None = None,
    ) -> None:
        self.figure = figure
        self.initial = goal_pairs(goals)
        if not self.initial:
            raise GoalError(
                "nlpik drag needs at least one goal, e.g. --goal position:right_hand:0.3,-0.3,1.2"
            )
        if not (isinstance(budget, (int, float)) and budget > 0):
            raise VizError(f"budget must be a positive number of seconds; got {budget!r}")
        get_solver(solver)  # unknown name: the error lists the valid ones
        self.pairs = list(self.initial)
        self.q0 = figure.rest.copy() if q0 is None else figure.check_q(q0, "q0").copy()
        self.q = self.q0.copy()
        self.solver, self.budget = solver, float(budget)
        self.settings = dict(settings or {})
        self.solvers = tuple(dict.fromkeys((solver, *solvers)))
        self.tolerances = tolerances
        self._problems: dict[tuple[bool, ...], Problem] = {}
        self.last: SolveResult | None = None
        self.wall_time = float("nan")  # [s] of the last re-solve, packing included
        self.message = ""
        self.takes(solver, strict=True)

    # ---- problem -----------------------------------------------------------------------------
    def problem(self) -> Problem:
        """The NLP for the current hard/soft pattern (built on first use)."""
        key = tuple(h for _, h in self.pairs)
        if key not in self._problems:
            soft = [g for g, h in self.pairs if not h]
            hard = [g for g, h in self.pairs if h]
            self._problems[key] = build_problem(
                self.figure, soft, constraints=hard, tolerances=self.tolerances
            )
        return self._problems[key]

    def _settings(self, name: str) -> dict:
        cls = get_solver(name)
        own = {k: v for k, v in self.settings.items() if k in {**resolve_settings(cls, None)}}
        return {**own, "time_limit": self.budget, "history": False}

    def takes(self, name: str, strict: bool = False) -> bool:
        """Whether back end ``name`` is available and takes the current problem."""
        cls = get_solver(name)
        ok, why = cls.available()
        try:
            if not ok:
                raise SolverError(f"solver {name!r} is not available here: {why}")
            check_takes(cls(), self.problem(), resolve_settings(cls, self._settings(name)))
        except SolverError:
            if strict:
                raise
            return False
        return True

    # ---- what the viewer calls ---------------------------------------------------------------
    def handles(self) -> list[tuple[int, np.ndarray]]:
        """(goal index, handle point [m]) for every goal that has a point to drag."""
        return [(i, h) for i, (g, _) in enumerate(self.pairs) if (h := handle_point(g)) is not None]

    def set_goal(self, index: int, goal: Goal) -> None:
        """Replace goal ``index`` (same kind and structure) without re-solving."""
        old, hard = self.pairs[self._index(index)]
        if goal.structure() != old.structure():
            raise GoalError(f"goal {index}: {goal.name} does not match {old.name}")
        self.pairs[index] = (goal, hard)

    def move_handle(self, index: int, point) -> SolveResult:
        """Goal ``index``'s handle is now at ``point`` [m]: set its target and re-solve."""
        goal, _ = self.pairs[self._index(index)]
        self.set_goal(index, with_handle(goal, point))
        return self.resolve()

    def resolve(self) -> SolveResult:
        """Re-solve from the current pose within the budget; the pose takes the returned joints."""
        t0 = time.perf_counter()
        problem = self.problem()
        p = problem.pack([g for g, h in self.pairs if not h], [g for g, h in self.pairs if h])
        result = solve(problem, self.solver, self._settings(self.solver), q0=self.q, p=p)
        if np.all(np.isfinite(result.q)):
            self.q = result.q.copy()
        self.last = result
        self.wall_time = time.perf_counter() - t0
        return result

    def toggle_hard(self, index: int) -> bool:
        """Switch goal ``index`` between soft and hard; returns whether it is now hard.

        A back end that does not take the new problem is replaced by the first in
        :attr:`solvers` that does.
        """
        goal, hard = self.pairs[self._index(index)]
        self.pairs[index] = (goal, not hard)
        self.message = f"{goal.name} is now {'hard' if not hard else 'soft'}"
        if not self.takes(self.solver):
            for name in self.solvers:
                if self.takes(name):
                    self.message += f"; {self.solver} does not take it, switched to {name}"
                    self.solver = name
                    break
            else:
                self.pairs[index] = (goal, hard)
                self.message = (
                    f"no back end of {choices(self.solvers)} takes {goal.name} as a hard goal"
                )
        return self.pairs[index][1]

    def next_solver(self) -> str:
        """Switch to the next back end in :attr:`solvers` that takes the problem; return it."""
        names = list(self.solvers)
        start = names.index(self.solver) if self.solver in names else -1
        for k in range(1, len(names) + 1):
            name = names[(start + k) % len(names)]
            if self.takes(name):
                self.solver = name
                break
        self.message = f"back end: {self.solver}"
        return self.solver

    def reset(self) -> None:
        """Back to the start pose and the goals as given."""
        self.q = self.q0.copy()
        self.pairs = list(self.initial)
        self.last = None
        self.message = "reset"

    def save_pose(self, path: str | Path) -> Path:
        """Write the current pose as TOML or JSON (by suffix); returns the path.

        Keys ``figure``, ``dof_names``, ``q``: what ``nlpik fk FIGURE --q-file PATH`` reads.
        """
        path = Path(path)
        if path.suffix.lower() not in POSE_SUFFIXES:
            raise VizError(
                f"{path}: a pose is saved as .toml or .json; got {path.suffix or 'no suffix'!r}"
            )
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "figure": self.figure.name,
            "dof_names": list(self.figure.dof_names),
            "q": self.q.tolist(),
        }
        if path.suffix.lower() == ".json":
            path.write_text(json.dumps(doc, indent=2) + "\n")
        else:
            path.write_text(
                f"figure = {json.dumps(doc['figure'])}\n"
                f"dof_names = {json.dumps(doc['dof_names'])}\n"
                f"q = [{', '.join(repr(float(x)) for x in self.q)}]\n"
            )
        self.message = f"saved {path}"
        return path

    def status_text(self) -> str:
        """Back end, solve time and each goal's errors (met or not), for the window's corner."""
        lines = [f"back end {self.solver}, budget {self.budget * 1e3:.0f} ms"]
        if self.last is not None:
            lines[0] += (
                f"; last solve {self.last.solve_time * 1e3:.1f} ms, {self.last.status.value}"
            )
        problem = self.problem()
        errors = problem.goal_errors(
            self.q,
            problem.pack([g for g, h in self.pairs if not h], [g for g, h in self.pairs if h]),
        )
        order = [i for i, (_, h) in enumerate(self.pairs) if not h] + [
            i for i, (_, h) in enumerate(self.pairs) if h
        ]
        by_index = dict(zip(order, errors, strict=True))
        for i, (g, h) in enumerate(self.pairs):
            e = by_index[i]
            mark = "ok " if is_met(e, problem.tolerances) else "-- "
            lines.append(
                f"{i + 1} {mark}{'hard ' if h else ''}{g.name}: {format_errors(e) or 'posture'}"
            )
        if self.message:
            lines.append(self.message)
        return "\n".join(lines)

    def _index(self, index: int) -> int:
        if not (isinstance(index, (int, np.integer)) and 0 <= index < len(self.pairs)):
            raise GoalError(f"goal index {index!r} out of range; valid 0..{len(self.pairs) - 1}")
        return int(index)
