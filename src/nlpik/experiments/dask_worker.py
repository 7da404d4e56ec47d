"""The worker side of the ``dask`` executor: the batch task, worker settings, a worker plugin.

:func:`run_batch` runs a batch of cases on a worker and announces each case in Dask's event log
(topic given by the client): ``setup`` before the batch's first case (its problem may still have
to be built) and ``solve`` when each case's solve starts.  The client's watchdog keeps its
deadlines from these (:mod:`nlpik.experiments.dask_executor`).
"""

from __future__ import annotations

import logging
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
    except Exception:  # noqa: BLE001 - the watchdog loses a deadline, the case still runs
        logging.getLogger(__name__).warning("nlpik: cannot log a case event", exc_info=True)


def run_batch(
    topic: str, bid: int, cases: list[Case], sure: bool = False
) -> list[tuple[Outcome, float, float]]:
    """Run ``cases`` on this Dask worker: (outcome, wall [s], CPU [s]) per case, in order.

    Events go out through the worker's batched stream, a few ms late; a process that dies at
    once can take its last event with it.  With ``sure`` the first event waits for the
    scheduler's acknowledgement, so a crash in the first case is known to be that case's.
    """
    worker = get_worker()
    label = worker_label(worker.name)
    if (wait := SETTLE - (time.monotonic() - _LOADED)) > 0:
        time.sleep(wait)
    out = []
    for i, case in enumerate(cases):
        base = {"b": bid, "c": case.index, "w": worker.address, "n": str(worker.name)}
        if i == 0:
            _log(worker, topic, {**base, "k": "setup"}, sure)
        out.append(
            timed_run_case(
                case, label, on_start=lambda b=base: _log(worker, topic, {**b, "k": "solve"})
            )
        )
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
