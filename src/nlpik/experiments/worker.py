"""Running one case: build its problem once per worker (thread), generate its target, solve, and
turn the outcome into a results row and history rows (``docs/results-schema.md``).

:func:`run_case` never raises: a problem that cannot be built, a target that cannot be generated
or a back end that fails all come back as a row with status ``error`` and the message.
Problems are cached per thread (a Dask worker with several threads must not share a problem's
preallocated CasADi buffers between threads).
"""

from __future__ import annotations

import itertools
import json
import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from nlpik.experiments.cases import Case, ProblemSpec
from nlpik.experiments.columns import empty_row
from nlpik.measures import GOAL_MEASURES, VIOLATIONS

_LOCAL = threading.local()


@dataclass
class Outcome:
    """One finished case: its results row and the measured columns of its history rows
    (:func:`history_columns`; None when nothing was recorded)."""

    row: dict
    history: dict[str, np.ndarray] | None = None


@dataclass
class BuiltProblem:
    """A problem built in this worker, with the targets generated so far."""

    figure: object
    problem: object
    build_time: float
    build_reported: bool = False
    targets: dict = field(default_factory=dict)  # target index -> p


def _cache() -> dict:
    if not hasattr(_LOCAL, "problems"):
        _LOCAL.problems = {}
    return _LOCAL.problems


def clear_cache() -> None:
    """Forget this thread's built problems."""
    _cache().clear()


# ---- building --------------------------------------------------------------------------------
def target_goals(spec: ProblemSpec, figure, target: int) -> tuple[list, list]:
    """(soft goals, hard goals) of target ``target`` (regenerated from its seed, or read from the
    file)."""
    from nlpik.experiments.cases import target_seed
    from nlpik.goals import goal_from_dict, random_reachable_goals, unreachable_goals

    gs = spec.goal_set
    if gs.generator == "file":
        pairs = [
            goal_from_dict(d, where=f"{gs.file}: target[{target}].goal[{i}]")
            for i, d in enumerate(gs.file_targets[target])
        ]
        goals, flags = [g for g, _ in pairs], [h for _, h in pairs]
    else:
        seed = target_seed(gs, target)
        template = [dict(d) for d in gs.template]
        if gs.generator == "reachable":
            goals, _ = random_reachable_goals(figure, template, seed)
        else:
            goals = unreachable_goals(figure, template, seed, mode=gs.generator, factor=gs.factor)
        flags = [False] * len(goals)
    hard = set(gs.hard) | {i for i, h in enumerate(flags) if h}
    return [g for i, g in enumerate(goals) if i not in hard], [
        g for i, g in enumerate(goals) if i in hard
    ]


def _linear(spec: ProblemSpec, figure):
    from nlpik.problem import LinearConstraints

    gs = spec.goal_set
    rows = [dict(r) for r in gs.linear]
    for group in gs.equal:
        rows += [
            {"coeffs": {a: 1.0, b: -1.0}, "eq": 0.0, "name": f"{a} = {b}"}
            for a, b in itertools.pairwise(group)
        ]
    return LinearConstraints.from_rows(figure, rows) if rows else None


def build(spec: ProblemSpec) -> BuiltProblem:
    """Load the figure and build the problem with the goals of target 0 (timed: ``build_time``)."""
    from nlpik.figure.io import load_figure
    from nlpik.problem import build_problem

    figure = load_figure(spec.figure.source, **spec.figure.params)
    soft, hard = target_goals(spec, figure, 0)
    t0 = time.perf_counter()
    problem = build_problem(
        figure,
        soft,
        constraints=hard,
        linear=_linear(spec, figure),
        tolerances=spec.tolerances or None,
        hard_tolerance=spec.goal_set.hard_tolerance,
    )
    return BuiltProblem(figure, problem, time.perf_counter() - t0)


def problem_for(spec: ProblemSpec) -> BuiltProblem:
    """This thread's built problem for ``spec`` (built on first use, keyed by its labels and
    :attr:`~nlpik.experiments.cases.ProblemSpec.digest`; a build error is cached and re-raised)."""
    cache = _cache()
    key = (spec.key, spec.digest)
    if key not in cache:
        try:
            cache[key] = build(spec)
        except Exception as exc:  # noqa: BLE001 - every case of this problem reports it
            cache[key] = exc
    built = cache[key]
    if isinstance(built, Exception):
        raise built
    return built


# ---- rows ------------------------------------------------------------------------------------
def base_row(case: Case, worker: str) -> dict:
    """A results row with the case's keys and every measured column empty (NaN/0), status error."""
    keys = {**case.keys(), "dof": case.problem.figure.dof, "n_goals": case.problem.goal_set.n_goals}
    return empty_row(keys) | {"worker": worker}


def failed_row(
    case: Case, worker: str, status: str, message: str, solve_time: float = math.nan
) -> dict:
    """The row of a case that produced no result (error, timeout, crashed worker)."""
    return base_row(case, worker) | {
        "status": status,
        "raw_status": status,
        "message": message,
        "solve_time": solve_time,
    }


def start_q(case: Case, figure) -> np.ndarray:
    """The start configuration of ``case``."""
    s = case.start
    if s.kind == "rest":
        return figure.rest.copy()
    if s.kind == "random":
        return figure.random_q(s.seed)
    return np.asarray(s.q[case.problem.figure.label], dtype=float)


def run_case(
    case: Case, worker: str = "serial", on_start: Callable[[], None] | None = None
) -> Outcome:
    """Solve ``case`` and return its rows; ``on_start()`` is called once the problem is built."""
    from nlpik.solvers import solve

    t_case = time.perf_counter()
    try:
        built = problem_for(case.problem)
        if case.target not in built.targets:
            soft, hard = target_goals(case.problem, built.figure, case.target)
            built.targets[case.target] = built.problem.pack(soft, hard)
        p = built.targets[case.target]
        q0 = start_q(case, built.figure)
    except Exception as exc:  # noqa: BLE001
        return Outcome(
            failed_row(
                case, worker, "error", f"cannot set up the problem: {type(exc).__name__}: {exc}"
            )
        )
    if on_start is not None:
        on_start()
    try:
        res = solve(built.problem, case.solver.name, dict(case.solver.settings), q0=q0, p=p)
    except Exception as exc:  # noqa: BLE001 - solve() itself refused (bad settings, ...)
        msg = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
        return Outcome(failed_row(case, worker, "error", msg, time.perf_counter() - t_case))
    row = base_row(case, worker)
    q = np.asarray(res.q, dtype=float)
    row.update(
        {
            "status": res.status.value,
            "success": bool(res.success),
            "raw_status": str(res.raw_status),
            "message": str(res.message or ""),
            "iterations": int(res.iterations),
            "n_f": int(res.n_f),
            "n_grad": int(res.n_grad),
            "setup_time": float(res.setup_time),
            "solve_time": float(res.solve_time),
            "build_time": 0.0 if built.build_reported else float(built.build_time),
            "eval_time": float(res.eval_time),
            "eval_stats": json.dumps(res.eval_stats, sort_keys=True),
            "objective": float(res.objective),
            **{m.column: res.max_error(m.name) for m in GOAL_MEASURES},
            **{v.column: float(res.violations.get(v.name, math.nan)) for v in VIOLATIONS},
            "joint_jump": float(np.max(np.abs(q - q0)))
            if q.size and np.all(np.isfinite(q))
            else math.nan,
            "q": [float(x) for x in q],
        }
    )
    built.build_reported = True
    return Outcome(row, history_columns(res.history))


def history_columns(history) -> dict[str, np.ndarray] | None:
    """The measured columns of one row per recorded iteration (``docs/results-schema.md``), as
    arrays; the store repeats the case keys beside them from the results row.  Arrays pickle in a
    few microseconds where one dict per row costs the process that stores every case far more.
    None when nothing was recorded."""
    n = len(history)
    if not n:
        return None
    nan = np.full(n, math.nan)
    return {
        "iteration": np.asarray(history.iteration, dtype=np.int64),
        "elapsed": np.asarray(history.elapsed, dtype=float),
        "objective": np.asarray(history.objective, dtype=float),
        "violation": np.asarray(history.violation, dtype=float),
        **{
            m.column: np.asarray(history.errors.get(m.name, nan), dtype=float)
            for m in GOAL_MEASURES
        },
    }
