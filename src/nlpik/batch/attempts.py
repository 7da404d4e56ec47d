"""The fast path's search for a stream of targets, run together in a fixed number of slots.

Each target goes through the search ``fastpath`` makes for one solve
(:mod:`nlpik.solvers.fastpath.search`), with the same compiled calls in the same order: attempts
from the target's first start and then from the starts a :class:`~nlpik.batch.starts.Starts`
gives for (target, attempt), each one or two *legs* (the goals' relaxed scales first, then their
own from where the first stopped); a leg runs compiled chunks until the status leaves RUNNING or
``attempt_iter`` iterations are spent, the judge deciding where the certificate cannot tell.  A
leg ends met, stationary (stalled, or a vanishing projected gradient) or unfinished; after every
second failed attempt the best unfinished point, while it holds the lowest f, is resumed for one
more leg.  A target ends at its first success; as a local minimum when its best point is
stationary and ``repeats`` stationary endings agree on its objective within ``rtol`` or
``patience`` attempts found nothing lower (:class:`~nlpik.solvers.multistart.Multistart`'s
rule); or when ``attempts`` attempts or ``max_iter`` iterations are spent.  The best point is
returned.  No wall clock is read: a target's answer depends on the target, its starts and the
settings only — not on the other targets, the slot count or the machine's load.

:class:`Attempts` keeps up to ``slots`` targets in flight: every round starts the legs that
begin, runs one chunk of every running slot in one :meth:`~nlpik.batch.compiled.BlockLoop.run`
call, asks the judge where the loop stopped for it, ends legs, attempts and targets, and fills
the slots of finished targets from the queue.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nlpik.batch.compiled import (
    JUDGE,
    MET,
    RESUME_EVERY,
    RUNNING,
    STALLED,
    STATIONARY,
    UNDECIDED,
    BlockLoop,
)

#: Why a target ended (the ``reason`` column).
REASONS = ("met", "max_restarts", "max_iter", "local_minimum")
_MET, _RESTARTS, _ITER, _LOCAL = range(4)
#: Stationary objectives kept per target for the local-minimum rule (every one up to 255 attempts:
#: two legs each; beyond, the earliest within rtol of the least).
NEAR_CAP = 512


@dataclass(frozen=True)
class AttemptRules:
    """The per-target budget and stopping rule: ``attempts`` attempts (1 + restarts) of legs of up
    to ``attempt_iter`` iterations, ``max_iter`` iterations in all; ``orientation_first`` the
    first leg's factor on the relaxed scales (1: one leg); the local-minimum rule's ``repeats``,
    ``rtol`` and ``patience`` (applied when ``restarts``)."""

    attempts: int
    attempt_iter: int
    max_iter: int
    orientation_first: float
    repeats: int = 5
    rtol: float = 1e-6
    patience: int = 16
    restarts: bool = True


@dataclass
class Finished:
    """Targets that ended in one round: their ids and outcome arrays (rows in the same order)."""

    ids: np.ndarray
    q: np.ndarray
    met: np.ndarray  # the returned point was accepted (certificate or judge)
    objective: np.ndarray
    iterations: np.ndarray
    attempts: np.ndarray
    reason: np.ndarray  # index into REASONS
    time: np.ndarray  # the target's share of the wall time of the rounds it took part in [s]


class Attempts:
    """Targets in flight through ``slots`` slots of the compiled loop (see the module docstring).

    ``starts(ids, attempt, p)`` gives the starts of attempts ``attempt`` (≥ 1) of the targets
    ``ids`` with parameters ``p``; ``accept(Q, p)`` judges points where the certificate cannot
    tell (the batch's judge).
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
        self.leg_ok = np.zeros(S, bool)  # the judge accepted the leg's point in the loop
        self.resumed = np.zeros(S, bool)  # the leg resumes a paused point (not an attempt's)
        z = {"dtype": np.int64}
        self.phase, self.attempt = np.zeros(S, **z), np.zeros(S, **z)
        self.iters, self.chunks, self.budget = np.zeros(S, **z), np.zeros(S, **z), np.zeros(S, **z)
        self.best_q = np.zeros((S, lp.n))
        self.best_f, self.best_obj = np.zeros(S), np.zeros(S)
        self.best_ok, self.has_best = np.zeros(S, bool), np.zeros(S, bool)
        # the local-minimum rule: the least stationary f, the stationary f within rtol of it,
        # attempts since the least went down
        self.least = np.full(S, np.inf)
        self.near = np.full((S, min(2 * rules.attempts + 2, NEAR_CAP)), np.nan)
        self.n_near, self.since = np.zeros(S, **z), np.zeros(S, **z)
        self.paused = np.zeros((S, lp.n_x))
        self.paused_f, self.has_paused = np.zeros(S), np.zeros(S, bool)
        self.spent = np.zeros(S)
        self.why = np.zeros(S, np.int8)  # why each slot's target ended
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
            self.attempt[s] = self.iters[s] = self.since[s] = self.n_near[s] = 0
            self.has_best[s] = self.has_paused[s] = False
            self.least[s] = np.inf
            self.near[s] = np.nan
            self.spent[s] = 0.0
            self._leg(s, q0[:k], phase=0 if self.scaled else 1, first=True)

    def _leg(self, s: np.ndarray, q0: np.ndarray | None, phase: int, first: bool) -> None:
        """Begin a leg of slots ``s`` in the next round: from ``q0`` (a start) with the scales of
        ``phase``, or (``q0`` None) from the paused point they resume; ``first``: the first leg
        of an attempt, or a resumed one."""
        lp = self.loop
        if first:  # an undecided verdict stops the loop for the judge (until rejected)
            self.P[s, lp.judge] = 1.0
        if self.scaled:
            factor = self.weight if phase == 0 else 1.0
            self.P[np.ix_(s, lp.scales)] = self.p[np.ix_(s, lp.scales)] * factor
        self.phase[s] = phase
        self.chunks[s] = 0
        self.leg_ok[s] = False
        self.budget[s] = np.minimum(self.rules.attempt_iter, self.rules.max_iter - self.iters[s])
        self.resumed[s] = q0 is None
        if q0 is None:
            self.X[s] = self.paused[s]
            self.X[s, lp.iterations] = 0.0  # X counts the iterations of this leg
            self.has_paused[s] = False
        else:
            self.q_next[s] = q0
            self.to_start[s] = True

    def step(self) -> Finished | None:
        """One round: start legs, run a chunk, ask the judge, end legs; the targets that ended."""
        t0 = time.perf_counter()
        lp = self.loop
        self._fill()
        s = np.flatnonzero(self.to_start)
        if s.size:
            self.X[s] = lp.start(self.q_next[s], self.P[s])
            self.to_start[s] = False
        X, si = self.X, lp.status
        run = np.flatnonzero(
            self.used & (X[:, si] == RUNNING) & (self.chunks * lp.chunk < self.budget)
        )
        if run.size:
            X[run] = lp.run(X[run], self.P[run])
            self.chunks[run] += 1
        ask = np.flatnonzero(self.used & (X[:, si] == JUDGE))
        if ask.size:  # the judge decides what the rows cannot tell
            ok = self._accept(ask)
            self.leg_ok[ask[ok]] = True
            no = ask[~ok]
            self.P[no, lp.judge] = 0.0  # rejected: run on; the judge is asked again at the end
            X[no, si] = RUNNING
        took = np.union1d(s, run)
        going = (X[:, si] == RUNNING) & (self.chunks * lp.chunk < self.budget)
        ended = np.flatnonzero(self.used & (self.leg_ok | ~going))
        done = self._end_legs(ended) if ended.size else np.zeros(0, np.int64)
        if took.size:
            self.spent[took] += (time.perf_counter() - t0) / took.size
        return self._finish(done) if done.size else None

    def _end_legs(self, e: np.ndarray) -> np.ndarray:
        """End the legs of slots ``e``; begin the next ones; the slots whose target is done."""
        lp, rules, X = self.loop, self.rules, self.X
        self.iters[e] += X[e, lp.iterations].astype(np.int64)
        ok = self.leg_ok[e] | (X[e, lp.status] == MET)
        u = np.flatnonzero(~ok)  # the judge's verdict: the certificate's where it decides
        if u.size and lp.certified:
            u = u[X[e[u], lp.verdict] == UNDECIDED]
        if u.size:
            ok[u] = self._accept(e[u])
        resumed = self.resumed[e]
        capped = self.iters[e] >= rules.max_iter
        go_on = ~resumed & ~ok & ~capped & (self.phase[e] == 0) & self.scaled
        if go_on.any():  # phase 1 goes on from where phase 0 stopped
            c = e[go_on]
            self._leg(c, X[c, : lp.n], phase=1, first=False)
        a = ~go_on  # these legs end an attempt, or a resumed leg
        e, ok, resumed = e[a], ok[a], resumed[a]
        if not e.size:
            return e
        r = X[e, lp.n : lp.n + lp.m]
        f = np.einsum("ij,ij->i", r, r)
        obj = f.copy()
        zero = ~resumed & (self.phase[e] == 0) & self.scaled
        if zero.any():  # the orientation rows ran at orientation_first × scale: the goals' own f
            ro = r[np.ix_(zero, lp.scaled_rows)]
            obj[zero] += np.einsum("ij,ij->i", ro, ro) * (1.0 / self.weight**2 - 1.0)
        reason = self._ended(e, f, ok, obj, ~resumed)
        done = reason >= 0
        self._reason_of(e[done], reason[done])
        tried = e[~resumed]
        self.attempt[tried] += 1  # attempts begun and ended so far
        # resume the best unfinished point while it is the lowest f seen (after attempts 0, 2, ...)
        nxt = e[~done]
        was = ~resumed[~done]
        resume = (
            was
            & ((self.attempt[nxt] - 1) % RESUME_EVERY == 0)
            & self.has_paused[nxt]
            & (self.paused_f[nxt] <= self.best_f[nxt])
        )
        if resume.any():
            self._leg(nxt[resume], None, phase=1, first=True)
        fresh = nxt[~resume]
        out_of = fresh[self.attempt[fresh] >= rules.attempts]
        if out_of.size:  # every attempt ran
            local = ~self.best_ok[out_of] & (
                self.least[out_of] <= self.best_f[out_of] * (1 + rules.rtol)
            )
            self._reason_of(
                out_of,
                np.where(local, _LOCAL, np.where(self.attempt[out_of] > 1, _RESTARTS, _ITER)),
            )
        fresh = fresh[self.attempt[fresh] < rules.attempts]
        if fresh.size:
            q0 = self.starts(self.ids[fresh], self.attempt[fresh], self.p[fresh])
            self._leg(fresh, q0, phase=0 if self.scaled else 1, first=True)
        return np.concatenate([e[done], out_of])

    def _ended(self, e, f, ok, obj, attempt) -> np.ndarray:
        """Take the ends of legs ``e`` into account (search.run's ``ended``); per slot the reason
        to stop (index into REASONS) or −1."""
        rules, X, lp = self.rules, self.X, self.loop
        had, bok, bf = self.has_best[e], self.best_ok[e], self.best_f[e]
        better = ~had | (ok & ~bok) | ((ok == bok) & (f < bf))
        b = e[better]
        self.best_q[b] = X[b, : lp.n]
        self.best_f[b], self.best_ok[b], self.best_obj[b] = f[better], ok[better], obj[better]
        self.has_best[b] = True
        reason = np.where(ok, _MET, -1)
        u = ~ok
        e, f, attempt = e[u], f[u], attempt[u]
        status = X[e, lp.status]
        still = (status == STALLED) | (status == STATIONARY)
        old = self.least[e]
        self.since[e] = np.where(
            still & (f < old * (1 - rules.rtol)), 0, self.since[e] + attempt.astype(np.int64)
        )
        st, fs = e[still], f[still]
        new = np.minimum(old[still], fs)
        self._near(st, fs, new, new < old[still])
        self.least[st] = new
        drop = st[self.has_paused[st] & (self.paused_f[st] >= fs)]
        self.has_paused[drop] = False
        un, fu = e[~still], f[~still]
        keep = ~self.has_paused[un] | (fu < self.paused_f[un])
        self.paused[un[keep]] = X[un[keep]]
        self.paused_f[un[keep]], self.has_paused[un[keep]] = fu[keep], True
        least, best = self.least[e], self.best_f[e]
        at_min = ~self.best_ok[e] & (least <= best * (1 + rules.rtol))
        found = at_min & (
            ((rules.repeats > 0) & (self.n_near[e] >= rules.repeats))
            | ((rules.patience > 0) & (self.since[e] >= rules.patience))
        )
        why = np.where(found & rules.restarts, _LOCAL, -1)
        why = np.where((why < 0) & (self.iters[e] >= rules.max_iter), _ITER, why)
        reason[u] = why
        return reason

    def _near(self, s, f, least, lowered) -> None:
        """Keep, per slot of ``s``, the stationary f within rtol of the least one (``least``, new
        where ``lowered``), adding ``f``."""
        band = least * (1 + self.rules.rtol) + 1e-300
        if lowered.any():
            rows = s[lowered]
            kept = np.where(self.near[rows] <= band[lowered, None], self.near[rows], np.nan)
            self.near[rows] = np.sort(kept, axis=1)  # NaN last
            self.n_near[rows] = np.count_nonzero(~np.isnan(kept), axis=1)
        add = f <= band
        rows, cap = s[add], self.near.shape[1]
        room = self.n_near[rows] < cap
        self.near[rows[room], self.n_near[rows[room]]] = f[add][room]
        self.n_near[rows] = np.minimum(self.n_near[rows] + 1, cap)

    def _reason_of(self, s: np.ndarray, reason: np.ndarray) -> None:
        self.why[s] = reason

    def _accept(self, s: np.ndarray) -> np.ndarray:
        """The judge's success at the points of slots ``s``."""
        if self.accept is None:
            return np.zeros(s.size, bool)
        return np.asarray(self.accept(self.X[s, : self.loop.n], self.p[s]), bool)

    def _finish(self, d: np.ndarray) -> Finished:
        out = Finished(
            ids=self.ids[d].copy(),
            q=self.best_q[d].copy(),
            met=self.best_ok[d].copy(),
            objective=self.best_obj[d].copy(),
            iterations=self.iters[d].copy(),
            attempts=self.attempt[d].copy(),
            reason=self.why[d].copy(),
            time=self.spent[d].copy(),
        )
        self.used[d] = False
        self.to_start[d] = False
        self.X[d, self.loop.status] = MET
        return out
