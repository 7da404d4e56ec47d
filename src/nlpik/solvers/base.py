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
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError, choices, did_you_mean
from nlpik.figure.figure import all_finite
from nlpik.problem.problem import Problem
from nlpik.solvers.eval_timing import EvalTimer, buffered_in, eval_time, merge
from nlpik.solvers.result import History, RawResult, Recorder, SolveResult, Status
from nlpik.solvers.takes import ROWS, Demands, Takes, unmet  # noqa: F401  (ROWS, Takes: re-exported)

#: Settings every back end accepts.
COMMON_SETTINGS: dict[str, Any] = {
    "max_iter": 200,  # iteration cap
    "time_limit": None,  # wall-clock limit [s] per solve, None for none
    "tol": 1e-10,  # the back end's own convergence tolerance (objective/step scale)
    "history": True,  # record per-iteration history
    "history_q": False,  # also keep each iterate's joint vector in History.q
    "strict": False,  # raise instead of returning an ERROR status
    # time every CasADi evaluation of a back end with its own loop (eval_timing)
    "time_evals": False,
}
#: What each common setting means (``nlpik solvers NAME`` prints it).
COMMON_SETTING_HELP: dict[str, str] = {
    "max_iter": (
        "iteration cap; the back end stops there (status max_iter when the goals are not met)"
    ),
    "time_limit": (
        "wall-clock limit of the whole solve [s] (every attempt of a wrapper); null for none"
    ),
    "tol": (
        "the back end's own convergence tolerance (on f or the step); success is judged apart, on "
        "FK"
    ),
    "history": "record every iterate (objective, goal errors, violations) in the result's history",
    "history_q": (
        "also keep each iterate's joint vector in the history (History.q), for replaying a solve"
    ),
    "strict": "raise instead of returning an ERROR result when the back end fails",
    "time_evals": (
        "time each CasADi function evaluation (about 0.3 µs per call on top of its 1-10 µs) to "
        "split the solve time into evaluations and the back end's own work; back ends on CasADi's "
        "nlpsol (IPOPT, SQP, fatrop) report theirs in any case"
    ),
}


class Solver(ABC):
    """Base class of back ends.  Subclasses set ``name``, ``description``, ``settings``, what they
    take (``takes``; :func:`solve` refuses the rest) and implement :meth:`run` (and usually
    :meth:`prepare`)."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    family: ClassVar[str] = ""  # "nlp", "nlopt", "paper", "baseline", "wrapper"
    #: Own settings and their defaults (beside COMMON_SETTINGS).
    settings: ClassVar[dict[str, Any]] = {}
    #: What each own setting means (subclasses add to their bases'; see :func:`setting_rows`).
    setting_help: ClassVar[dict[str, str]] = {}
    #: Old setting names still accepted, and the setting each now is (``resolve_settings`` maps
    #: them).
    aliases: ClassVar[dict[str, str]] = {}
    #: Settings whose value is one of a few: setting -> the valid values (checked by
    #: ``resolve_settings``, with the closest name offered for a misspelt one; a config may give
    #: any of them even where the default is of another type, as the fast path's compile).
    setting_choices: ClassVar[dict[str, tuple]] = {}
    #: What it takes (every goal kind, every constraint row unless it says otherwise).
    takes: ClassVar[Takes] = Takes()
    #: Common settings it has no use for, each with why: given explicitly, they are refused
    #: (:func:`resolve_settings`), never silently ignored.
    ignores: ClassVar[dict[str, str]] = {}
    #: What ends a solve, in words: the criteria and the ``raw_status`` each gives
    #: (``nlpik solvers NAME`` prints it).
    stops: ClassVar[str] = ""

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
    def run(
        self,
        problem: Problem,
        prepared: Any,
        q0: np.ndarray,
        p: np.ndarray,
        settings: dict,
        recorder: Recorder,
    ) -> RawResult:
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
        raise SolverError(
            f"unknown solver {name!r}{did_you_mean(name, names)}; valid solvers: "
            f"{choices(names, limit=60)}"
        )
    return _REGISTRY[name]


def available_solvers() -> list[dict]:
    """Name, family, description, availability and reason, for ``nlpik solvers``."""
    out = []
    for name in solver_names():
        cls = _REGISTRY[name]
        ok, why = cls.available()
        out.append(
            {
                "name": name,
                "family": cls.family,
                "description": cls.description,
                "available": ok,
                "reason": why,
                "constraints": cls.takes.rows == "all",
            }
        )
    return out


def setting_rows(cls: type[Solver]) -> list[dict]:
    """Every setting of back end ``cls``: ``key``, ``default``, ``meaning`` and ``origin``
    (``common`` for :data:`COMMON_SETTINGS`, ``common, own default`` where the back end sets its own
    default of one, else ``own``), common ones first."""
    meaning = dict(COMMON_SETTING_HELP)
    for base in reversed(cls.__mro__):
        meaning.update(getattr(base, "setting_help", {}) or {})
    defaults = {
        k: v for k, v in {**COMMON_SETTINGS, **cls.settings}.items() if k not in cls.ignores
    }

    def origin(k: str) -> str:
        if k not in COMMON_SETTINGS:
            return "own"
        return (
            "common, own default"
            if k in cls.settings and cls.settings[k] != COMMON_SETTINGS[k]
            else "common"
        )

    return [
        {"key": k, "default": v, "meaning": meaning.get(k, ""), "origin": origin(k)}
        for k, v in defaults.items()
    ]


def canonical_settings(cls: type[Solver], settings: dict | None) -> dict:
    """``settings`` with old names (:attr:`Solver.aliases`) replaced by the current ones; giving
    both an old name and its new one with different values is an error."""
    out = dict(settings or {})
    for old, new in cls.aliases.items():
        if old in out:
            value = out.pop(old)
            if new in out and out[new] != value:
                raise SolverError(
                    f"solver {cls.name!r}: {old!r} is another name for {new!r}; give one of them "
                    f"(got {old}={value!r} and {new}={out[new]!r})"
                )
            out[new] = value
    return out


def resolve_settings(cls: type[Solver], settings: dict | None) -> dict:
    """COMMON_SETTINGS + the back end's defaults + ``settings``; unknown keys are an error."""
    merged = {**COMMON_SETTINGS, **cls.settings}
    for k, v in canonical_settings(cls, settings).items():
        if k in cls.ignores and v != COMMON_SETTINGS.get(k):  # its default asks nothing of it
            raise SolverError(f"solver {cls.name!r} does not take {k!r}: {cls.ignores[k]}")
        if k not in merged:
            raise SolverError(
                f"solver {cls.name!r}: unknown setting {k!r}{did_you_mean(k, merged)}; "
                f"valid: {choices(sorted(merged), limit=60)}"
            )
        merged[k] = v
    for k, valid in cls.setting_choices.items():
        if merged.get(k) not in valid:
            shown = [v for v in valid if v is not None]
            raise SolverError(
                f"solver {cls.name!r}: unknown {k} "
                f"{merged.get(k)!r}{did_you_mean(merged.get(k), shown)}; valid: {choices(valid)}"
            )
    if not (isinstance(merged["max_iter"], (int, np.integer)) and merged["max_iter"] >= 0):
        raise SolverError(
            f"solver {cls.name!r}: max_iter must be an integer >= 0; got {merged['max_iter']!r}"
        )
    tl = merged["time_limit"]
    if tl is not None and not (isinstance(tl, (int, float)) and tl > 0):
        raise SolverError(
            f"solver {cls.name!r}: time_limit must be a positive number of seconds or None; got "
            f"{tl!r}"
        )
    return merged


def refusal(backend: Solver, settings: dict, demands: Demands) -> str | None:
    """Why ``backend`` (with resolved ``settings``) does not take a problem of ``demands`` — what
    it takes, what the problem has, and the back ends that take it — or None when it does."""
    decider, takes = backend.capabilities(settings)
    missing = unmet(takes, demands)
    if missing is None:
        return None
    what, has = missing
    who = repr(backend.name) + (f" (inner {decider!r})" if decider != backend.name else "")
    return (
        f"solver {who} takes {what}; this problem has {has}. "
        f"Use one that takes this problem: {choices(takers(demands), limit=60)}"
    )


class Refused(SolverError):
    """A back end does not take a problem (:func:`check_takes`); :func:`solve` returns
    ``REFUSED``."""


def check_takes(backend: Solver, problem: Problem, settings: dict) -> None:
    """Raise :class:`Refused` (a :class:`SolverError`) if ``backend`` (with ``settings``) does not
    take ``problem``: a goal kind outside its ``goal_kinds``, hard goals or linear rows it does not
    handle; the message names what it takes and the back ends that take this problem."""
    why = refusal(backend, settings, Demands.of(problem))
    if why is not None:
        raise Refused(why)


def takers(demands: Demands) -> list[str]:
    """Registered back ends that take a problem of ``demands`` at their default settings."""
    out = []
    for name in solver_names():
        cls = _REGISTRY[name]
        try:
            _, takes = cls().capabilities(resolve_settings(cls, None))
        except SolverError:  # a wrapper whose default inner is unavailable: not a candidate
            continue
        if unmet(takes, demands) is None:
            out.append(name)
    return out


#: The goal precision the NLP back ends' default tolerances are meant for: the default position
#: tolerance [m] (orientation's 1e-2 rad is looser).
REFERENCE_PRECISION = 1e-3


def goal_precision(problem: Problem) -> float:
    """The tightest success tolerance of a measure the problem's soft goals report
    (:meth:`~nlpik.goals.base.Goal.errors` at the rest pose names them); inf without one."""

    def scan() -> float:
        measures = {m for e in problem.goal_errors(problem.figure.rest) for m in e}
        return min((problem.tolerances[m] for m in measures), default=float("inf"))

    return problem.cache.prepared(("goal_precision",), scan)


def scaled_tol(problem: Problem, tol: float, power: int = 1) -> float:
    """A back end's own tolerance ``tol``, tightened for goals asked for more precisely than
    :data:`REFERENCE_PRECISION`: ``tol · (precision / reference)**power`` (never loosened).
    ``power`` says how the back end's criterion scales with the goals' errors (1: a gradient of
    f = |r|², 2: f itself)."""
    s = min(1.0, goal_precision(problem) / REFERENCE_PRECISION)
    return float(tol) * s**power


def freeze(v):
    """``v`` with dicts and lists turned into (sorted) tuples: hashable, for cache keys."""
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    if isinstance(v, dict):
        return tuple(sorted((k, freeze(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(freeze(x) for x in v)
    return v


def solve(
    problem: Problem,
    solver: str = "auto",
    settings: dict | None = None,
    q0: np.ndarray | None = None,
    p: np.ndarray | None = None,
) -> SolveResult:
    """Solve ``problem`` with back end ``solver`` (default ``auto``: the compiled fast path for soft
    goals and limits, IPOPT with restarts otherwise) from ``q0`` (default: the rest pose) for
    parameters ``p`` (default: the goals it was built with; see :meth:`Problem.pack`).

    A back end that does not take the problem (:func:`check_takes`) returns a ``REFUSED`` result,
    one that raises an ``ERROR`` result, each with the message, unless ``settings["strict"]`` is
    true.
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
        raise SolverError(
            f"p must have {problem.p0.size} entries for this problem; got shape {p.shape}"
        )
    if not all_finite(p):
        raise SolverError("p (goal targets and weights) has non-finite entries")
    backend = cls()
    prep_key = backend.prepare_key(st)
    try:  # most back ends' keys are hashable already
        hash(prep_key)
    except TypeError:
        prep_key = freeze(prep_key)
    key = (solver, prep_key)
    t_setup = time.perf_counter()
    setup_time: float | None = None
    raw: RawResult
    recorder = None

    def prepare():
        check_takes(backend, problem, st)
        return backend.prepare(problem, st)

    # times the problem's evaluations (eval_timing)
    timer = EvalTimer() if st["time_evals"] else None
    try:
        prepared = problem.cache.prepared(key, prepare)
        setup_time = time.perf_counter() - t_setup
        recorder = Recorder(enabled=bool(st["history"]))  # its clock is the solve's
        if timer is None:
            raw = backend.run(problem, prepared, q0, p, st, recorder)
        else:
            with timer:
                timer.wrap_all([*problem.cache.functions().items(), *buffered_in(prepared)])
                problem.cache.timer = timer
                try:
                    raw = backend.run(problem, prepared, q0, p, st, recorder)
                finally:
                    problem.cache.timer = None
        solve_time = recorder.elapsed()
    except Exception as exc:  # a failing back end marks its own result
        if st["strict"]:
            raise
        if setup_time is None:  # refused or prepare failed: setup took the time, no solve ran
            setup_time, solve_time = time.perf_counter() - t_setup, float("nan")
        else:
            solve_time = recorder.elapsed()
        if recorder is None:
            recorder = Recorder(enabled=False)
        # No answer came back: q is NaN, so no goal errors or violations are credited to the start
        # pose.  The message's first line names the exception even when its text is empty.
        first = f"{type(exc).__name__}: {exc}" if str(exc).strip() else type(exc).__name__
        if isinstance(exc, Refused):  # not a failure of the back end: it was never asked to run
            raw = RawResult(
                np.full(problem.dof, np.nan), Status.REFUSED, "refused", message=str(exc)
            )
        else:
            raw = RawResult(
                np.full(problem.dof, np.nan),
                Status.ERROR,
                type(exc).__name__,
                message=f"{first}\n{traceback.format_exc(limit=3)}",
            )
    stats = merge(raw.eval_stats, None if timer is None else timer.result())
    return judge(problem, solver, raw, p, st, recorder, setup_time, solve_time, stats)


def judge(
    problem: Problem,
    solver: str,
    raw: RawResult,
    p: np.ndarray,
    st: dict,
    recorder: Recorder,
    setup_time: float,
    solve_time: float,
    eval_stats: dict | None = None,
) -> SolveResult:
    """Turn a back end's RawResult into a SolveResult judged on recomputed FK and constraints;
    ``eval_stats`` are the solve's timed parts (:mod:`~nlpik.solvers.eval_timing`)."""
    q = np.asarray(raw.q, dtype=float).ravel()
    if q.shape != (problem.dof,) or not all_finite(q):
        q_ok = False
        q = np.full(problem.dof, np.nan) if q.shape != (problem.dof,) else q
    else:
        q_ok = True
    if q_ok:
        errors, viol, success = problem.assess(q, p, checked=True)  # q checked just above
        objective = (
            float(problem.fast("f_fn")(q, p)[0].item()) if raw.objective is None else raw.objective
        )
    else:
        errors, viol, success, objective = (
            [],
            {"bounds": np.nan, "linear": np.nan, "hard": np.nan},
            False,
            np.nan,
        )
    message = raw.message
    if success:
        status = Status.SUCCESS
    elif (
        raw.status == Status.SUCCESS
    ):  # the back end says it converged; recomputed FK says otherwise
        status = Status.LOCAL_MINIMUM
        why = (
            unmet_goals(problem, p, errors, viol) if q_ok else "it returned no finite joint vector"
        )
        message = (
            f"the back end reported success ({raw.raw_status}) but the goals are not met: {why}"
            + (
                f"; back end: {raw.message}"
                if raw.message and raw.message != raw.raw_status
                else ""
            )
        )
    else:
        status = raw.status
    tl = st.get("time_limit")
    if not success and tl is not None and solve_time > tl and status != Status.ERROR:
        status = Status.TIME_LIMIT
    return SolveResult(
        solver=solver,
        q=q,
        status=status,
        success=success,
        raw_status=raw.raw_status,
        message=message,
        iterations=int(raw.iterations),
        n_f=int(raw.n_f),
        n_grad=int(raw.n_grad),
        solve_time=solve_time,
        setup_time=setup_time,
        objective=objective,
        goal_errors=errors,
        violations=viol,
        history=_history(problem, recorder, p, bool(st.get("history_q"))),
        settings=dict(st),
        eval_time=eval_time(eval_stats) if eval_stats and np.isfinite(solve_time) else float("nan"),
        eval_stats=dict(eval_stats or {}),
    )


def unmet_goals(problem: Problem, p: np.ndarray, errors: list[dict], viol: dict) -> str:
    """What keeps a solve from success, in words: each goal error above its tolerance and each
    violation above the constraint tolerance (``errors`` and ``viol`` from
    :meth:`Problem.assess`)."""
    tol = problem.tolerances
    out = [
        f"{goal.name} {m} error {v:.3g} > {tol[m]:g}"
        for (goal, _), e in zip(problem.goals_at(p), errors, strict=False)
        for m, v in e.items()
        if m in tol and not v <= tol[m]
    ]
    out += [
        f"{k} violation {v:.3g} > {tol['constraint']:g}"
        for k, v in viol.items()
        if not v <= tol["constraint"]
    ]
    return ", ".join(out) or "no error above its tolerance (judged unsuccessful)"


def _history(problem: Problem, rec: Recorder, p: np.ndarray, keep_q: bool = False) -> History:
    """Goal errors and violations of every recorded iterate, computed after the solve (and the
    iterates themselves as ``q`` when ``keep_q``)."""
    if not rec.xs:
        return History()
    X = np.array(rec.xs, dtype=float).reshape(len(rec.xs), -1)
    n = X.shape[0]
    errors: dict[str, np.ndarray] = {}
    viol = np.full(n, np.nan)
    ok = np.isfinite(X).all(axis=1) & (X.shape[1] == problem.dof)
    if ok.any():
        at = np.flatnonzero(ok)
        for errs in problem.goal_errors_many(X[at], p):
            for k, vals in errs.items():
                arr = errors.setdefault(k, np.full(n, np.nan))
                arr[at] = np.fmax(arr[at], vals)  # the largest over the goals of each measure
        viol[at] = np.max(list(problem.violations_many(X[at], p).values()), axis=0)
    return History(
        iteration=np.arange(n),
        elapsed=np.array(rec.times),
        objective=np.array(rec.fs),
        violation=viol,
        errors=errors,
        extra={k: np.array(v) for k, v in rec.extra.items()},
        q=np.array(rec.xs) if keep_q else None,
    )
