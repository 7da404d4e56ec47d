"""The back-end contract, the registry, and :func:`solve`.

A back end is a :class:`Solver` subclass registered under a name.  It declares its own settings
with defaults and what it takes (one :class:`Takes`); :func:`solve` validates the settings,
refuses a problem the back end does not take (:func:`check_takes`, one check for every back end),
prepares the back end once per problem (timed as setup, kept in the problem's
:class:`~nlpik.problem.ProblemCache`), runs it from a start point with a
:class:`~nlpik.solvers.result.Recorder`, and judges the outcome itself by recomputing FK.
"""

from __future__ import annotations

import time
import traceback
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError, choices
from nlpik.problem.problem import Problem
from nlpik.solvers.result import History, RawResult, Recorder, SolveResult, Status

#: Settings every back end accepts.
COMMON_SETTINGS: dict[str, Any] = {
    "max_iter": 200,  # iteration cap
    "time_limit": None,  # wall-clock limit [s] per solve, None for none
    "tol": 1e-10,  # the back end's own convergence tolerance (objective/step scale)
    "history": True,  # record per-iteration history
    "history_q": False,  # also keep each iterate's joint vector in History.q
    "strict": False,  # raise instead of returning an ERROR status
}


#: What constraint rows a back end takes beside the joint limits (which every back end takes).
ROWS: dict[str, str] = {
    "all": "hard goals and linear rows, equalities and inequalities",
    "linear": "linear rows (equalities and inequalities), no hard goals",
    "inequality": "inequality rows only (hard goals or linear), no equalities",
    "none": "joint limits only: no hard goals, no linear rows",
}


@dataclass(frozen=True)
class Takes:
    """What a back end takes: soft ``goal_kinds`` (None: every kind) and constraint ``rows`` (a
    key of :data:`ROWS`)."""

    goal_kinds: tuple[str, ...] | None = None
    rows: str = "all"

    def __post_init__(self) -> None:
        if self.rows not in ROWS:
            raise SolverError(f"Takes.rows must be one of {choices(ROWS)}; got {self.rows!r}")

    def describe(self) -> str:
        """What it takes, in words (``nlpik solvers``, refusals)."""
        kinds = f"goal kinds {choices(self.goal_kinds)} only; " if self.goal_kinds is not None else ""
        return kinds + ROWS[self.rows]


class Solver(ABC):
    """Base class of back ends.  Subclasses set ``name``, ``description``, ``settings``, what they
    take (``takes``; :func:`solve` refuses the rest) and implement :meth:`run` (and usually
    :meth:`prepare`)."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    family: ClassVar[str] = ""  # "nlp", "nlopt", "paper", "baseline", "wrapper"
    #: Own settings and their defaults (beside COMMON_SETTINGS).
    settings: ClassVar[dict[str, Any]] = {}
    #: What it takes (every goal kind, every constraint row unless it says otherwise).
    takes: ClassVar[Takes] = Takes()

    @classmethod
    def available(cls) -> tuple[bool, str]:
        """(usable here, reason if not)."""
        return True, ""

    def capabilities(self, settings: dict) -> tuple[str, Takes]:
        """(name, what it takes) of the back end that decides what this one takes with
        ``settings``: its own (a wrapper answers with its inner back end's)."""
        return self.name, self.takes

    def prepare(self, problem: Problem, settings: dict) -> Any:
        """Build whatever can be reused across solves of ``problem`` (compiled solvers, buffers)."""
        return None

    def prepare_key(self, settings: dict) -> tuple:
        """Settings that change what :meth:`prepare` builds (part of its cache key)."""
        return ()

    @abstractmethod
    def run(self, problem: Problem, prepared: Any, q0: np.ndarray, p: np.ndarray,
            settings: dict, recorder: Recorder) -> RawResult:
        """Solve from ``q0`` with parameters ``p``; honour max_iter and time_limit."""


_REGISTRY: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator: make a back end available by its ``name``."""
    if not cls.name:
        raise SolverError(f"{cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def solver_names() -> list[str]:
    """Every registered back end's name."""
    return list(_REGISTRY)


def get_solver(name: str) -> type[Solver]:
    """The back end class registered as ``name``; the error lists the valid names."""
    names = solver_names()
    if name not in _REGISTRY:
        raise SolverError(f"unknown solver {name!r}; valid solvers: {choices(names, limit=60)}")
    return _REGISTRY[name]


def available_solvers() -> list[dict]:
    """Name, family, description, availability and reason, for ``nlpik solvers``."""
    out = []
    for name in solver_names():
        cls = _REGISTRY[name]
        ok, why = cls.available()
        out.append({"name": name, "family": cls.family, "description": cls.description,
                    "available": ok, "reason": why, "constraints": cls.takes.rows == "all"})
    return out


def resolve_settings(cls: type[Solver], settings: dict | None) -> dict:
    """COMMON_SETTINGS + the back end's defaults + ``settings``; unknown keys are an error."""
    merged = {**COMMON_SETTINGS, **cls.settings}
    for k, v in (settings or {}).items():
        if k not in merged:
            raise SolverError(f"solver {cls.name!r}: unknown setting {k!r}; valid: {choices(sorted(merged), limit=60)}")
        merged[k] = v
    if not (isinstance(merged["max_iter"], (int, np.integer)) and merged["max_iter"] >= 0):
        raise SolverError(f"solver {cls.name!r}: max_iter must be an integer >= 0; got {merged['max_iter']!r}")
    tl = merged["time_limit"]
    if tl is not None and not (isinstance(tl, (int, float)) and tl > 0):
        raise SolverError(f"solver {cls.name!r}: time_limit must be a positive number of seconds or None; got {tl!r}")
    return merged


def _unmet(takes: Takes, problem: Problem) -> tuple[str, str] | None:
    """(what a back end that takes ``takes`` takes, what of ``problem`` it does not), or None when
    it takes ``problem``."""
    kinds = takes.goal_kinds
    if kinds is not None:
        bad = [g.name for g in problem.goals if g.kind not in kinds]
        if bad:
            return f"goal kinds {choices(kinds)} only", f"goals of other kinds {bad}"
    if takes.rows == "all" or not problem.has_constraints:
        return None
    if takes.rows == "inequality":
        eq = np.flatnonzero(np.isfinite(problem.lbg) & (problem.lbg == problem.ubg))
        if eq.size:
            return "inequality constraints only", f"{eq.size} equality rows ({_row_names(problem, eq)})"
        return None
    linear = takes.rows == "linear"
    has = []
    if problem.hard_goals:
        has.append(f"hard goals {[g.name for g in problem.hard_goals]}")
    if problem.linear is not None and problem.linear.m and not linear:
        has.append(f"{problem.linear.m} linear constraint rows")
    if not has:
        return None
    return "soft goals and joint limits" + (" and linear constraints" if linear else "") + " only", " and ".join(has)


def _row_names(problem: Problem, rows: np.ndarray) -> str:
    """Which hard goal or linear row each constraint row belongs to, for messages."""
    names = []
    lin = problem.linear_rows
    for r in rows:
        name = f"row {r}"
        for b in problem.blocks:
            if b.g_slice is not None and b.g_slice.start <= r < b.g_slice.stop:
                name = f"hard {b.goal.name}"
        if problem.linear is not None and lin.start <= r < lin.stop:
            name = f"linear {problem.linear.names[r - lin.start]!r}"
        if name not in names:
            names.append(name)
    return ", ".join(names)


def check_takes(backend: Solver, problem: Problem, settings: dict) -> None:
    """Raise :class:`SolverError` if ``backend`` (with ``settings``) does not take ``problem``: a
    goal kind outside its ``goal_kinds``, hard goals or linear rows it does not handle; the
    message names what it takes and the back ends that take this problem."""
    decider, takes = backend.capabilities(settings)
    unmet = _unmet(takes, problem)
    if unmet is None:
        return
    what, has = unmet
    who = repr(backend.name) + (f" (inner {decider!r})" if decider != backend.name else "")
    raise SolverError(f"solver {who} takes {what}; this problem has {has}. "
                      f"Use one that takes this problem: {choices(_takers(problem), limit=60)}")


def _takers(problem: Problem) -> list[str]:
    """Registered back ends that take ``problem`` at their default settings."""
    out = []
    for name in solver_names():
        cls = _REGISTRY[name]
        try:
            _, takes = cls().capabilities(resolve_settings(cls, None))
        except SolverError:  # a wrapper whose default inner is unavailable: not a candidate
            continue
        if _unmet(takes, problem) is None:
            out.append(name)
    return out


def freeze(v):
    """``v`` with dicts and lists turned into (sorted) tuples: hashable, for cache keys."""
    if isinstance(v, dict):
        return tuple(sorted((k, freeze(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(freeze(x) for x in v)
    return v


def solve(problem: Problem, solver: str = "ipopt", settings: dict | None = None,
          q0: np.ndarray | None = None, p: np.ndarray | None = None) -> SolveResult:
    """Solve ``problem`` with back end ``solver`` from ``q0`` (default: the rest pose) for parameters
    ``p`` (default: the goals it was built with; see :meth:`Problem.pack`).

    A back end that does not take the problem (:func:`check_takes`) or that raises returns an
    ``ERROR`` result with the message, unless ``settings["strict"]`` is true.
    """
    cls = get_solver(solver)
    ok, why = cls.available()
    if not ok:
        raise SolverError(f"solver {solver!r} is not available here: {why}")
    st = resolve_settings(cls, settings)
    fig = problem.figure
    q0 = fig.rest.copy() if q0 is None else fig.check_q(q0, "q0").astype(float).copy()
    p = problem.p0 if p is None else np.asarray(p, dtype=float)
    if p.shape != problem.p0.shape:
        raise SolverError(f"p must have {problem.p0.size} entries for this problem; got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise SolverError("p (goal targets and weights) has non-finite entries")
    backend = cls()
    key = (solver, freeze(backend.prepare_key(st)))
    t_setup = time.perf_counter()
    setup_time: float | None = None
    raw: RawResult
    recorder = Recorder(enabled=bool(st["history"]))

    def prepare():
        check_takes(backend, problem, st)
        return backend.prepare(problem, st)

    try:
        prepared = problem.cache.prepared(key, prepare)
        setup_time = time.perf_counter() - t_setup
        recorder = Recorder(enabled=bool(st["history"]))  # its clock is the solve's
        raw = backend.run(problem, prepared, q0, p, st, recorder)
        solve_time = recorder.elapsed()
    except Exception as exc:  # a failing back end marks its own result
        if st["strict"]:
            raise
        if setup_time is None:  # refused or prepare failed: setup took the time, no solve ran
            setup_time, solve_time = time.perf_counter() - t_setup, float("nan")
        else:
            solve_time = recorder.elapsed()
        # No answer came back: q is NaN, so no goal errors or violations are credited to the start
        # pose.  The message's first line names the exception even when its text is empty.
        first = f"{type(exc).__name__}: {exc}" if str(exc).strip() else type(exc).__name__
        raw = RawResult(np.full(problem.dof, np.nan), Status.ERROR, type(exc).__name__,
                        message=f"{first}\n{traceback.format_exc(limit=3)}")
    return judge(problem, solver, raw, p, st, recorder, setup_time, solve_time)


def judge(problem: Problem, solver: str, raw: RawResult, p: np.ndarray, st: dict, recorder: Recorder,
          setup_time: float, solve_time: float) -> SolveResult:
    """Turn a back end's RawResult into a SolveResult judged on recomputed FK and constraints."""
    q = np.asarray(raw.q, dtype=float).ravel()
    if q.shape != (problem.dof,) or not np.all(np.isfinite(q)):
        q_ok = False
        q = np.full(problem.dof, np.nan) if q.shape != (problem.dof,) else q
    else:
        q_ok = True
    if q_ok:
        errors, viol, success = problem.assess(q, p)
        objective = float(problem.fast("f_fn")(q, p)[0].item())
    else:
        errors, viol, success, objective = [], {"bounds": np.nan, "linear": np.nan, "hard": np.nan}, False, np.nan
    if success:
        status = Status.SUCCESS
    elif raw.status == Status.SUCCESS:
        status = Status.LOCAL_MINIMUM
    else:
        status = raw.status
    tl = st.get("time_limit")
    if not success and tl is not None and solve_time > tl and status != Status.ERROR:
        status = Status.TIME_LIMIT
    return SolveResult(
        solver=solver, q=q, status=status, success=success, raw_status=raw.raw_status, message=raw.message,
        iterations=int(raw.iterations), n_f=int(raw.n_f), n_grad=int(raw.n_grad), solve_time=solve_time,
        setup_time=setup_time, objective=objective, goal_errors=errors, violations=viol,
        history=_history(problem, recorder, p, bool(st.get("history_q"))),
        settings={k: v for k, v in st.items()},
    )


def _history(problem: Problem, rec: Recorder, p: np.ndarray, keep_q: bool = False) -> History:
    """Goal errors and violations of every recorded iterate, computed after the solve (and the
    iterates themselves as ``q`` when ``keep_q``)."""
    if not rec.xs:
        return History()
    n = len(rec.xs)
    errors: dict[str, np.ndarray] = {}
    viol = np.full(n, np.nan)
    for i, x in enumerate(rec.xs):
        if not np.all(np.isfinite(x)):
            continue
        errs, v, _ = problem.assess(x, p)
        for e in errs:
            for k, val in e.items():
                arr = errors.setdefault(k, np.full(n, np.nan))
                arr[i] = val if np.isnan(arr[i]) else max(arr[i], val)
        viol[i] = max(v.values())
    return History(
        iteration=np.arange(n),
        elapsed=np.array(rec.times),
        objective=np.array(rec.fs),
        violation=viol,
        errors=errors,
        extra={k: np.array(v) for k, v in rec.extra.items()},
        q=np.array(rec.xs) if keep_q else None,
    )
