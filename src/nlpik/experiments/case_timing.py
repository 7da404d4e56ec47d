"""Wall and CPU time of each case in the worker that ran it, so a run on a loaded machine shows.

Every executor runs its cases through :func:`timed_run_case`, which measures the wall time and
the CPU time of the running thread (``time.thread_time``) around
:func:`~nlpik.experiments.worker.run_case`, set-up included.  :class:`CaseTimes` sums them;
``nlpik run`` writes :meth:`CaseTimes.stats` into ``run.json`` as ``executor_stats``.  A CPU
share well below 1 means the worker was waiting for a core that other processes held.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from nlpik.experiments.cases import Case
from nlpik.experiments.worker import Outcome, run_case


def timed_run_case(
    case: Case,
    worker: str,
    on_start: Callable[[], None] | None = None,
) -> tuple[Outcome, float, float]:
    """``run_case(case, worker, on_start)`` with its (wall, CPU) time in this thread [s]."""
    t0, c0 = time.perf_counter(), time.thread_time()
    outcome = run_case(case, worker=worker, on_start=on_start)
    return outcome, time.perf_counter() - t0, time.thread_time() - c0


class CaseTimes:
    """Per-case wall and CPU times [s] as reported by the workers."""

    def __init__(self) -> None:
        """No cases yet."""
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def add(self, wall: float, cpu: float) -> None:
        """Record one case."""
        self.wall.append(float(wall))
        self.cpu.append(float(cpu))

    def stats(self) -> dict:
        """Sums, medians and the CPU share (Σ CPU / Σ wall) of the recorded cases."""
        n = len(self.wall)
        wall, cpu = sum(self.wall), sum(self.cpu)
        return {
            "cases_timed": n,
            "case_wall_s": wall,
            "case_cpu_s": cpu,
            "case_cpu_share": cpu / wall if wall > 0 else float("nan"),
            "median_case_wall_s": statistics.median(self.wall) if n else float("nan"),
            "median_case_cpu_s": statistics.median(self.cpu) if n else float("nan"),
        }
