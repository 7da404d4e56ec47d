"""Run an experiment: expand its cases, skip those already finished (``resume``), run the rest on
an executor, store rows in chunks as they come, and finish with sorted tables, run.json and a
summary.  See ``docs/results-schema.md`` for the run directory.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from nlpik.errors import NlpikError
from nlpik.experiments import batches, metadata
from nlpik.experiments.cases import Case, count_table, expand
from nlpik.experiments.executors import make_executor
from nlpik.experiments.process_pool import Budget
from nlpik.experiments.progress import Progress
from nlpik.experiments.refusals import find_refusals
from nlpik.experiments.specs import Config
from nlpik.experiments.store import ResultStore, write_json
from nlpik.experiments.worker import failed_row


class RunError(NlpikError, RuntimeError):
    """A run cannot start or continue: an output directory that holds another run, a changed
    config."""


@dataclass
class RunOutcome:
    """What :func:`run_experiment` did."""

    out: Path
    n_cases: int
    n_done: int  # finished cases in the directory, this session's included
    n_run: int  # cases run in this session
    wall_time: float  # [s] this session, executor start-up included
    first_result: (
        float  # [s] from the start of this session to its first finished case (NaN if none)
    )
    results: pd.DataFrame | None  # the final table (None for a dry run)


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


def _n_parts_rows(out: Path) -> int:
    try:
        return len(ResultStore(out).finished_ids())
    except OSError:
        return 0


def _case_list(cases: list[Case]) -> list[dict]:
    return [c.keys() for c in cases]


def _open_out(
    out: Path, config: Config, cases: list[Case], resume: bool
) -> tuple[dict, ResultStore]:
    """Check ``out`` against ``resume``; write cases.json and a first run.json; return
    (meta, store)."""
    run_json, cases_json = out / "run.json", out / "cases.json"
    exists = (
        cases_json.exists()
        or (out / "parts").is_dir()
        and any((out / "parts").glob("results-*.parquet"))
    )
    listed = _case_list(cases)
    meta = {}
    if exists and not resume and _n_parts_rows(out) == 0 and not (out / "results.parquet").exists():
        exists = False  # a run that never finished a case: nothing to keep, start it afresh
    if exists and not resume:
        prev = json.loads(run_json.read_text()) if run_json.exists() else {}
        if not prev.get("finished"):
            raise RunError(
                f"{out} holds an unfinished run ({_n_parts_rows(out)} cases done); continue it "
                "with --resume, or choose another --out"
            )
        # A finished run is kept, moved aside, and a fresh one starts (``make quickstart`` twice
        # works).
        aside = out.with_name(f"{out.name}.{prev['finished'].replace(':', '-')}")
        out.rename(aside)
        print(f"nlpik run: note: {out} held a finished run; moved it to {aside}", file=sys.stderr)
        exists = False
    if exists:
        if cases_json.exists():
            old = json.loads(cases_json.read_text())
            if old != listed:
                before, now = {c["case_id"]: c for c in old}, {c["case_id"]: c for c in listed}
                changed = sum(1 for k in now.keys() & before.keys() if now[k] != before[k])
                raise RunError(
                    f"{out}: the config does not match the run being resumed "
                    f"({len(now.keys() - before.keys())} cases added, "
                    f"{len(before.keys() - now.keys())} removed, {changed} changed in settings or "
                    "seeds); resume with the same config, or choose another --out"
                )
        if run_json.exists():
            meta = json.loads(run_json.read_text())
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out, config.experiment.chunk_size, config.experiment.chunk_seconds)
    store.remove_orphans()
    _write_cases(cases_json, listed)
    return meta, store


def _write_cases(path: Path, listed: list[dict]) -> None:
    from nlpik.experiments.store import atomic_write

    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(listed, indent=1) + "\n"))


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
    exp = config.experiment
    out = Path(out or Path("runs") / exp.name)
    cases = expand(config)
    refused = {(r.figure, r.goal_set, r.solver_label): r.reason for r in find_refusals(config)}
    old, store = _open_out(out, config, cases, resume)
    finished = store.finished_ids()
    todo = [c for c in cases if c.case_id not in finished]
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
        len(finished),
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
        meta["n_done"] = len(finished) + n_run
        meta["workers"] = ex.workers if name != "serial" else 1
        write_json(out / "run.json", meta)
        raise
    wall = time.perf_counter() - t0
    results, _ = store.finalize()
    meta.update(
        {
            "finished": metadata.now(),
            "n_done": results.num_rows,
            "workers": ex.workers if name != "serial" else 1,
            "wall_time": wall,
        }
    )
    if hasattr(ex, "stats"):  # per-case wall/CPU time in the workers (a loaded machine shows)
        meta["executor_stats"] = ex.stats()
    write_json(out / "run.json", meta)
    return RunOutcome(out, len(cases), results.num_rows, n_run, wall, first, results.to_pandas())
