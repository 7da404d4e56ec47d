"""The ``dask`` executor: batches of cases as tasks, and a watchdog that restarts hung workers.

Cases go to the workers in batches of one problem (figure × goal set), sized from the case
times seen so far to about ``batch_seconds`` of work and smaller towards the end of the run, so
Dask's per-task cost (a few ms of CPU in client, scheduler and worker) is paid per batch, not per
case.  At most two batches per worker thread are out at a time.

Each case has a budget, time_limit × ``timeout_factor`` + ``timeout_margin`` from the start of
its solve as on the process executor (plus ``build_timeout`` for the first case of a batch, whose
problem may still have to be built).  A clock in each worker process
(:mod:`nlpik.experiments.dask_worker`) reports a case past it as ``hung``; the client records it
as ``timeout``, cancels its batch, has the worker's nanny kill and restart it, and sends the
batch's other cases again.  A batch whose worker died (``KilledWorker``) is sent again case by
case, each announcing its start to the scheduler before it runs; the one whose worker dies so is
recorded as ``error`` (or ``timeout`` if it outlived its budget: the clock's faulthandler
backstop ends a worker stuck with the interpreter lock held).  No case is sent more than
``max_attempts`` times.  Rows come back with their batch (the cases of a cancelled or lost
batch run again) and the first row of each case is kept, so every case is stored once.

A LocalCluster made here uses :data:`~nlpik.experiments.dask_worker.LOCAL_CLUSTER_CONFIG`; on
a scheduler given by address the :class:`~nlpik.experiments.dask_worker.QuietWorkers` plugin
stops the workers' profiler for the run.  Killing a hung case needs workers with a nanny (the
default of ``dask worker`` and of LocalCluster with processes); a worker without one is removed
from the cluster instead.
"""

from __future__ import annotations

import logging
import math
import os
import queue
import threading
import time
import uuid
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass

from distributed import KilledWorker

from nlpik.experiments.case_timing import CaseTimes
from nlpik.experiments.cases import Case
from nlpik.experiments.dask_worker import (
    LOCAL_CLUSTER_CONFIG,
    QuietWorkers,
    kill_worker_process,
    run_batch,
    worker_label,
)
from nlpik.experiments.process_pool import Budget, ExecutorError
from nlpik.experiments.worker import Outcome, failed_row


@dataclass
class _Batch:
    bid: int
    cases: list[Case]
    future: object
    worker: str | None = None  # address, from the worker's events
    label: str = "dask"
    running: Case | None = None  # the case its worker reported (start of a sure batch, or hung)
    started: float = math.nan  # [s] client time of its start event
    ended: float = math.nan  # [s] client time its future finished (set by the client's loop)
    hung: bool = False
    collateral: bool = False  # its worker was restarted for another batch's hang
    sure: bool = False  # a case sent alone whose first event is acknowledged before it starts


class DaskExecutor:
    """Run cases on a Dask cluster: ``scheduler`` address, or a LocalCluster of ``workers``."""

    name = "dask"

    def __init__(
        self,
        workers: int = 0,
        scheduler: str | None = None,
        processes: bool = True,
        budget: Budget | None = None,
        batch_seconds: float = 0.5,
        max_batch: int = 64,
        max_attempts: int = 3,
        quiet_workers: bool = True,
        no_workers_timeout: float | None = None,
    ) -> None:
        """Batch sizes, the watchdog and ``max_attempts``: see the module docstring."""
        self.workers = workers or os.cpu_count() or 1
        self.scheduler = scheduler
        self.processes = processes
        self.budget = budget or Budget()
        self.batch_seconds, self.max_batch, self.max_attempts = (
            batch_seconds,
            max_batch,
            max_attempts,
        )
        self.quiet_workers = quiet_workers
        # own cluster: workers that are gone stay gone; a scheduler's may be waiting for jobs
        self.no_workers_timeout = no_workers_timeout or (30.0 if not scheduler else math.inf)
        self.times = CaseTimes()
        self.n_tasks = 0
        self.restarted: list[str] = []

    def _client(self):
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise ExecutorError(
                    f"cannot reach a Dask scheduler at {self.scheduler!r}: {exc}"
                ) from None
            self.workers = len(client.scheduler_info().get("workers", {})) or self.workers
            if self.quiet_workers:
                client.register_plugin(QuietWorkers())
            return client, None
        # Loopback only; in-process workers (processes=False) talk over inproc:// instead.
        where = {"host": "127.0.0.1"} if self.processes else {}
        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=self.processes,
                dashboard_address="127.0.0.1:0",
                silence_logs=logging.ERROR,
                **where,
            )
        return Client(cluster), cluster

    def stats(self) -> dict:
        """Per-case wall/CPU times the workers reported, tasks sent and workers restarted."""
        return {
            **self.times.stats(),
            "tasks": self.n_tasks,
            "workers_restarted": len(self.restarted),
        }

    def run(self, cases: list[Case]) -> Iterator[Outcome | None]:
        """Yield each case's Outcome as it finishes (None now and then while waiting)."""
        client, cluster = self._client()
        topic = f"nlpik-{uuid.uuid4().hex[:8]}"
        events: queue.SimpleQueue = queue.SimpleQueue()
        wake = threading.Event()  # set by the client's loop: a batch done, a worker's report

        def on_event(ev) -> None:
            events.put((time.monotonic(), ev[1]))
            wake.set()

        client.subscribe_topic(topic, on_event)
        sweep = _Sweep(self, client, topic, cases, events, wake)
        try:
            yield from sweep.run()
        finally:
            steps = [sweep.cancel_all, lambda: client.unsubscribe_topic(topic)]
            if cluster is None and self.quiet_workers:
                steps.append(lambda: client.unregister_worker_plugin(QuietWorkers.name))
            steps.append(client.close)
            if cluster is not None:
                steps.append(cluster.close)
            for step in steps:
                try:
                    step()
                except Exception:  # noqa: BLE001 - closing down; the rows are already out
                    logging.getLogger(__name__).debug("closing the Dask executor", exc_info=True)


class _Sweep:
    """The client-side loop of one run: batches out, rows and hung-case reports in, faults."""

    def __init__(
        self,
        ex: DaskExecutor,
        client,
        topic: str,
        cases: list[Case],
        events: queue.SimpleQueue,
        wake: threading.Event,
    ) -> None:
        from nlpik.experiments.executors import grouped

        self.ex, self.client, self.topic, self.events, self.wake = ex, client, topic, events, wake
        self.pending: deque[Case] = deque(grouped(cases))
        self.left = len(cases)
        self.done: set[str] = set()
        self.alone: set[int] = set()  # case indices to be sent in batches of their own
        self.attempts: dict[int, int] = {}
        self.est: dict[tuple, float] = {}  # [s] per case, by problem
        self.out: dict[int, _Batch] = {}
        self.next_bid = 0
        self.threads, self._threads_at = 1, -math.inf
        self.closing = False
        self.no_workers_since: float | None = None

    # ---- sending ---------------------------------------------------------------------------
    def _refresh_threads(self, now: float) -> None:
        if now - self._threads_at > 2.0:
            self._threads_at = now
            n = sum(self.client.nthreads().values())
            self.threads = max(1, n)
            if n:
                self.no_workers_since = None
            elif self.no_workers_since is None:
                self.no_workers_since = now
            elif now - self.no_workers_since > self.ex.no_workers_timeout:
                raise ExecutorError(
                    f"the Dask cluster has had no workers for {self.ex.no_workers_timeout:g} s; "
                    f"{self.left} cases not run (continue with --resume once it has workers)"
                )

    def _take(self) -> list[Case]:
        head = self.pending.popleft()
        if head.index in self.alone:
            return [head]
        est = self.est.get(head.key)
        n = 1 if est is None else int(self.ex.batch_seconds / max(est, 1e-4))
        n = max(1, min(n, self.ex.max_batch, math.ceil(len(self.pending) / (2 * self.threads))))
        batch = [head]
        while (
            len(batch) < n
            and self.pending
            and self.pending[0].key == head.key
            and self.pending[0].index not in self.alone
        ):
            batch.append(self.pending.popleft())
        return batch

    def _send(self) -> None:
        while self.pending and len(self.out) < 2 * self.threads:
            cases = self._take()
            bid, self.next_bid = self.next_bid, self.next_bid + 1
            for c in cases:
                self.attempts[c.index] = self.attempts.get(c.index, 0) + 1
            sure = len(cases) == 1 and cases[0].index in self.alone
            bud = self.ex.budget
            budgets = [
                (bud.build_timeout if i == 0 else 0.0, bud.case(c)) for i, c in enumerate(cases)
            ]
            fut = self.client.submit(
                run_batch,
                self.topic,
                bid,
                cases,
                budgets,
                sure,
                key=f"{self.topic}-b{bid}",
                pure=False,
            )
            self.out[bid] = b = _Batch(bid, cases, fut, sure=sure)
            fut.add_done_callback(lambda _, b=b: self._ended(b))
            self.ex.n_tasks += 1

    def _again(self, cases: list[Case], why: str, alone: bool = False) -> Iterator[Outcome]:
        """Send ``cases`` again (first in line), or record them as errors past max_attempts."""
        for c in reversed(cases):
            if c.case_id in self.done:
                continue
            if self.attempts.get(c.index, 0) >= self.ex.max_attempts:
                yield self._record(
                    failed_row(c, "dask", "error", f"{why}; sent {self.attempts[c.index]} times")
                )
                continue
            if alone:
                self.alone.add(c.index)
            self.pending.appendleft(c)

    def _ended(self, b: _Batch) -> None:
        """On the client's loop: ``b``'s future is done; wake the loop of :meth:`run`."""
        b.ended = time.monotonic()
        self.wake.set()

    # ---- receiving -------------------------------------------------------------------------
    def _record(self, row: dict, outcome: Outcome | None = None) -> Outcome | None:
        if row["case_id"] in self.done:
            return None
        self.done.add(row["case_id"])
        self.left -= 1
        return outcome or Outcome(row)

    def _events(self) -> None:
        while True:
            try:
                t, msg = self.events.get_nowait()
            except queue.Empty:
                return
            b = self.out.get(msg.get("b"))
            if b is None:
                continue
            case = next((c for c in b.cases if c.index == msg["c"]), None)
            if case is None:
                continue
            b.worker, b.label, b.running = msg["w"], worker_label(msg["n"]), case
            if msg["k"] == "start":
                b.started = t
            elif msg["k"] == "hung":
                b.hung = True

    def _finished(self, b: _Batch) -> Iterator[Outcome]:
        status, exc, results = b.future.status, None, None
        if status == "finished":
            try:  # a worker lost after finishing it makes Dask run it again: do not wait here
                results = b.future.result(timeout=1.0)
            except TimeoutError:
                return
            except Exception as e:  # noqa: BLE001 - its rows were lost with a worker, its rerun failed
                status, exc = "error", e
        elif status == "error":
            exc = b.future.exception()
        if results is None:
            self._events()  # the running case's event may come with the news of the death
        del self.out[b.bid]
        b.future.release()
        if results is not None:
            spent = [w for _, w, _ in results]
            if spent:
                self.est[b.cases[0].key] = sum(spent) / len(spent)
            for outcome, wall, cpu in results:
                if (o := self._record(outcome.row, outcome)) is not None:
                    self.ex.times.add(wall, cpu)
                    yield o
            return
        if exc is not None and not isinstance(
            exc, KilledWorker
        ):  # the task itself failed: not a worker fault
            for c in b.cases:
                if (
                    o := self._record(
                        failed_row(c, "dask", "error", f"{type(exc).__name__}: {exc}")
                    )
                ) is not None:
                    yield o
            return
        died_on = exc.last_worker.address if isinstance(exc, KilledWorker) else None
        why = f"{type(exc).__name__} on {died_on}" if exc is not None else f"the batch was {status}"
        if (
            died_on is not None and b.worker != died_on
        ):  # its events came from an earlier run elsewhere
            b.running = None
        if b.collateral and b.running is None:  # never started on the worker we restarted
            for c in b.cases:
                self.attempts[c.index] -= 1
            yield from self._again(b.cases, why)
            return
        # Which of its cases killed the worker is not known (cases send no events, to save their
        # cost): they are sent again one by one, each announcing its start to the scheduler before
        # it runs, and one whose worker dies so is the culprit.
        if b.sure and b.running is not None:
            case, budget = b.running, self.ex.budget.case(b.running)
            ended = b.ended if math.isfinite(b.ended) else time.monotonic()
            if (spent := ended - b.started) >= budget:  # the clock's faulthandler ended a hang
                msg = (
                    f"killed after {spent:.3g} s: past its budget of {budget:.3g} s, with the "
                    f"interpreter lock held (worker {died_on} restarted)"
                )
                row = failed_row(case, b.label, "timeout", msg, budget)
            else:
                msg = f"worker {died_on} died while running this case ({type(exc).__name__})"
                row = failed_row(case, b.label, "error", msg)
            if (o := self._record(row)) is not None:
                yield o
            return
        yield from self._again(b.cases, why, alone=True)

    def _timed_out(self, b: _Batch) -> Iterator[Outcome]:
        del self.out[b.bid]
        case, budget = b.running, self.ex.budget.case(b.running)
        self.client.cancel(b.future)
        self._restart(b.worker)
        tl, bud = case.solver.settings.get("time_limit"), self.ex.budget
        msg = (
            f"killed after {budget:.3g} s (time_limit {tl} s × {bud.factor:g} + {bud.margin:g} s); "
            f"worker {b.worker} restarted"
        )
        if (o := self._record(failed_row(case, b.label, "timeout", msg, budget))) is not None:
            yield o
        yield from self._again(
            [c for c in b.cases if c is not case],
            f"its batch was cancelled when {case.case_id} hung",
        )

    def _restart(self, address: str) -> None:
        """Have the worker's nanny kill and restart it, in the background (the run goes on).

        Batches queued on that worker die with it through no fault of theirs: they are marked so
        that they are sent again without blame.
        """
        self.ex.restarted.append(address)
        try:
            keys = self.client.processing(workers=[address]).get(address, ())
        except Exception:  # noqa: BLE001 - the worker may already be gone
            keys = ()
        for key in keys:
            bid = (
                key.rsplit("-b", 1)[-1]
                if isinstance(key, str) and key.startswith(self.topic)
                else None
            )
            if bid is not None and (b := self.out.get(int(bid))) is not None:
                b.collateral = True

        def restart() -> None:
            try:
                self.client.run(kill_worker_process, workers=[address], nanny=True)
            except Exception:  # noqa: BLE001 - no nanny (or it did not answer): the scheduler removes the worker
                try:
                    self.client.restart_workers([address], timeout=30, raise_for_error=False)
                except Exception:  # noqa: BLE001 - the client may be closing; the case is already marked
                    if not self.closing:
                        logging.getLogger(__name__).warning(
                            "cannot restart Dask worker %s", address, exc_info=True
                        )

        threading.Thread(target=restart, name=f"nlpik-restart-{address}", daemon=True).start()

    # ---- the loop --------------------------------------------------------------------------
    def run(self) -> Iterator[Outcome | None]:
        """Yield outcomes until every case has one."""
        while self.left:
            self.wake.clear()  # what happens from here on wakes _wait
            now = time.monotonic()
            self._refresh_threads(now)
            self._send()
            self._events()
            busy = False
            for b in list(self.out.values()):
                if b.future.done():
                    busy = True
                    yield from (o for o in self._finished(b) if o is not None)
                elif b.hung:
                    busy = True
                    yield from (o for o in self._timed_out(b) if o is not None)
            if not busy:
                self._wait()
                yield None

    def _wait(self, timeout: float = 0.2) -> None:
        """Until a batch finishes, a worker reports a hung case, or ``timeout`` s pass.

        The client's loop sets :attr:`wake` (a future's done callback, a topic event): no call
        into the loop from here, which costs a round trip each time and could hang
        (``distributed.wait`` with a timeout once never returned after a worker died).
        """
        self.wake.wait(timeout if self.out else 0.01)

    def cancel_all(self) -> None:
        """Cancel the batches still out (the run was interrupted)."""
        self.closing = True
        if self.out:
            self.client.cancel([b.future for b in self.out.values()])
            self.out.clear()
