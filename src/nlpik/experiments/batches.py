"""Goal sets that run as batches: a case group's targets in one :func:`~nlpik.batch.solve_batch`.

A ``[[goal_sets]]`` entry with ``batch = true`` (or ``batch = {block = 4096, starts = "random"}``)
has its cases grouped by figure × goal set × start × solver setting × repetition; each group is
solved by one batch (its targets packed once, the start of every case as q0, the run's
``workers``), and each target gets the results row its case would (``docs/results-schema.md``),
from the batch's columns.  On the compiled route the batch takes no wall-clock limit (its answers
do not depend on the load: :mod:`nlpik.batch.plan`), so the experiment's ``time_limit`` is dropped
from those settings and each target's budget is ``max_restarts`` attempts; the row's ``message``
says so.  A group whose batch cannot run marks every case of it ``error``, never the run.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Callable
from itertools import groupby

import numpy as np

from nlpik.experiments.cases import Case
from nlpik.experiments.worker import base_row, build, failed_row, start_q, target_goals
from nlpik.measures import GOAL_MEASURES, VIOLATIONS

#: What ``batch = true`` means.
DEFAULTS = {"block": 4096, "starts": "random"}


def split(cases: list[Case]) -> tuple[list[list[Case]], list[Case]]:
    """(groups of cases that run as batches, the other cases)."""
    batched = [c for c in cases if c.problem.goal_set.batch]
    rest = [c for c in cases if not c.problem.goal_set.batch]

    def key(c: Case):
        return (*c.key, c.start.token, c.solver.label, c.repetition)

    groups = [list(g) for _, g in groupby(sorted(batched, key=key), key=key)]
    return [sorted(g, key=lambda c: c.target) for g in groups], rest


def run_groups(groups: list[list[Case]], workers: int, add: Callable[[dict], None]) -> None:
    """Solve each group as one batch; ``add(row)`` gets every case's row."""
    if not groups:
        return
    # imported here: the batch engine (scipy.spatial's k-d trees among it) costs 0.4 s to import,
    # which every `nlpik run` paid before its first case though few configs have batch goal sets
    from nlpik.batch import solve_batch
    from nlpik.batch.plan import plan

    built: dict = {}
    for cases in groups:
        spec = cases[0].problem
        t0 = time.perf_counter()
        try:
            if spec.key not in built:
                built[spec.key] = build(spec)
            b = built[spec.key]
            P = np.array([b.problem.pack(*target_goals(spec, b.figure, c.target)) for c in cases])
            q0 = start_q(cases[0], b.figure)
            solver = cases[0].solver
            settings = dict(solver.settings)
            pl = plan(
                b.problem, solver.name, {k: v for k, v in settings.items() if k != "time_limit"}
            )
            note = ""
            if pl.route == "compiled" and "time_limit" in settings:
                settings.pop("time_limit")
                note = "; batch: no time_limit (budget: max_restarts attempts)"
            opts = {**DEFAULTS, **spec.goal_set.batch}
            res = solve_batch(
                b.problem,
                P,
                q0=q0,
                solver=solver.name,
                settings=settings,
                workers=max(1, workers),
                block=int(opts["block"]),
                starts=str(opts["starts"]),
                index=np.array([c.target for c in cases], dtype=np.int64),
            )
        except Exception as exc:  # noqa: BLE001 - the group's cases report it, the run goes on
            msg = f"batch failed: {type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
            for c in cases:
                add(failed_row(c, "batch", "error", msg, time.perf_counter() - t0))
            continue
        setup = float(res.meta.get("setup_time", math.nan))
        for i, c in enumerate(cases):
            add(_row(c, res, i, q0, setup if i == 0 else 0.0, b, note))
        b.build_reported = True


def _row(case: Case, res, i: int, q0: np.ndarray, setup: float, built, note: str) -> dict:
    one = res[i]
    q = one.q
    row = base_row(case, "batch")
    row.update(
        {
            "status": one.status.value,
            "success": bool(one.success),
            "raw_status": one.raw_status,
            "message": one.message + note,
            "iterations": one.iterations,
            "n_f": one.n_f,
            "n_grad": one.n_grad,
            "setup_time": setup,
            "solve_time": one.solve_time,
            "build_time": 0.0 if built.build_reported or i else float(built.build_time),
            "eval_time": math.nan,
            "eval_stats": json.dumps({}),
            "objective": one.objective,
            **{m.column: one.max_error(m.name) for m in GOAL_MEASURES},
            **{v.column: float(one.violations.get(v.name, math.nan)) for v in VIOLATIONS},
            "joint_jump": float(np.max(np.abs(q - q0))) if np.all(np.isfinite(q)) else math.nan,
            "q": [float(x) for x in q],
        }
    )
    return row
