"""Solving blocks of a batch's targets: what the driver runs itself or in each worker process.

A :class:`Job` is everything a block needs (the problem, the targets, the starts, the plan);
:class:`BlockSolver` solves the blocks it pulls and yields each as a :class:`BatchResult` once
all its targets have ended.  On the compiled route the targets of several blocks share the
slots of one :class:`~nlpik.batch.attempts.Attempts`, so the compiled calls stay full while a
block's slowest targets finish; every finished block is judged at once by
:class:`~nlpik.batch.judge.BatchJudge`.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from nlpik.batch.attempts import REASONS, Attempts, Finished
from nlpik.batch.compiled import BlockLoop
from nlpik.batch.judge import BatchJudge, goal_columns
from nlpik.batch.plan import Plan
from nlpik.batch.result import CODE, BatchResult
from nlpik.batch.starts import Starts, hashed_uniform
from nlpik.measures import VIOLATIONS
from nlpik.solvers import Status, solve


@dataclass
class Job:
    """A batch: the problem, targets ``P`` ``(N, p)``, first starts ``Q0`` (None: chosen by
    ``starts``), the mask of bad rows (not solved), the plan and how starts are drawn."""

    problem: object
    P: np.ndarray
    Q0: np.ndarray | None
    bad: np.ndarray
    plan: Plan
    starts: str = "library"
    library: int | None = None  # None: by the goals (starts.Library)
    neighbours: int = 8
    slots: int = 1024
    bad_reason: np.ndarray | None = None  # why each bad row is bad
    index: np.ndarray | None = None  # each row's target index (seeds; default: the row)


class BlockSolver:
    """Solves blocks (b, lo, hi) — the targets lo … hi − 1 — of one :class:`Job`."""

    def __init__(self, job: Job) -> None:
        self.job = job
        pr = job.problem
        self.judge = BatchJudge(pr)
        self.judge.fk(np.zeros((1, pr.dof)))  # its mapped FK built before any fork
        self.labels = goal_columns(pr)
        self.attempts = None
        if job.plan.route == "compiled":
            self.loop = BlockLoop(pr, job.plan.fast_settings, len(job.P))
            self.starts = Starts(
                pr, job.starts, job.plan.seed, job.library, job.neighbours, job.index
            )
            self.loop.prepare(job.slots)  # built once here, inherited by forked workers
            self.attempts = Attempts(
                self.loop, job.plan.rules, self.starts, self.judge.accept, job.slots
            )

    def blocks(self, take: Callable[[], tuple | None]) -> Iterator[tuple[int, BatchResult]]:
        """Solve the blocks ``take()`` hands out (None: no more); yield (b, its result)."""
        if self.attempts is None:
            while (blk := take()) is not None:
                yield blk[0], self._per_target(*blk)
            return
        open_blocks: dict[int, dict] = {}
        more = True
        A = self.attempts
        while True:
            # finished blocks go out before more are taken: a worker killed while it takes one
            # has handed over every block it finished
            for b in [b for b, o in open_blocks.items() if o["left"] == 0]:
                yield b, self._close(open_blocks.pop(b))
            while more and A.pending < A.used.size:
                blk = take()
                if blk is None:
                    more = False
                    break
                open_blocks[blk[0]] = self._open(*blk)
            if not open_blocks:
                return
            if not A.pending:
                continue
            try:
                fin = A.step()
            except Exception:  # noqa: BLE001  (a failing compiled call marks its blocks)
                msg = traceback.format_exc(limit=3)
                for b in list(open_blocks):
                    yield b, self._failed(open_blocks.pop(b), msg)
                self.attempts = A = Attempts(
                    self.loop, self.job.plan.rules, self.starts, A.accept, self.job.slots
                )
                continue
            if fin is not None:
                self._collect(open_blocks, fin)

    # ---- compiled route ----------------------------------------------------------------
    def _open(self, b: int, lo: int, hi: int) -> dict:
        job, k = self.job, hi - lo
        ids = np.arange(lo, hi)
        good = ~job.bad[lo:hi]
        g = ids[good]
        p = job.P[g]
        q0 = self.starts.first(g, p, None if job.Q0 is None else np.array(job.Q0[g]))
        self.attempts.add(g, p, q0)
        dof = job.problem.dof
        return {
            "b": b,
            "lo": lo,
            "hi": hi,
            "left": int(good.sum()),
            "t0": time.perf_counter(),
            "q": np.full((k, dof), np.nan),
            "met": np.zeros(k, bool),
            "obj": np.full(k, np.nan),
            "iters": np.zeros(k, np.int64),
            "att": np.zeros(k, np.int64),
            "reason": np.zeros(k, np.int8),
            "time": np.zeros(k),
        }

    def _collect(self, open_blocks: dict, fin: Finished) -> None:
        for o in open_blocks.values():
            sel = (fin.ids >= o["lo"]) & (fin.ids < o["hi"])
            if not sel.any():
                continue
            r = fin.ids[sel] - o["lo"]
            o["q"][r], o["met"][r], o["obj"][r] = fin.q[sel], fin.met[sel], fin.objective[sel]
            o["iters"][r], o["att"][r] = fin.iterations[sel], fin.attempts[sel]
            o["reason"][r], o["time"][r] = fin.reason[sel], fin.time[sel]
            o["left"] -= int(sel.sum())

    def _close(self, o: dict) -> BatchResult:
        t0 = time.perf_counter()
        lo, hi = o["lo"], o["hi"]
        p = self.job.P[lo:hi]
        bad = self.job.bad[lo:hi]
        pf = np.where(bad[:, None], self.job.problem.p0, p)  # bad rows: judged on p0, then marked
        errors, viol, ok = self.judge(o["q"], pf)
        reason = np.array(REASONS, dtype=object)[o["reason"]]
        status = np.where(
            ok,
            CODE[Status.SUCCESS],
            np.where(
                o["reason"] == REASONS.index("max_iter"),
                CODE[Status.MAX_ITER],
                CODE[Status.LOCAL_MINIMUM],
            ),
        ).astype(np.int8)
        status[~np.isfinite(o["q"]).all(axis=1)] = CODE[Status.ERROR]
        o["time"] += (time.perf_counter() - t0) / max(1, hi - lo)  # the judge's share
        res = self._result(
            lo,
            hi,
            o["q"],
            status,
            ok,
            o["iters"],
            o["att"],
            o["obj"],
            viol,
            o["time"],
            reason,
            errors,
        )
        return self._mark_bad(res, lo, hi)

    def _failed(self, o: dict, msg: str) -> BatchResult:
        k = o["hi"] - o["lo"]
        res = self._empty(o["lo"], o["hi"], Status.ERROR, f"error: {msg.strip().splitlines()[-1]}")
        return self._mark_bad(res, o["lo"], o["hi"]) if k else res

    # ---- per-target route --------------------------------------------------------------
    def _per_target(self, b: int, lo: int, hi: int) -> BatchResult:
        job = self.job
        k, dof = hi - lo, job.problem.dof
        q = np.full((k, dof), np.nan)
        status = np.full(k, CODE[Status.REFUSED], np.int8)
        ok, obj, t = np.zeros(k, bool), np.full(k, np.nan), np.zeros(k)
        viol = {v.name: np.full(k, np.nan) for v in VIOLATIONS}
        iters, att = np.zeros(k, np.int64), np.zeros(k, np.int64)
        reason = np.full(k, "", dtype=object)
        errs = {g: {} for g in self.labels}
        settings = dict(job.plan.settings)
        seeded = "seed" in settings
        for j, i in enumerate(range(lo, hi)):
            if job.bad[i]:
                continue
            st = dict(settings, history=False)
            if seeded:
                at = i if job.index is None else int(job.index[i])
                st["seed"] = int(hashed_uniform(job.plan.seed, [at], [0], 1)[0, 0] * 2**31)
            q0 = None if job.Q0 is None else np.array(job.Q0[i])
            r = solve(job.problem, job.plan.solver, st, q0=q0, p=job.P[i])
            q[j], status[j], ok[j], obj[j] = r.q, CODE[r.status], r.success, r.objective
            for name, v in viol.items():
                v[j] = r.violations.get(name, np.nan)
            iters[j], att[j], t[j], reason[j] = r.iterations, 1, r.solve_time, r.raw_status
            for g, e in zip(self.labels, r.goal_errors or [{}] * len(self.labels), strict=True):
                for m, v in e.items():
                    errs[g].setdefault(m, np.full(k, np.nan))[j] = v
        errors = [errs[g] for g in self.labels]
        res = self._result(lo, hi, q, status, ok, iters, att, obj, viol, t, reason, errors)
        return self._mark_bad(res, lo, hi)

    # ---- rows --------------------------------------------------------------------------
    def _result(self, lo, hi, q, status, ok, iters, att, obj, viol, t, reason, errors):
        largest = np.max(np.vstack(list(viol.values())), axis=0)  # NaN where any is NaN
        rows = np.arange(lo, hi, dtype=np.int64)
        return BatchResult(
            index=rows if self.job.index is None else self.job.index[lo:hi].copy(),
            q=q,
            status=status,
            success=ok,
            iterations=iters,
            attempts=att,
            objective=obj,
            violation=largest,
            time=t,
            reason=np.asarray(reason, dtype=object),
            errors={g: e for g, e in zip(self.labels, errors, strict=True)},
            violations=dict(viol),
        )

    def _empty(self, lo: int, hi: int, status: Status, reason: str) -> BatchResult:
        k = hi - lo
        nan = np.full(k, np.nan)
        errs = [
            {m: nan.copy() for m in e}
            for e in self.judge.errors(
                np.zeros((1, self.job.problem.dof)), self.job.problem.p0[None, :]
            )
        ]
        return self._result(
            lo,
            hi,
            np.full((k, self.job.problem.dof), np.nan),
            np.full(k, CODE[status], np.int8),
            np.zeros(k, bool),
            np.zeros(k, np.int64),
            np.zeros(k, np.int64),
            nan.copy(),
            {v.name: nan.copy() for v in VIOLATIONS},
            np.zeros(k),
            np.full(k, reason, object),
            errs,
        )

    def _mark_bad(self, res: BatchResult, lo: int, hi: int) -> BatchResult:
        bad = self.job.bad[lo:hi]
        if bad.any():
            res.q[bad] = np.nan
            res.status[bad] = CODE[Status.REFUSED]
            res.success[bad] = False
            res.objective[bad] = res.violation[bad] = np.nan
            for v in res.violations.values():
                v[bad] = np.nan
            why = self.job.bad_reason
            res.reason[bad] = [
                "bad input" if why is None else f"bad input: {why[i]}"
                for i in np.flatnonzero(bad) + lo
            ]
            for e in res.errors.values():
                for v in e.values():
                    v[bad] = np.nan
        res.reason = np.array(res.reason.tolist(), dtype=str)  # one buffer, not N objects
        return res
