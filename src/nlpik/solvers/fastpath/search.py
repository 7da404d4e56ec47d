"""One ``fastpath`` solve: attempts from q0 and random starts, resumed attempts, and when to stop.

A *leg* runs compiled chunks from the state in buffer A until the status leaves RUNNING or
``attempt_iter`` iterations are spent.  It ends

- **met**: the certificate says every goal is met, or it cannot tell and the judge says so;
- **stationary**: the step stalled (λ beyond ``lam_max``, a step below ``xtol``) or the projected
  gradient is below ``tol`` (:func:`~nlpik.solvers.fastpath.step.stationary`): a local minimum
  of f with the goals unmet;
- **unfinished**: its iterations ran out (or the clock did).

An *attempt* is one leg from q0 (the first) or a seeded random start, two legs when the
continuation relaxes the orientation scales first (``orientation_first``).  After the first
attempt and every second restart that fails, the best unfinished point — when it is the lowest
f seen — is *resumed* for another leg, so an attempt converging slowly on a compromise finishes
while restarts go on looking for a better one.

The search stops at the first success; or as a **local minimum** when the best point is
stationary and ``local_repeats`` stationary endings agree on its objective within ``local_rtol``
(relative), or ``patience`` attempts since it have found nothing lower; or at
``time_limit``, ``max_iter`` or ``max_restarts`` (backstops).  The best point is returned: a
success, else the lowest f.
"""

from __future__ import annotations

import math
import time

from nlpik.goals.verdict import UNDECIDED
from nlpik.solvers.fastpath.step import JUDGE, MET, RUNNING, STALLED, STATIONARY
from nlpik.solvers.multistart import Multistart
from nlpik.solvers.result import RawResult, Recorder, Status

#: The best unfinished point is resumed after attempts 0, 2, 4, ...: on 600 Panda poses (5 ms
#: budget) resuming after every attempt lost 2 successes to the fewer fresh starts, every second
#: lost none and stopped the unreachable chain and humanoid goals as soon (median 8 ms),
#: never resuming left 8 of 12 of them at the time limit.
RESUME_EVERY = 2

#: The unified status of each way a solve ends.
STATUS = {
    "certified": Status.SUCCESS,
    "success": Status.SUCCESS,
    "time_limit": Status.TIME_LIMIT,
    "max_iter": Status.MAX_ITER,
    "local_minimum": Status.LOCAL_MINIMUM,
    "max_restarts": Status.LOCAL_MINIMUM,
}


def run(problem, pr, q0, p, st, recorder: Recorder) -> RawResult:
    """The solve described in the module docstring, on the prepared loop ``pr``."""
    loop, P = pr.loop, pr.P
    t0 = recorder.t0
    tl = st["time_limit"]
    deadline = math.inf if tl is None else t0 + float(tl)
    history = recorder.enabled
    attempts_max = 1 + (int(st["max_restarts"]) if st["restarts"] else 0)
    attempt_iter, iter_cap = int(st["attempt_iter"]), int(st["max_iter"])
    per_call = 1 if history else loop.chunk
    calls = (pr.one_ab, pr.one_ba) if history else (pr.run_ab, pr.run_ba)
    si, n, m = loop.status_index, loop.n, loop.m
    vi = si - 1  # the verdict at X's point
    clock = time.perf_counter
    weight = float(st["orientation_first"])
    scaled = pr.scales.size > 0 and weight != 1.0
    best = Multistart.from_settings(st)
    paused: tuple = None  # the best unfinished state and its f
    iterations = attempts = 0
    why = ""
    starts = None

    def record(X, attempt):
        r = X[n : n + m]
        recorder.record(X[:n], float(r @ r), restart=attempt)

    def leg(attempt: int):
        """Chunks from the state in A: (final X, met)."""
        nonlocal iterations
        X = pr.A
        budget = min(attempt_iter, iter_cap - iterations)
        k, ok = 0, False
        while True:
            while X[si] == RUNNING and k * per_call < budget:
                calls[k & 1][1]()
                X = pr.B if k & 1 == 0 else pr.A
                k += 1
                if history:
                    record(X, attempt)
                if clock() > deadline:
                    break
            if X[si] != JUDGE:
                break
            if problem.success(X[:n], p):  # the judge accepts what the rows cannot tell
                ok = True
                break
            P[pr.judge] = 0.0  # rejected: run on; the judge is asked again at the end
            X[si] = RUNNING
            if clock() > deadline:
                break
        iterations += int(X[-1])
        if not ok:
            if not loop.certified:  # no verdict in the loop: the judge decides every leg
                ok = problem.success(X[:n], p)
            else:
                ok = X[si] == MET or (X[vi] == UNDECIDED and problem.success(X[:n], p))
        return X, bool(ok)

    def ended(X, ok: bool, objective: float, attempt: bool) -> str | None:
        """Take a leg's end into account; the reason to stop, or None."""
        nonlocal paused, why
        r = X[n : n + m]
        f = float(r @ r)
        best.offer(X[:n], f, ok, objective)
        if ok:
            return "certified" if loop.certified else "success"
        still = X[si] in (STALLED, STATIONARY)
        best.ended(f, still, attempt)
        if still:
            if paused is not None and paused[1] >= f:
                paused = None
        elif paused is None or f < paused[1]:  # unfinished: the best of them is resumed later
            paused = (X.copy(), f)
        found = best.local_minimum()
        if found and st["restarts"]:
            why = found
            return "local_minimum"
        if iterations >= iter_cap:
            return "max_iter"
        if clock() > deadline:
            return "time_limit"
        return None

    stop = None
    for attempt in range(attempts_max):
        if attempt:
            if clock() > deadline:
                stop = "time_limit"
                break
            if starts is None or attempt > starts.shape[0]:
                starts = pr.random_starts(int(st["seed"]), attempt)
            pr.q0[:] = starts[attempt - 1]
        else:
            pr.q0[:] = q0
        attempts += 1
        P[pr.judge] = 1.0  # an undecided verdict stops the loop for the judge (until rejected)
        for phase in (0, 1) if scaled else (1,):
            if scaled:  # phase 0: orientation scales × orientation_first; 1: the goals' own
                P[pr.scales] = p[pr.scales] * (weight if phase == 0 else 1.0)
            pr.start[1]()
            if history:
                record(pr.A, attempt)
            X, ok = leg(attempt)
            if ok or clock() > deadline or iterations >= iter_cap:
                break
            pr.q0[:] = X[:n]  # phase 1 goes on from where phase 0 stopped
        objective = float(X[n : n + m] @ X[n : n + m])
        if scaled and phase == 0:  # the orientation rows ran at orientation_first × scale
            ro = X[n : n + m][pr.scaled_rows]
            objective += float(ro @ ro) * (1.0 / weight**2 - 1.0)
        stop = ended(X, ok, objective, True)
        if stop:
            break
        # resume the best unfinished point while it is the lowest f seen
        if attempt % RESUME_EVERY == 0 and paused is not None and paused[1] <= best.f:
            if scaled:
                P[pr.scales] = p[pr.scales]
            pr.A[:] = paused[0]
            pr.A[-1] = 0.0  # X counts the iterations of this leg
            P[pr.judge] = 1.0
            paused = None
            X, ok = leg(attempt)
            stop = ended(X, ok, float(X[n : n + m] @ X[n : n + m]), False)
            if stop:
                break
    if stop is None:  # every attempt ran: a local minimum if the best point is stationary
        stop = (
            "local_minimum"
            if best.at_local_minimum()
            else ("max_restarts" if attempts > 1 else "max_iter")
        )
    reason = stop
    how = ("compiled" if loop.compiled else "CasADi VM") + (
        ", matrix form" if loop.form == "mx" else ""
    )
    detail = f" ({why})" if why else ""
    return RawResult(
        q=best.q,
        status=STATUS[reason],
        raw_status=reason,
        iterations=iterations,
        n_f=iterations + attempts,
        n_grad=iterations + attempts,
        objective=best.objective,
        message=f"{reason}{detail}: {attempts} attempts ({attempts - 1} restarts), "
        f"{iterations} iterations, {how}",
    )
