"""The outer loop the paper's method and the classical baselines share: iteration cap,
tolerance, deadline, and the reason it stopped."""

from __future__ import annotations

import time

import numpy as np

from nlpik.solvers.result import RawResult, Status


class Deadline:
    """Wall-clock limit [s] of one solve (``None``: none)."""

    def __init__(self, time_limit: float | None) -> None:
        self.end = None if time_limit is None else time.perf_counter() + float(time_limit)

    def expired(self) -> bool:
        """Whether the limit has passed."""
        return self.end is not None and time.perf_counter() > self.end


class IterationLoop:
    """The outer loop the paper's method and the baselines share, and why it stopped.

    ``while loop.next(f):`` runs iteration ``loop.it`` = 1, 2, ... and ends before one when
    f ≤ ``tol`` (``SUCCESS``), when ``time_limit`` has passed (``TIME_LIMIT``) or after
    ``max_iter`` iterations (``MAX_ITER``, the reason when nothing else ended it).  Inside an
    iteration, :meth:`stop` records another reason before a ``break``; :meth:`result` is the
    :class:`~nlpik.solvers.result.RawResult` with ``iterations = loop.it``.
    """

    def __init__(self, st: dict) -> None:
        self.max_iter = int(st["max_iter"])
        self.tol = st["tol"]
        self.deadline = Deadline(st["time_limit"])
        self.it = 0
        self.status, self.reason = Status.MAX_ITER, "max_iter"

    def next(self, f: float) -> bool:
        """Whether to run another iteration at objective ``f`` (and count it in ``it``)."""
        if self.it >= self.max_iter:
            return False
        if f <= self.tol:
            self.status, self.reason = Status.SUCCESS, "objective below tol"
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
