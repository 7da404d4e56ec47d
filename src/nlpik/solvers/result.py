"""What every back end returns: a unified status, the joints, counts, times and a History."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from nlpik.measures import MEASURES


class Status(str, Enum):  # noqa: UP042  (StrEnum would change str() and format() of a status)
    """Unified outcome.  ``SUCCESS`` is decided by recomputed FK and constraint checks only."""

    SUCCESS = "success"
    MAX_ITER = "max_iter"  # iteration cap reached, goals not met
    TIME_LIMIT = "time_limit"  # wall-clock limit reached, goals not met
    INFEASIBLE = "infeasible"  # the back end reports infeasible constraints
    LOCAL_MINIMUM = "local_minimum"  # the back end stopped (converged/stalled), goals not met
    ERROR = "error"  # the back end raised or crashed
    # the back end does not take the problem (goal kinds, constraint rows): nothing ran
    REFUSED = "refused"


def _empty(dtype) -> np.ndarray:
    a = np.zeros(0, dtype)
    a.flags.writeable = False
    return a


#: The series of an empty History: one read-only empty array each, shared (a solve without a
#: history builds none).
_EMPTY_INT, _EMPTY = _empty(int), _empty(float)


@dataclass
class History:
    """Per-iteration record of one solve (arrays of equal length).

    ``elapsed`` [s] since the solve started; ``objective`` f; ``violation`` the largest bound or
    constraint violation; ``errors`` maps an error measure (position [m], orientation [rad], ...)
    to its largest value over the goals at each iteration; ``extra`` holds back-end specific
    series (IPOPT's dual infeasibility and barrier parameter, for example).  ``q`` is the joint
    vector of each iterate, shape (n, dof) [rad or m], kept only when the solve was asked for it
    with the setting ``history_q=True`` (else None: n × dof numbers per solve add up in sweeps);
    ``nlpik render --iterations`` draws it.
    """

    iteration: np.ndarray = field(default_factory=lambda: _EMPTY_INT)
    elapsed: np.ndarray = field(default_factory=lambda: _EMPTY)
    objective: np.ndarray = field(default_factory=lambda: _EMPTY)
    violation: np.ndarray = field(default_factory=lambda: _EMPTY)
    errors: dict[str, np.ndarray] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    q: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.iteration.size)

    def as_rows(self) -> list[dict]:
        """One dict per iteration (for tables): errors in the ``err_<measure>`` columns of
        ``docs/results-schema.md``."""
        rows = []
        for i in range(len(self)):
            row = {
                "iteration": int(self.iteration[i]),
                "elapsed": float(self.elapsed[i]),
                "objective": float(self.objective[i]),
                "violation": float(self.violation[i]),
            }
            row.update({MEASURES[k].column: float(v[i]) for k, v in self.errors.items()})
            row.update({k: float(v[i]) for k, v in self.extra.items()})
            rows.append(row)
        return rows


class Recorder:
    """Collects iterates cheaply during a solve; :func:`nlpik.solvers.solve`
    turns them into a History.

    Back ends call :meth:`record` once per iteration (the start point as iteration 0 is welcome).
    Goal errors are computed after the solve, so recording costs a copy, not an FK evaluation.
    What it holds, read by :func:`~nlpik.solvers.solve`: ``xs`` (iterates), ``times`` [s since
    ``t0``], ``fs`` (objectives) and ``extra`` (back-end series of the same length).  A wrapper
    runs an inner solve on a :meth:`child` and merges it with :meth:`extend`.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.xs: list[np.ndarray] = []
        self.times: list[float] = []
        self.fs: list[float] = []
        self.extra: dict[str, list[float]] = {}

    def record(self, x, f: float, **extra: float) -> None:
        """Note iterate ``x`` with objective ``f`` (and named extra values) at the current time."""
        if not self.enabled:
            return
        self.times.append(time.perf_counter() - self.t0)
        self.xs.append(np.array(x, dtype=float).ravel())
        self.fs.append(float(f))
        for k, v in extra.items():
            self.extra.setdefault(k, [np.nan] * (len(self.fs) - 1)).append(float(v))
        for series in self.extra.values():
            if len(series) < len(self.fs):
                series.append(np.nan)

    def elapsed(self) -> float:
        """Seconds since the recorder (the solve) started."""
        return time.perf_counter() - self.t0

    def child(self) -> Recorder:
        """An empty recorder on this one's clock, for an inner solve (merge it with
        :meth:`extend`)."""
        rec = Recorder(enabled=self.enabled)
        rec.t0 = self.t0
        return rec

    def extend(self, other: Recorder, **series: float) -> None:
        """Append ``other``'s iterates (recorded on this clock, see :meth:`child`), with each of
        ``series`` as a constant extra series over them (a restart's number, say)."""
        n0, m = len(self.fs), len(other.fs)
        self.xs += other.xs
        self.times += other.times
        self.fs += other.fs
        for k in set(self.extra) | set(other.extra) | set(series):
            column = self.extra.setdefault(k, [np.nan] * n0)
            column += (
                [float(series[k])] * m if k in series else list(other.extra.get(k, [np.nan] * m))
            )


@dataclass
class RawResult:
    """What a back end's ``run`` returns before nlpik judges it."""

    q: np.ndarray
    status: Status  # the back end's own reason, mapped (SUCCESS means "it says it converged")
    raw_status: str
    iterations: int = 0
    n_f: int = 0
    n_grad: int = 0
    message: str = ""
    #: Timed parts the back end reports itself ({part: {"n", "t" [s], "eval"}}; nlpsol's stats).
    eval_stats: dict | None = None
    #: f(q) if the back end evaluated it at the q it returns (else the judge evaluates it).
    objective: float | None = None


@dataclass
class SolveResult:
    """The outcome of :func:`nlpik.solvers.solve`.

    ``success`` and ``status`` come from recomputed FK against the goal tolerances and from the
    limits and constraints, never from the back end's flag (kept in ``raw_status``).
    Times in seconds: ``setup_time`` (building/compiling the back end for this problem, once),
    ``solve_time`` (this solve, failures included).
    """

    solver: str
    q: np.ndarray
    status: Status
    success: bool
    raw_status: str
    message: str
    iterations: int
    n_f: int
    n_grad: int
    solve_time: float
    setup_time: float
    objective: float
    goal_errors: list[dict[str, float]]
    violations: dict[str, float]
    history: History
    settings: dict = field(default_factory=dict)
    #: Seconds of ``solve_time`` spent in CasADi function evaluations (the rest: the back end's
    #: own work); NaN when no solve ran.
    eval_time: float = float("nan")
    #: The timed parts: {part: {"n": calls, "t": seconds, "eval": is an evaluation}}
    #: (:mod:`nlpik.solvers.eval_timing`).
    eval_stats: dict = field(default_factory=dict)

    def max_error(self, measure: str) -> float:
        """Largest error of one measure over the goals (NaN when no goal has it)."""
        vals = [e[measure] for e in self.goal_errors if measure in e]
        return float(max(vals)) if vals else float("nan")

    def summary(self) -> dict:
        """A flat, JSON-ready dict (what ``nlpik solve --json`` prints)."""
        return {
            "solver": self.solver,
            "status": self.status.value,
            "success": self.success,
            "raw_status": self.raw_status,
            "message": self.message,
            "iterations": self.iterations,
            "n_f": self.n_f,
            "n_grad": self.n_grad,
            "solve_time": self.solve_time,
            "setup_time": self.setup_time,
            "eval_time": self.eval_time,
            "objective": self.objective,
            "goal_errors": self.goal_errors,
            "violations": self.violations,
            "q": self.q.tolist(),
        }
