"""Run an experiment: expand its cases, skip those already finished (``resume``), run the rest on
an executor, store rows in chunks as they come, and finish with sorted tables, run.json and a
summary.  See ``docs/results-schema.md`` for the run directory.  A run holds its output folder
for its whole length (:mod:`~nlpik.experiments.run_lock`): a second run into it is refused.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments import batches, metadata
from nlpik.experiments.cases import Case, count_table, expand
from nlpik.experiments.executors import make_executor
from nlpik.experiments.process_pool import Budget
from nlpik.experiments.progress import Progress
from nlpik.experiments.refusals import find_refusals
from nlpik.experiments.run_dir import RunError, open_run_dir
from nlpik.experiments.run_lock import RunLock
from nlpik.experiments.specs import Config
from nlpik.experiments.store import write_json
from nlpik.experiments.worker import failed_row

__all__ = ["RunError", "RunOutcome", "plan_table", "run_experiment"]


@dataclass
class RunOutcome:
    """What :func:`run_experiment` did; :attr:`results` reads the final table when asked (a
    million-case run's would not fit in memory beside the run: read columns of
    ``out/results.parquet`` instead)."""

    out: Path
    n_cases: int
    n_done: int  # finished cases in the directory, this session's included
    n_run: int  # cases run in this session
    wall_time: float  # [s] this session, executor start-up included
    first_result: (
        float  # [s] from the start of this session to its first finished case (NaN if none)
    )

    @cached_property
    def results(self) -> pd.DataFrame:
        """The whole of ``results.parquet``, sorted by case index."""
        return pd.read_parquet(self.out / "results.parquet")


def plan_table(cases: list[Case], refused=()):
    """A rich Table: cases by figure / goal set / solver, with the total; pairs in ``refused``
    ((figure, goal set, solver label) tuples) are marked."""
    from rich.markup import escape
    from rich.table import Table

    refused = set(refused)
    table = Table(title=f"{len(cases)} cases")
    for col in ("figure", "goal set", "solver", "cases", *(["note"] if refused else [])):
        table.add_column(col, justify="right" if col == "cases" else "left")
    for fig, gs, solver, n in count_table(cases):
        note = (
            ["[yellow]refused (not run)" if (fig, gs, solver) in refused else ""] if refused else []
        )
        table.add_row(escape(fig), escape(gs), escape(solver), str(n), *note)
    table.add_row("[bold]total", "", "", f"[bold]{len(cases)}")
    return table


def _meta(
    config: Config, old: dict, executor: str, workers: int, n_cases: int, n_done: int
) -> dict:
    commit, dirty = metadata.git_commit()
    meta = {
        "name": config.experiment.name,
        "command": metadata.command_line(),  # what to type to run it again (with the config below)
        "argv": list(sys.argv),
        "cwd": os.getcwd(),
        "config_path": str(Path(config.path).resolve()),
        "config_given": config.text,
        "config_resolved": config.resolved(),
        "overrides": list(config.overrides),
        "executor": executor,
        "workers": workers,
        "versions": metadata.versions(),
        "machine": metadata.machine(),
        "git_commit": commit,
        "git_dirty": dirty,
        "started": old.get("started") or metadata.now(),
        "resumed": list(old.get("resumed", [])) + ([metadata.now()] if old else []),
        "finished": None,
        "n_cases": n_cases,
        "n_done": n_done,
    }
    return meta


def run_experiment(
    config: Config,
    out: str | Path | None = None,
    executor: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool = True,
    dask_processes: bool = True,
) -> RunOutcome:
    """Run ``config`` into ``out`` (default ``runs/<name>``); see the module docstring."""
    out = Path(out or Path("runs") / config.experiment.name)
    with RunLock(out):  # one run at a time in out, held until its tables are written
        return _run(config, out, executor, workers, scheduler, resume, progress, dask_processes)


def _run(config, out, executor, workers, scheduler, resume, progress, dask_processes):
    exp = config.experiment
    cases = expand(config)
    refused = {(r.figure, r.goal_set, r.solver_label): r.reason for r in find_refusals(config)}
    old, store = open_run_dir(out, config, cases, resume)
    done = np.zeros(len(cases), bool)
    done[store.finished_indices()] = True
    finished = int(done.sum())
    todo = [c for c in cases if not done[c.index]]
    del done
    if refused:
        pairs = "; ".join(f"{s} on {f}/{g}" for f, g, s in refused)
        print(
            f"nlpik run: note: {len(refused)} (solver, goal set) pair(s) refused: the back end "
            "does not take the problem, so their cases are recorded as 'refused' and not run: "
            f"{pairs}",
            file=sys.stderr,
        )
    name = executor or exp.executor
    n_workers = workers if workers is not None else exp.workers
    budget = Budget(exp.time_limit, exp.timeout_factor, exp.timeout_margin, exp.build_timeout)
    ex = make_executor(name, n_workers, scheduler, budget, dask_processes=dask_processes)
    meta = _meta(
        config,
        old,
        name,
        1 if name == "serial" else (ex.workers or os.cpu_count()),
        len(cases),
        finished,
    )
    write_json(out / "run.json", meta)
    bar = Progress(len(cases), len(cases) - len(todo), show=progress)
    t0 = time.perf_counter()
    n_run = 0
    first = float("nan")
    try:
        for c in [c for c in todo if (*c.key, c.solver.label) in refused]:
            store.add(failed_row(c, "runner", "refused", refused[(*c.key, c.solver.label)]))
            bar.advance("refused")  # recorded, not run: not counted in n_run
        todo = [c for c in todo if (*c.key, c.solver.label) not in refused]
        groups, todo = batches.split(todo)  # goal sets with batch = true: one batch per group

        def add(row):
            store.add(row)
            bar.advance(row["status"])

        batch_workers = 1 if name == "serial" else (n_workers or os.cpu_count() or 1)
        batches.run_groups(groups, batch_workers, add)
        n_run += sum(len(g) for g in groups)
        gen = ex.run(todo) if todo else iter(())
        try:
            for outcome in gen:
                if outcome is None:
                    bar.tick()
                    continue
                store.add(outcome.row, outcome.history)
                if not n_run:
                    first = time.perf_counter() - t0
                n_run += 1
                bar.advance(outcome.row["status"])
        finally:
            if hasattr(gen, "close"):
                gen.close()
            store.flush()
            bar.close()
    except BaseException:
        meta["n_done"] = finished + n_run
        meta["workers"] = ex.workers if name != "serial" else 1
        write_json(out / "run.json", meta)
        raise
    wall = time.perf_counter() - t0
    n_done, _ = store.finalize()
    meta.update(
        {
            "finished": metadata.now(),
            "n_done": n_done,
            "workers": ex.workers if name != "serial" else 1,
            "wall_time": wall,
            # [MiB] this process's peak resident memory (workers are other processes)
            "driver_max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        }
    )
    if hasattr(ex, "stats"):  # per-case wall/CPU time in the workers (a loaded machine shows)
        meta["executor_stats"] = ex.stats()
    write_json(out / "run.json", meta)
    return RunOutcome(out, len(cases), n_done, n_run, wall, first)
