"""Executors: run a list of cases and yield each case's Outcome as it finishes.

They yield ``None`` now and then while waiting, so the caller can refresh its progress display.

- ``serial``: in this process, one case after another.  A back end that ignores its time limit
  cannot be interrupted here, and one that crashes the interpreter ends the run (``--resume``
  then picks it up); use ``process`` for untrusted back ends.
- ``process``: :class:`~nlpik.experiments.process_pool.ProcessExecutor`, a local pool with a
  watchdog (hangs → ``timeout``, crashed workers → ``error``).
- ``dask``: :class:`~nlpik.experiments.dask_executor.DaskExecutor`, batches of cases on a
  ``distributed`` cluster (a scheduler address, or a LocalCluster of ``workers`` single-threaded
  workers on loopback) with a watchdog of its own (hangs → ``timeout`` and the worker restarted,
  crashed workers → ``error``).

Each reports the wall and CPU time of every case in its worker (``stats()``, written to
``run.json`` as ``executor_stats``).
"""

from __future__ import annotations

from collections.abc import Iterator

from nlpik.errors import choices
from nlpik.experiments.case_timing import CaseTimes, timed_run_case
from nlpik.experiments.cases import Case
from nlpik.experiments.process_pool import Budget, ExecutorError, ProcessExecutor
from nlpik.experiments.worker import Outcome, clear_cache

EXECUTOR_NAMES = ("serial", "process", "dask")


def grouped(cases: list[Case]) -> list[Case]:
    """Cases ordered by problem (first appearance), then by expansion order."""
    order: dict[tuple, int] = {}
    for c in cases:
        order.setdefault(c.key, len(order))
    return sorted(cases, key=lambda c: (order[c.key], c.index))


class SerialExecutor:
    """Run cases one after another in this process."""

    name = "serial"
    workers = 1

    def __init__(self) -> None:
        """No cases timed yet."""
        self.times = CaseTimes()

    def run(self, cases: list[Case]) -> Iterator[Outcome | None]:
        """Yield each case's Outcome, one after another."""
        try:
            for case in grouped(cases):
                outcome, wall, cpu = timed_run_case(case, "serial")
                self.times.add(wall, cpu)
                yield outcome
        finally:
            clear_cache()

    def stats(self) -> dict:
        """Per-case wall/CPU times (:class:`~nlpik.experiments.case_timing.CaseTimes`)."""
        return self.times.stats()


def make_executor(
    name: str,
    workers: int = 0,
    scheduler: str | None = None,
    budget: Budget | None = None,
    dask_processes: bool = True,
):
    """The executor called ``name``."""
    if name == "serial":
        return SerialExecutor()
    if name == "process":
        return ProcessExecutor(workers, budget)
    if name == "dask":
        try:
            from nlpik.experiments.dask_executor import DaskExecutor
        except ImportError as exc:
            raise ExecutorError(
                f"the dask executor needs dask.distributed ({exc}): pip install 'nlpik[dask]'"
            ) from None
        return DaskExecutor(workers, scheduler, processes=dask_processes, budget=budget)
    raise ExecutorError(f"unknown executor {name!r}; valid: {choices(EXECUTOR_NAMES)}")
