"""The ``process`` executor: a pool of worker processes that can be killed and replaced.

Each worker has its own pipe and runs the cases sent down it in order, so the parent always knows
which case a worker is running: the oldest one not reported ``done``.  A worker reports ``start``
once the case's problem is built (the build has its own allowance, ``build_timeout``) and
``done`` with the rows and the case's wall and CPU time.  While a worker's cases are short
(under ``prefetch_below`` seconds) it is sent the next case before it finishes the current one,
so it never waits for the parent to be scheduled between cases.  A watchdog kills a worker whose
case runs past its budget (time_limit × factor + margin) and records ``timeout``; a worker that
dies (segfault, ``os._exit``) has its case recorded as ``error`` with the exit code; either way a
fresh worker takes its place and the run goes on.

Cases are handed out so that each worker keeps to problems it has already built: an idle worker
takes the next case of its current problem, else of another problem it has built, else of the
problem with the most cases left per worker on it.  Each worker therefore builds each problem at
most once (again only after a replacement).

Start method: ``fork`` on Linux, so back ends registered at run time (for example by a test with
``nlpik.solvers.base.register``) exist in the workers too; elsewhere ``spawn``, where workers see
only the back ends that importing nlpik registers.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import selectors
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field

from nlpik.errors import NlpikError
from nlpik.experiments.case_timing import CaseTimes, timed_run_case
from nlpik.experiments.cases import Case
from nlpik.experiments.worker import Outcome, failed_row


class ExecutorError(NlpikError, RuntimeError):
    """An executor cannot run at all (workers die at start-up, no scheduler at the address)."""


@dataclass(frozen=True)
class Budget:
    """How long a case may take in a worker before it is killed [s]."""

    default_time_limit: float = 10.0
    factor: float = 3.0
    margin: float = 10.0
    build_timeout: float = 600.0

    def case(self, case: Case) -> float:
        """time_limit × factor + margin for ``case``'s solve."""
        tl = case.solver.settings.get("time_limit") or self.default_time_limit
        return float(tl) * self.factor + self.margin


def _worker_main(conn, label: str) -> None:
    """A worker process: run the cases sent down ``conn`` until it sends None.

    It reports ``start`` only for the first case of each problem, the one that built it: the
    parent starts the clock of every later case when the one before it is done.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    built: set[tuple] = set()

    def started(case: Case) -> None:
        if case.key not in built:
            built.add(case.key)
            conn.send(("start", case.case_id))

    while True:
        try:
            case = conn.recv()
        except (EOFError, OSError):
            return
        if case is None:
            return
        outcome, wall, cpu = timed_run_case(case, label, on_start=lambda c=case: started(c))
        conn.send(("done", case.case_id, outcome, wall, cpu))


@dataclass
class _Slot:
    label: str
    proc: mp.Process
    conn: object
    cases: deque = field(default_factory=deque)  # sent, not done; the first is running
    deadline: float = float("inf")  # of the running case
    built: set = field(default_factory=set)
    last: tuple | None = None  # the problem of the last case it was given
    done: int = 0
    last_wall: float = float("inf")  # [s] of its last finished case

    @property
    def case(self) -> Case | None:
        """The case it is running (None when idle)."""
        return self.cases[0] if self.cases else None


def _exit_reason(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class ProcessExecutor:
    """Run cases in ``workers`` processes (default: all cores) under a watchdog."""

    name = "process"

    def __init__(
        self,
        workers: int = 0,
        budget: Budget | None = None,
        start_method: str | None = None,
        prefetch_below: float = 0.25,
    ) -> None:
        """``workers`` processes (0: all cores), started by ``start_method`` (fork on Linux)."""
        self.workers = workers or mp.cpu_count()
        self.budget = budget or Budget()
        self.prefetch_below = prefetch_below
        self.times = CaseTimes()
        method = start_method or ("fork" if sys.platform.startswith("linux") else "spawn")
        self._ctx = mp.get_context(method)
        self._spawned = 0
        self._sel: selectors.BaseSelector | None = None  # the workers' pipes and sentinels

    def _spawn(self) -> _Slot:
        parent, child = self._ctx.Pipe()
        label = f"process-{self._spawned}"
        self._spawned += 1
        proc = self._ctx.Process(
            target=_worker_main, args=(child, label), name=f"nlpik-{label}", daemon=True
        )
        # A forked worker's garbage collector then leaves the objects it inherits alone: it does
        # not walk them (the parent may hold a large heap: a notebook, a study's earlier runs)
        # nor write their pages, which stay shared (the gc.freeze recipe of the Python docs).
        # A caller's own freeze is left in place.
        outer = gc.get_freeze_count() > 0
        gc.freeze()
        try:
            proc.start()
        finally:
            if not outer:
                gc.unfreeze()
        child.close()
        slot = _Slot(label, proc, parent)
        if self._sel is not None:
            self._sel.register(parent, selectors.EVENT_READ, label)
            self._sel.register(proc.sentinel, selectors.EVENT_READ, label)
        return slot

    def _replace(self, slots: list[_Slot], slot: _Slot) -> None:
        if self._sel is not None:
            self._sel.unregister(slot.conn)
            self._sel.unregister(slot.proc.sentinel)
        if slot.proc.is_alive():
            slot.proc.kill()
        slot.proc.join(5)
        slot.conn.close()
        slots[slots.index(slot)] = self._spawn()

    @staticmethod
    def _pick(slot: _Slot, pending: dict[tuple, deque], slots: list[_Slot]) -> Case | None:
        keys = [k for k, q in pending.items() if q]
        if not keys:
            return None
        if slot.last in keys:
            key = slot.last
        elif built := [k for k in keys if k in slot.built]:
            key = max(built, key=lambda k: len(pending[k]))
        else:
            on = {k: sum(1 for s in slots for c in s.cases if c.key == k) for k in keys}
            key = max(keys, key=lambda k: len(pending[k]) / (1 + on[k]))
        return pending[key].popleft()

    def _begin(self, slot: _Slot, now: float) -> None:
        """Start the clock of the slot's running case (with the build allowance if new)."""
        case = slot.case
        if case is None:
            slot.deadline = float("inf")
        else:
            slot.deadline = (
                now
                + self.budget.case(case)
                + (0.0 if case.key in slot.built else self.budget.build_timeout)
            )

    def _feed(self, slots: list[_Slot], pending: dict[tuple, deque]) -> None:
        """Give idle workers a case, and busy ones whose cases are short the next one too."""
        for slot in slots:
            while len(slot.cases) < (2 if slot.last_wall < self.prefetch_below else 1):
                case = self._pick(slot, pending, slots)
                if case is None:
                    return
                try:
                    slot.conn.send(case)
                except OSError:  # it died before taking the case: hand the case to another
                    pending[case.key].appendleft(case)
                    break
                slot.cases.append(case)
                slot.last = case.key
                if len(slot.cases) == 1:
                    self._begin(slot, time.monotonic())

    def _receive(self, slot: _Slot) -> tuple[list[Outcome], bool]:
        """Read the slot's messages: (finished outcomes, whether the worker died)."""
        outs = []
        try:
            while slot.conn.poll():
                msg = slot.conn.recv()
                if msg[0] == "start" and slot.case is not None:
                    slot.built.add(slot.case.key)
                    slot.deadline = time.monotonic() + self.budget.case(slot.case)
                elif msg[0] == "done":
                    slot.cases.popleft()
                    outs.append(msg[2])
                    slot.done += 1
                    slot.last_wall = msg[3]
                    self.times.add(msg[3], msg[4])
                    self._begin(slot, time.monotonic())
        except (EOFError, OSError):
            return outs, True
        return outs, not slot.proc.is_alive()

    @staticmethod
    def _requeue(slot: _Slot, pending: dict[tuple, deque]) -> None:
        """Put the cases queued behind the running one back in front of the pending ones."""
        while len(slot.cases) > 1:
            case = slot.cases.pop()
            pending[case.key].appendleft(case)

    def run(self, cases: list[Case]) -> Iterator[Outcome | None]:
        """Yield each case's Outcome as it finishes (None now and then while waiting)."""
        pending: dict[tuple, deque] = {}
        for c in cases:
            pending.setdefault(c.key, deque()).append(c)
        left = len(cases)
        self._sel = selectors.DefaultSelector()  # kept for the run: no new one per wake-up
        slots = [self._spawn() for _ in range(min(self.workers, max(left, 1)))]
        idle_deaths = 0
        try:
            while left:
                self._feed(slots, pending)
                ready = {key.data for key, _ in self._sel.select(timeout=0.25)}
                for slot in list(slots):
                    died = False
                    if slot.label in ready:
                        outs, died = self._receive(slot)
                        for out in outs:
                            left -= 1
                            yield out
                    if died:
                        slot.proc.join(5)
                        reason = _exit_reason(slot.proc.exitcode)
                        self._requeue(slot, pending)
                        if slot.case is not None:
                            left -= 1
                            msg = f"worker {slot.label} died while running this case ({reason})"
                            yield Outcome(failed_row(slot.case, slot.label, "error", msg))
                            slot.cases.clear()
                        elif slot.done == 0:
                            idle_deaths += 1
                            if idle_deaths >= 3:
                                raise ExecutorError(
                                    f"worker processes keep dying at start-up ({reason})"
                                )
                        self._replace(slots, slot)
                    elif slot.case is not None and time.monotonic() > slot.deadline:
                        case, budget = slot.case, self.budget.case(slot.case)
                        self._requeue(slot, pending)
                        slot.cases.clear()
                        self._replace(slots, slot)
                        left -= 1
                        tl, bud = case.solver.settings.get("time_limit"), self.budget
                        msg = (
                            f"killed after {budget:.3g} s (time_limit {tl} s × {bud.factor:g} + "
                            f"{bud.margin:g} s) in worker {slot.label}"
                        )
                        yield Outcome(failed_row(case, slot.label, "timeout", msg, budget))
                yield None
        finally:
            self._sel.close()
            self._sel = None
            self._shutdown(slots)

    def stats(self) -> dict:
        """Per-case wall/CPU times the workers reported (:mod:`nlpik.experiments.case_timing`)."""
        return self.times.stats()

    @staticmethod
    def _shutdown(slots: list[_Slot]) -> None:
        for s in slots:
            try:
                if s.case is None:
                    s.conn.send(None)
                else:  # interrupted mid-case: its result would be thrown away anyway
                    s.proc.kill()
            except (OSError, BrokenPipeError):
                pass
        deadline = time.monotonic() + 2.0
        for s in slots:
            s.proc.join(max(0.0, deadline - time.monotonic()))
            if s.proc.is_alive():
                s.proc.kill()
                s.proc.join(5)
            s.conn.close()
