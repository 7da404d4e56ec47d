"""The worker side of the ``dask`` executor: the batch task, its case clock, worker settings.

:func:`run_batch` runs a batch of cases on a worker.  A clock in the worker process times each
case and, past its budget, reports it in Dask's event log (topic given by the client) as
``hung``, so the client (:mod:`nlpik.experiments.dask_executor`) can have the worker killed and
restarted.  A normal case sends no event at all: an event costs about 1 ms of CPU in the worker,
the scheduler and the client together, a tenth of a short case.
"""

from __future__ import annotations

import faulthandler
import logging
import threading
import time

from distributed import WorkerPlugin, get_client, get_worker

from nlpik.experiments.case_timing import timed_run_case
from nlpik.experiments.cases import Case
from nlpik.experiments.worker import Outcome

#: dask.config of a LocalCluster made by the executor: one BLAS/OpenMP thread per worker, no
#: statistical profiler, no malloc trimming, fewer wake-ups, and no retries by the scheduler.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.admin.tick.interval": "200ms",
    "distributed.scheduler.allowed-failures": 0,
    "distributed.nanny.pre-spawn-environ": {  # None: not set (Dask's default sets it)
        "MALLOC_TRIM_THRESHOLD_": None,
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
}
_PROFILER_CALLBACKS = ("profile", "profile-cycle")


def config_environ(config: dict | None = None) -> dict[str, str]:
    """``config`` (default :data:`LOCAL_CLUSTER_CONFIG`) as DASK_* environment variables.

    For ``dask scheduler`` / ``dask worker`` commands started for nlpik (``docs/dask.md``).
    """
    env = {}
    for key, value in (LOCAL_CLUSTER_CONFIG if config is None else config).items():
        name = "DASK_" + key.upper().replace(".", "__").replace("-", "_")
        env[name] = repr(value) if isinstance(value, dict | bool) else str(value)
    return env


#: When this module was first imported in this process: with the worker's first task.
_LOADED = time.monotonic()
#: [s] A worker process runs no case before it has been taking tasks this long: a nanny that is
#: still starting its worker gives up on it if it dies (a back end that crashes at once would
#: otherwise leave the cluster without workers).
SETTLE = 1.0


def worker_label(name) -> str:
    """The ``worker`` column of a case run on the Dask worker called ``name``."""
    return f"dask-{name}"


def _log(worker, topic: str, msg: dict, sure: bool = False) -> None:
    try:
        if sure:
            get_client().log_event(topic, msg)
        else:
            worker.log_event(topic, msg)
    except Exception:  # noqa: BLE001 - the client misses one report; the case still runs
        logging.getLogger(__name__).warning("nlpik: cannot log a case event", exc_info=True)


class _Clock:
    """The case each task thread of this worker process is on, watched by one daemon thread.

    The watcher wakes every ``poll`` s and logs a ``hung`` event for a case past its budget; the
    client then kills and restarts the worker.  That needs the interpreter lock, which a back end
    stuck in C code may hold; on a single-threaded worker under a nanny ``faulthandler`` is armed
    too (its own C thread) and ends the process ``grace`` s after the budget, a death the client
    sees and the nanny repairs.  A worker in the client's process (no nanny) is never ended so.
    """

    poll, grace = 0.25, 5.0

    def __init__(self) -> None:
        self.cases: dict[int, dict] = {}  # thread id -> what it runs
        self.lock = threading.Lock()
        threading.Thread(target=self._watch, name="nlpik-case-clock", daemon=True).start()

    def start(self, worker, topic: str, msg: dict, budget: float) -> None:
        """The calling thread starts ``msg``'s case (or its solve) with ``budget`` s to go."""
        with self.lock:
            self.cases[threading.get_ident()] = {
                "worker": worker,
                "topic": topic,
                "msg": msg,
                "t0": time.monotonic(),
                "budget": budget,
            }
        if worker.state.nthreads == 1 and worker.nanny:  # its own process, which a nanny restarts
            faulthandler.dump_traceback_later(budget + self.grace, exit=True)

    def stop(self, worker) -> None:
        """The calling thread is done with its case."""
        with self.lock:
            self.cases.pop(threading.get_ident(), None)
        if worker.state.nthreads == 1 and worker.nanny:
            faulthandler.cancel_dump_traceback_later()

    def _watch(self) -> None:
        while True:
            time.sleep(self.poll)
            now = time.monotonic()
            with self.lock:
                late = [
                    c
                    for c in self.cases.values()
                    if not c.get("told") and now - c["t0"] > c["budget"]
                ]
                for c in late:
                    c["told"] = True
            for c in late:
                _log(c["worker"], c["topic"], {**c["msg"], "k": "hung", "s": now - c["t0"]})


_CLOCK: _Clock | None = None


def run_batch(
    topic: str, bid: int, cases: list[Case], budgets: list[tuple[float, float]], sure: bool = False
) -> list[tuple[Outcome, float, float]]:
    """Run ``cases`` on this Dask worker: (outcome, wall [s], CPU [s]) per case, in order.

    ``budgets`` gives each case's (allowance before its solve starts, i.e. to build its problem,
    and budget of its solve) [s].  With ``sure`` (a batch of one suspect case) a ``start`` event
    is acknowledged by the scheduler before the case runs, so that a death is known to be its.
    """
    global _CLOCK  # noqa: PLW0603 - one watcher per worker process
    if _CLOCK is None:
        _CLOCK = _Clock()
    worker = get_worker()
    label = worker_label(worker.name)
    if (wait := SETTLE - (time.monotonic() - _LOADED)) > 0:
        time.sleep(wait)
    out = []
    for case, (setup, budget) in zip(cases, budgets, strict=True):
        msg = {"b": bid, "c": case.index, "w": worker.address, "n": str(worker.name)}
        if sure:
            _log(worker, topic, {**msg, "k": "start"}, sure=True)
        _CLOCK.start(worker, topic, msg, setup + budget)
        try:
            out.append(
                timed_run_case(
                    case, label, on_start=lambda m=msg, b=budget: _CLOCK.start(worker, topic, m, b)
                )
            )
        finally:
            _CLOCK.stop(worker)
    return out


async def kill_worker_process(dask_worker, timeout: float = 0.5) -> None:
    """Run on a nanny (``Client.run(..., nanny=True)``): kill its worker process, which it restarts.

    The worker is asked to close and killed after ``timeout`` × 0.8 s; a hung task thread
    cannot delay it longer (``Client.restart_workers`` waits 4 s for a graceful close).
    """
    await dask_worker.kill(timeout=timeout, reason="nlpik-case-timeout")


class QuietWorkers(WorkerPlugin):
    """Worker plugin: stop Dask's statistical profiler for the run (started again at teardown)."""

    name = "nlpik-quiet-workers"
    idempotent = True

    def setup(self, worker) -> None:
        """Stop the profiler's periodic callbacks of ``worker``."""
        for key in _PROFILER_CALLBACKS:
            if (pc := worker.periodic_callbacks.get(key)) is not None:
                pc.stop()

    def teardown(self, worker) -> None:
        """Start them again."""
        for key in _PROFILER_CALLBACKS:
            if (pc := worker.periodic_callbacks.get(key)) is not None:
                pc.start()
