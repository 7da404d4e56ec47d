"""The fast path's attempts for a stream of targets, run together in a fixed number of slots.

Each target goes through the attempts ``fastpath`` makes for one solve (its ``run``), in the same
order and with the same compiled calls: the first attempt from the target's start, the next ones
from the starts a :class:`~nlpik.batch.starts.Starts` gives for (target, attempt); each attempt
first with the goals' relaxed scales times ``orientation_first``, then, if that phase ends unmet,
with the goals' own scales from where it stopped; a phase runs compiled chunks until the certificate
says the goals are met, the step stalls, or ``attempt_iter`` iterations (at least: whole chunks) are
spent. Where the certificate cannot tell (its verdict undecided) the loop stops with status
``JUDGE`` and the judge decides: accepted, the attempt has met the goals; rejected, the phase runs
on with the judge asked only at the attempt's end. The best attempt is kept (accepted, else the
lowest f), and a target ends at its first accepted attempt, after ``attempts`` attempts, or at
``max_iter`` iterations summed over them. No wall clock is read: a target's answer depends on the
target, its start and the settings only — not on the other targets, the slot count or the machine's
load.

:class:`Attempts` keeps up to ``slots`` targets in flight: every round runs one chunk of all running
slots in one :meth:`~nlpik.batch.compiled.BlockLoop.run` call, then starts the slots whose phase or
attempt ended, and fills the slots of finished targets from the queue.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nlpik.batch.compiled import JUDGE, MET, RUNNING, STALLED, UNDECIDED, BlockLoop
from nlpik.solvers.fastpath.search import RESUME_EVERY
from nlpik.solvers.fastpath.step import STATIONARY
from nlpik.solvers.multistart import Multistart

#: Why a target ended (the ``reason`` column): goals met, attempts spent, iterations spent, a
#: local minimum (fastpath's rule, :mod:`nlpik.solvers.multistart`).
REASONS = ("met", "max_restarts", "max_iter", "local_minimum")


@dataclass(frozen=True)
class AttemptRules:
    """The per-target budget: ``attempts`` attempts (1 + restarts) of up to ``attempt_iter``
    iterations, ``max_iter`` iterations in all; ``orientation_first`` the first phase's factor
    on the orientation scales (1: one phase)."""

    attempts: int
    attempt_iter: int
    max_iter: int
    orientation_first: float
    #: fastpath's local-minimum rule (repeats, rtol, patience; :mod:`nlpik.solvers.multistart`),
    #: None without restarts
    local: tuple[int, float, int] | None = None


@dataclass
class Finished:
    """Targets that ended in one round: their ids and outcome arrays (rows in the same order)."""

    ids: np.ndarray
    q: np.ndarray
    met: np.ndarray  # the certificate (or ``accept``) passed on the returned attempt
    objective: np.ndarray
    iterations: np.ndarray
    attempts: np.ndarray
    reason: np.ndarray  # index into REASONS
    time: np.ndarray  # the target's share of the wall time of the rounds it took part in [s]


class Attempts:
    """Targets in flight through ``slots`` slots of the compiled loop (see the module docstring).

    ``starts(ids, attempt, p)`` gives the starts of attempts ``attempt`` (≥ 1) of the targets
    ``ids`` with parameters ``p``;
    ``accept(Q, p)`` judges points where the certificate cannot tell (the batch's judge).
    """

    def __init__(
        self,
        loop: BlockLoop,
        rules: AttemptRules,
        starts: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        accept: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
        slots: int = 1024,
    ) -> None:
        self.loop, self.rules, self.starts, self.accept = loop, rules, starts, accept
        S, lp = int(slots), loop
        self.queue: deque = deque()  # (ids, p, q0) chunks of targets waiting for a slot
        self.used = np.zeros(S, bool)
        self.ids = np.zeros(S, np.int64)
        self.p = np.zeros((S, lp.n_p))
        self.P = np.zeros((S, lp.n_par))
        self.P[:] = lp.base
        self.X = np.zeros((S, lp.n_x))
        self.X[:, lp.status] = MET
        self.q_next = np.zeros((S, lp.n))
        self.to_start = np.zeros(S, bool)
        self.phase_ok = np.zeros(S, bool)  # the judge accepted the phase's point
        z = {"dtype": np.int64}
        self.phase, self.attempt = np.zeros(S, **z), np.zeros(S, **z)
        self.iters, self.chunks, self.budget = np.zeros(S, **z), np.zeros(S, **z), np.zeros(S, **z)
        self.best_q = np.zeros((S, lp.n))
        self.best_f, self.best_obj = np.zeros(S), np.zeros(S)
        self.best_ok, self.has_best = np.zeros(S, bool), np.zeros(S, bool)
        self.spent = np.zeros(S)
        # fastpath's search per slot: the local-minimum rule, the best unfinished state (resumed
        # after the first attempt and every second restart), whether the leg is such a resume
        self.rule: list[Multistart | None] = [None] * S
        self.paused: list[tuple[np.ndarray, float] | None] = [None] * S
        self.resuming = np.zeros(S, bool)
        self.local = np.zeros(S, bool)  # the target ended at a local minimum
        self.weight = float(rules.orientation_first)
        self.scaled = lp.scales.size > 0 and self.weight != 1.0

    @property
    def pending(self) -> int:
        """Targets queued or in a slot."""
        return int(self.used.sum()) + sum(len(c[0]) for c in self.queue)

    def add(self, ids: np.ndarray, p: np.ndarray, q0: np.ndarray) -> None:
        """Queue targets: their ids, parameters ``(k, n_p)`` and first starts ``(k, n)``."""
        if len(ids):
            self.queue.append((np.asarray(ids, np.int64), np.asarray(p), np.asarray(q0)))

    def _fill(self) -> None:
        free = np.flatnonzero(~self.used)
        while free.size and self.queue:
            ids, p, q0 = self.queue.popleft()
            k = min(free.size, ids.size)
            if k < ids.size:
                self.queue.appendleft((ids[k:], p[k:], q0[k:]))
            s, free = free[:k], free[k:]
            self.used[s], self.ids[s], self.p[s] = True, ids[:k], p[:k]
            self.P[s, : self.loop.n_p] = p[:k]
            self.attempt[s] = self.iters[s] = 0
            self.has_best[s] = False
            self.spent[s] = 0.0
            for i in s:
                loc = self.rules.local or (0, 0.0, 0)
                self.rule[i], self.paused[i] = Multistart(*loc), None
            self.resuming[s] = self.local[s] = False
            self._begin(s, q0[:k], phase=0 if self.scaled else 1, attempt=True)

    def _begin(self, s: np.ndarray, q0: np.ndarray, phase: int, attempt: bool) -> None:
        """Mark slots ``s`` to start a phase (the first of an ``attempt``) from ``q0`` in the next
        round."""
        if attempt:  # an undecided verdict stops the loop for the judge
            self.P[s, self.loop.judge] = 1.0
        if self.scaled:
            sc = self.loop.scales
            factor = self.weight if phase == 0 else 1.0
            self.P[np.ix_(s, sc)] = self.p[np.ix_(s, sc)] * factor
        self.phase[s] = phase
        self.q_next[s] = q0
        self.to_start[s] = True
        self.chunks[s] = 0
        self.phase_ok[s] = False
        self.budget[s] = np.minimum(self.rules.attempt_iter, self.rules.max_iter - self.iters[s])

    def step(self) -> Finished | None:
        """One round: start, run a chunk, end phases and attempts; the targets that ended."""
        t0 = time.perf_counter()
        lp = self.loop
        self._fill()
        s = np.flatnonzero(self.to_start)
        if s.size:
            self.X[s] = lp.start(self.q_next[s], self.P[s])
            self.to_start[s] = False
        X, si = self.X, lp.status
        live = self.used & (X[:, si] == RUNNING) & (self.chunks * lp.chunk < self.budget)
        run = np.flatnonzero(live)
        if run.size:
            X[run] = lp.run(X[run], self.P[run])
            self.chunks[run] += 1
        ask = np.flatnonzero(self.used & (X[:, si] == JUDGE))
        if ask.size:  # the judge decides what the rows cannot tell
            ok = self._accept(ask)
            self.phase_ok[ask[ok]] = True
            no = ask[~ok]
            self.P[no, lp.judge] = 0.0  # rejected: run on, the judge is asked at the end
            X[no, si] = RUNNING
        took = np.union1d(s, run)
        ended = np.flatnonzero(
            self.used
            & (self.phase_ok | ~((X[:, si] == RUNNING) & (self.chunks * lp.chunk < self.budget)))
        )
        done = self._end(ended) if ended.size else None
        if took.size:
            self.spent[took] += (time.perf_counter() - t0) / took.size
        if done is None:
            return None
        out = self._finish(done)
        return out

    def _end(self, e: np.ndarray) -> np.ndarray | None:
        """End the phases of slots ``e``; returns the slots whose target is done."""
        lp, rules, X = self.loop, self.rules, self.X
        self.iters[e] += X[e, lp.iterations].astype(np.int64)
        met = self.phase_ok[e] | (X[e, lp.status] == MET)
        u = np.flatnonzero(~met)  # the judge's verdict at every leg's end, as fastpath's legs
        if u.size:
            if lp.certified:
                v = X[e[u], lp.verdict]
                u = u[v == UNDECIDED]
            if u.size:
                met[u] = self._accept(e[u])
        go_on = ~met & (self.phase[e] == 0) & (self.iters[e] < rules.max_iter)
        go_on &= ~self.resuming[e]  # a resumed leg has no second phase
        if go_on.any():  # phase 1 goes on from where phase 0 stopped
            c = e[go_on]
            self._begin(c, X[c, : lp.n], phase=1, attempt=False)
        a = e[~go_on]  # these attempts end
        if not a.size:
            return None
        r = X[a, lp.n : lp.n + lp.m]
        f = np.einsum("ij,ij->i", r, r)
        ok = met[~go_on]
        had, bok, bf = self.has_best[a], self.best_ok[a], self.best_f[a]
        better = ~had | (ok & ~bok) | ((ok == bok) & (f < bf))
        b = a[better]
        self.best_q[b] = X[b, : lp.n]
        self.best_f[b], self.best_ok[b], self.has_best[b] = f[better], ok[better], True
        obj = f.copy()
        if self.scaled:  # phase-0 rows ran at orientation_first × scale: the goals' own f
            ro = r[:, lp.scaled_rows]
            zero = self.phase[a] == 0
            obj[zero] += np.einsum("ij,ij->i", ro[zero], ro[zero]) * (1.0 / self.weight**2 - 1.0)
        self.best_obj[b] = obj[better]
        fresh = ~self.resuming[a]
        self.attempt[a[fresh]] += 1
        stop = ok | (self.iters[a] >= rules.max_iter)
        resume = np.zeros(a.size, bool)
        for j, s in enumerate(a):  # fastpath's search (solvers/fastpath/search.py), slot by slot
            if stop[j]:
                continue
            rule, still = self.rule[s], X[s, lp.status] in (STALLED, STATIONARY)
            rule.offer(X[s, : lp.n], f[j], False)
            rule.ended(f[j], still, bool(fresh[j]))
            held = self.paused[s]
            if still and held is not None and held[1] >= f[j]:
                self.paused[s] = None
            elif not still and (held is None or f[j] < held[1]):
                self.paused[s] = (X[s].copy(), f[j])
            if rules.local is not None and rule.local_minimum():
                stop[j] = self.local[s] = True
                continue
            held = self.paused[s]
            done_attempt = int(self.attempt[s]) - 1  # the attempt that just ended
            resume[j] = bool(
                fresh[j] and done_attempt % RESUME_EVERY == 0 and held and held[1] <= rule.f
            )
            if not resume[j] and self.attempt[s] >= rules.attempts:
                stop[j] = True
        self.resuming[a] = False
        for s in a[resume]:  # the best unfinished point runs on, from its state
            X[s] = self.paused[s][0]
            self.paused[s] = None
            X[s, lp.iterations] = 0.0
            self._begin(np.array([s]), X[s, : lp.n], phase=1, attempt=True)
            self.to_start[s] = False  # its state is X, not a new start
            self.resuming[s] = True
        again = a[~stop & ~resume]
        if again.size:
            q0 = self.starts(self.ids[again], self.attempt[again], self.p[again])
            self._begin(again, q0, phase=0 if self.scaled else 1, attempt=True)
        return a[stop]

    def _accept(self, s: np.ndarray) -> np.ndarray:
        """The judge's success at the points of slots ``s``."""
        if self.accept is None:
            return np.zeros(s.size, bool)
        return np.asarray(self.accept(self.X[s, : self.loop.n], self.p[s]), bool)

    def _finish(self, d: np.ndarray) -> Finished:
        why = np.where(self.iters[d] >= self.rules.max_iter, 2, np.where(self.local[d], 3, 1))
        if self.rules.local is not None:  # every attempt ran: a local minimum if the best is one
            at = np.array([self.rule[s].at_local_minimum() for s in d], bool)
            why = np.where((why == 1) & at, 3, why)
        reason = np.where(self.best_ok[d], 0, why).astype(np.int8)
        out = Finished(
            ids=self.ids[d].copy(),
            q=self.best_q[d].copy(),
            met=self.best_ok[d].copy(),
            objective=self.best_obj[d].copy(),
            iterations=self.iters[d].copy(),
            attempts=self.attempt[d].copy(),
            reason=reason,
            time=self.spent[d].copy(),
        )
        self.used[d] = False
        self.X[d, self.loop.status] = MET
        return out
