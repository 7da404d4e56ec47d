"""Many targets of one problem at once: :func:`solve_batch` (in memory) and :func:`write_batch`
(streamed to Parquet, resumable).

Both check everything before anything is solved — the targets' width, bad rows, q0, the solver
and its settings, the batch options — then solve the targets in blocks of ``block`` on
``workers`` processes (:mod:`.engine`), each block judged at once on recomputed FK
(:mod:`.judge`).  See :mod:`.plan` for the route a solver takes and its per-target budget and
:mod:`.starts` for where attempts start.
"""

from __future__ import annotations

import hashlib
import os
import platform
import resource
import time
from collections.abc import Callable

import casadi as ca
import numpy as np

import nlpik
from nlpik.batch import targets as tg
from nlpik.batch.engine import blocks_of, run_blocks, workers_for
from nlpik.batch.judge import goal_columns
from nlpik.batch.plan import plan
from nlpik.batch.result import BatchResult
from nlpik.batch.starts import STARTS
from nlpik.batch.store import PartStore
from nlpik.batch.worker import BlockSolver, Job
from nlpik.errors import BatchError

Progress = Callable[[int, int], None]
#: The batch options of :func:`solve_batch` that :func:`write_batch` takes as keywords.
OPTIONS = ("block", "workers", "starts", "library", "neighbours", "slots", "bad_rows", "index")
#: What must match for a batch to resume from the parts of an interrupted one.
MANIFEST = (
    "solver",
    "route",
    "figure",
    "goals",
    "targets",
    "settings",
    "attempts",
    "starts",
    "seed",
    "library",
    "neighbours",
    "tolerances",
)


def _positive(name: str, v, low: int = 1) -> int:
    if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
        raise BatchError(f"{name} must be an integer >= {low}; got {v!r}")
    return int(v)


def make_job(
    problem,
    targets,
    q0=None,
    solver: str = "auto",
    settings: dict | None = None,
    *,
    block: int = 4096,
    workers: int = 1,
    starts: str = "library",
    library: int | None = None,
    neighbours: int = 8,
    slots: int = 1024,
    bad_rows: str = "refuse",
    index=None,
    faults=None,
) -> tuple[Job, int, int]:
    """Check every input — the options as for :func:`solve_batch` — and return (the
    :class:`~nlpik.batch.worker.Job`, block, workers), nothing solved; ``faults`` are rows
    already found bad, by why (a target file's rows, say): marked with that reason."""
    block, workers = _positive("block", block), _positive("workers", workers)
    if starts not in STARTS:
        raise BatchError(f"starts must be one of {STARTS}; got {starts!r}")
    P = tg.parameters(problem, targets)
    if P.shape[0] == 0:
        raise BatchError("targets is empty; give at least one row")
    Q0 = tg.starts(problem, q0, P.shape[0])
    mask = tg.check_rows(problem, P, Q0, bad_rows)
    why = None
    if mask.any():
        why = np.full(P.shape[0], "", dtype=object)
        for reason, rows in tg.bad_rows(problem, P, Q0).items():
            why[rows] = reason
        for reason, rows in (faults or {}).items():
            why[rows] = reason
    if index is not None:
        index = np.asarray(index)
        if index.shape != (P.shape[0],) or index.dtype.kind not in "iu" or (index < 0).any():
            raise BatchError(
                f"index must hold one integer >= 0 per target ({P.shape[0]}); got "
                f"{index.dtype} of shape {index.shape}"
            )
        index = index.astype(np.int64)
    pl = plan(problem, solver, settings)
    job = Job(
        problem,
        P,
        Q0,
        mask,
        pl,
        starts,
        None if library is None else _positive("library", library),
        _positive("neighbours", neighbours, 0),
        _positive("slots", slots),
        why,
        index,
    )
    return job, block, workers


def _meta(job: Job, block: int, workers: int) -> dict:
    pl, pr = job.plan, job.problem
    return {
        "solver": pl.solver,
        "route": pl.route,
        "why": pl.why,
        "figure": pr.figure.name,
        "goals": goal_columns(pr),
        "targets": int(job.P.shape[0]),
        "settings": pl.fast_settings if pl.route == "compiled" else pl.settings,
        "attempts": None if pl.rules is None else pl.rules.attempts,
        "starts": job.starts,
        "seed": pl.seed,
        "library": job.library,
        "neighbours": job.neighbours,
        "block": block,
        "workers": workers,
        "slots": job.slots,
        "tolerances": dict(pr.tolerances),
        "nlpik": nlpik.__version__,
        "casadi": ca.__version__,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_start": list(os.getloadavg()),
    }


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(job, todo, block, workers, on_block, progress, total, done0=0) -> dict:
    """Solve the ranges ``todo``; the times: ``setup_time``, ``wall_time`` [s] and the CPU time
    of the run (``run_cpu``: this process and its workers, setup excluded), the compiled
    route's ``form`` (``"sx"``/``"mx"``: the compiled library; ``"vm"``: CasADi's VM) and the
    worker processes used (``workers_used``: fewer than ``workers`` for a small batch)."""
    t0 = time.perf_counter()
    solver = BlockSolver(job)
    setup = time.perf_counter() - t0
    done = [done0]

    def each(lo, hi, res):
        on_block(lo, hi, res)
        done[0] += hi - lo
        if progress is not None:
            progress(done[0], total)

    if progress is not None:
        progress(done0, total)
    c0, k0 = time.process_time(), _cpu_children()
    used = workers_for(sum(hi - lo for lo, hi in todo), workers)
    blocks = blocks_of(todo, block, used)
    used = min(used, len(blocks))  # as run_blocks does
    run_blocks(job, blocks, each, used, solver)
    cpu = time.process_time() - c0 + _cpu_children() - k0
    loop = getattr(solver, "loop", None)
    return {
        "setup_time": setup,
        "wall_time": time.perf_counter() - t0 - setup,
        "run_cpu": cpu,
        "form": None if loop is None else loop.form,
        "workers_used": used,
    }


def solve_batch(
    problem,
    targets,
    q0=None,
    solver: str = "auto",
    settings: dict | None = None,
    *,
    block: int = 4096,
    workers: int = 1,
    starts: str = "library",
    library: int | None = None,
    neighbours: int = 8,
    slots: int = 1024,
    bad_rows: str = "refuse",
    progress: Progress | None = None,
    index=None,
) -> BatchResult:
    """Solve ``problem`` for every row of ``targets`` at once; the result is columnar.

    Args:
        problem: built with goals of the targets' structure (:func:`~nlpik.problem.build_problem`).
        targets: an ``(N, p)`` array of parameter vectors (:meth:`~nlpik.problem.Problem.pack`)
            or a sequence of N goal lists (each packed once).
        q0: the first start of every target (one joint vector), of each (``(N, dof)``), or None:
            chosen by ``starts``.
        solver: the back end, as for :func:`~nlpik.solvers.solve` (default ``auto``).
        settings: its settings (see :mod:`nlpik.batch.plan` for what the compiled route takes
            from them).
        block: the most targets per block (the unit handed to a worker and, in
            :func:`write_batch`, of a results part; with several workers the last blocks are cut
            smaller); the answers do not depend on it.
        workers: the most processes (1: this one; a batch uses one per
            :data:`~nlpik.batch.engine.MIN_PER_WORKER` targets at most); the answers do not
            depend on it.
        starts: where attempts start: ``"library"``, ``"random"`` or ``"shared"``
            (:mod:`nlpik.batch.starts`).
        library: the library's size (``starts="library"``).
        neighbours: the library's configurations tried, nearest first, before random starts.
        slots: targets in flight per process in the compiled loop.
        bad_rows: ``"refuse"`` (raise, naming the rows) or ``"mark"`` (status ``refused``, the
            rest solved).
        progress: called with (targets done, targets) after each block.
        index: each row's target index (default 0 … N − 1), what its random restarts are drawn
            from and what the result's ``index`` holds: a subset of a larger set of targets
            solved with their own indices gets the answers the whole set gives them.

    Returns:
        A :class:`~nlpik.batch.BatchResult`, a row per target in the order given; ``result[i]``
        is row i's :class:`~nlpik.solvers.SolveResult`.
    """
    job, block, workers = make_job(
        problem,
        targets,
        q0,
        solver,
        settings,
        block=block,
        workers=workers,
        starts=starts,
        library=library,
        neighbours=neighbours,
        slots=slots,
        bad_rows=bad_rows,
        index=index,
    )
    n = job.P.shape[0]
    meta = _meta(job, block, workers)
    parts: list[tuple[int, BatchResult]] = []
    times = _run(
        job, [(0, n)], block, workers, lambda lo, hi, r: parts.append((lo, r)), progress, n
    )
    meta.update(times, load_end=list(os.getloadavg()))
    return BatchResult.concat([r for _, r in sorted(parts, key=lambda x: x[0])], meta)


def digest(*arrays) -> str:
    """A short hash of arrays' shapes and bytes (the manifest's record of targets and starts)."""
    h = hashlib.sha256()
    for a in arrays:
        if a is None:
            h.update(b"none")
            continue
        a = np.ascontiguousarray(a)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:20]


def write_batch(
    problem,
    targets,
    out,
    q0=None,
    solver: str = "auto",
    settings: dict | None = None,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    columns: dict | None = None,
    faults: dict | None = None,
    **options,
) -> dict:
    """:func:`solve_batch` streamed to the Parquet file ``out``, block by block
    (:mod:`nlpik.batch.store`); ``resume`` goes on with an interrupted batch of the same targets
    and settings.  ``columns`` (name: ``(N,)`` array) are written beside each target's row (a
    target file's own columns); ``faults`` are rows known bad, by why (marked with that reason);
    ``options`` are :func:`solve_batch`'s (``block``, ``workers``, ``starts``, ...).

    Returns:
        The summary: ``targets``, ``success_rate`` and ``statuses`` of the whole file, what was
        solved now (``solved_now``, ``wall_time``, ``setup_time``, ``run_cpu``), ``resumed`` and
        ``out``.
    """
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise BatchError(f"write_batch: unknown option(s) {unknown}; valid: {sorted(OPTIONS)}")
    job, block, workers = make_job(problem, targets, q0, solver, settings, faults=faults, **options)
    n = job.P.shape[0]
    extra = {k: np.asarray(v) for k, v in (columns or {}).items()}
    for k, v in extra.items():
        if v.shape != (n,):
            raise BatchError(f"columns[{k!r}] must have one entry per target ({n}); got {v.shape}")
    meta = _meta(job, block, workers)
    manifest = {k: meta[k] for k in MANIFEST}
    manifest.update(
        targets_digest=digest(job.P),
        q0_digest=digest(job.Q0),
        index_digest=digest(job.index),
        bad_rows=options.get("bad_rows", "refuse"),
        dof=problem.dof,
    )
    store = PartStore(out, manifest, resume)
    todo = store.todo(n)
    done0 = n - sum(hi - lo for lo, hi in todo)

    def each(lo, hi, res):
        store.write(lo, hi, res, {k: v[lo:hi] for k, v in extra.items()})

    times = {"setup_time": 0.0, "wall_time": 0.0, "run_cpu": 0.0, "form": None, "workers_used": 0}
    if todo:
        times = _run(job, todo, block, workers, each, progress, n, done0)
    meta.update(times, load_end=list(os.getloadavg()), resumed_targets=done0)
    store.finalize(meta)
    return {
        "out": str(out),
        "targets": n,
        **store.summary(),
        "solved_now": n - done0,
        "resumed": done0,
        **times,
    }
