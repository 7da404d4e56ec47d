"""The outer loop the paper's method and the classical baselines share: iteration cap,
tolerance, deadline, and the reason it stopped."""

from __future__ import annotations

import time

import numpy as np

from nlpik.solvers.result import RawResult, Status

#: What the loop's back ends set for the common ``tol``: no objective threshold of their own by
#: default — they stop when the goals are met within the problem's tolerances.
SETTINGS = {"tol": 0.0}
HELP = {
    "tol": "stop when f ≤ tol (0: only when every goal is met within the tolerances, the "
    "problem's success tolerances, which the loop checks every iteration)"
}


#: What ends a solve of these back ends (``nlpik solvers NAME``).
STOPS = (
    "every goal met within the problem's tolerances (checked every iteration; raw 'goals met "
    "within the tolerances'), its own convergence tests (step, sweep improvement, stationarity: "
    "local_minimum), f <= tol when tol > 0, max_iter, time_limit"
)


class Deadline:
    """Wall-clock limit [s] of one solve (``None``: none)."""

    def __init__(self, time_limit: float | None) -> None:
        self.end = None if time_limit is None else time.perf_counter() + float(time_limit)

    def expired(self) -> bool:
        """Whether the limit has passed."""
        return self.end is not None and time.perf_counter() > self.end


class IterationLoop:
    """The outer loop the paper's method and the baselines share, and why it stopped.

    ``while loop.next(f, q):`` runs iteration ``loop.it`` = 1, 2, ... and ends before one when
    the goals are met at q within the problem's tolerances (``SUCCESS``, reason "goals met within
    the tolerances"; :class:`~nlpik.solvers.goals_met.GoalsMet`, given as ``met``), when
    f ≤ ``tol`` with ``tol`` > 0 (``SUCCESS`` without ``met``; with it, a ``LOCAL_MINIMUM`` unless
    the goals are met), when ``time_limit`` has passed (``TIME_LIMIT``) or after ``max_iter``
    iterations (``MAX_ITER``, the reason when nothing else ended it).  Inside an
    iteration, :meth:`stop` records another reason before a ``break``; :meth:`result` is the
    :class:`~nlpik.solvers.result.RawResult` with ``iterations = loop.it``.
    """

    def __init__(self, st: dict, met=None) -> None:
        self.max_iter = int(st["max_iter"])
        self.tol = st["tol"]
        self.met = met
        self.deadline = Deadline(st["time_limit"])
        self.it = 0
        self.status, self.reason = Status.MAX_ITER, "max_iter"

    def next(self, f: float, q: np.ndarray | None = None, r: np.ndarray | None = None) -> bool:
        """Whether to run another iteration at objective ``f`` and joints ``q`` (r: the stacked
        residual there, if the back end has it), and count it in ``it``."""
        if self.met is not None and q is not None and self.met(q, r):
            self.status, self.reason = Status.SUCCESS, "goals met within the tolerances"
            return False
        if self.it >= self.max_iter:
            return False
        if self.tol and f <= self.tol:
            ok = self.met is None
            self.status = Status.SUCCESS if ok else Status.LOCAL_MINIMUM
            self.reason = "objective below tol"
            return False
        if self.deadline.expired():
            self.status, self.reason = Status.TIME_LIMIT, "time_limit"
            return False
        self.it += 1
        return True

    def stop(self, status: Status, reason: str, counted: bool = True) -> None:
        """End the loop in the current iteration for ``reason`` (``counted=False``: the iteration
        took no step and is not counted)."""
        self.status, self.reason = status, reason
        if not counted:
            self.it -= 1

    def result(self, q: np.ndarray, n_f: int, n_grad: int, message: str | None = None) -> RawResult:
        """The back end's result at joints ``q`` (``message`` defaults to the reason)."""
        return RawResult(
            q=q,
            status=self.status,
            raw_status=self.reason,
            iterations=self.it,
            n_f=n_f,
            n_grad=n_grad,
            message=self.reason if message is None else message,
        )
