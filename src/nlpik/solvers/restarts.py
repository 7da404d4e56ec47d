"""``restarts``: random restarts around any back end, in the style of TRAC-IK (Beeson & Ames 2015).

Runs the ``inner`` back end from q0, then from seeded random joint vectors within the limits
(:meth:`~nlpik.figure.figure.Figure.random_q`; unlimited axes ±π), until an attempt succeeds —
judged as :func:`~nlpik.solvers.solve` judges, by :meth:`~nlpik.problem.builder.Problem.success`
on recomputed FK — or the solve's ``time_limit`` [s] (the wall-clock budget of all attempts, as
it is the limit of the whole solve for every back end; ``budget`` is an old name for it),
``max_iter`` (inner iterations over all attempts) or ``max_restarts`` runs out — or, when the
goals cannot be met, as a local minimum (:mod:`~nlpik.solvers.multistart`: inner solves that
converge by their own test with the goals unmet are stationary endings).  The best attempt is
returned (a success, else the lowest objective).

The inner back end is prepared once per problem (its own prepare cache, kept in this one's) and
run directly through its ``run`` — no nested :func:`solve`, so no judging overhead per attempt.
What ``restarts`` takes (goal kinds, constraints) is what its inner back end takes.
Each attempt gets the remaining time as its time limit (back ends that fix their time limit
when prepared, such as IPOPT, keep the one they were prepared with: ``time_limit`` or the inner
``time_limit`` if smaller).  The history holds every attempt's iterates, with extra series
``restart`` (attempt number, 0 = from q0); ``message`` reports the attempt count.
``max_iter`` caps the inner iterations summed over the attempts (back ends that fix their
iteration cap when prepared, such as IPOPT, apply only ``inner_settings.max_iter`` per attempt).
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError
from nlpik.solvers import multistart
from nlpik.solvers.base import Solver, Takes, freeze, get_solver, register, resolve_settings
from nlpik.solvers.eval_timing import merge
from nlpik.solvers.result import RawResult, Recorder, Status


@register
class RestartsSolver(Solver):
    """Seeded random restarts of an inner back end until success or the budget runs out."""

    name = "restarts"
    description = (
        "TRAC-IK style random restarts of an inner back end (default dls) within a time budget"
    )
    family = "wrapper"
    stops = (
        "an attempt the judge accepts (raw 'success'), a local minimum (inner solves converged "
        "with the goals unmet: raw 'local_minimum'), max_restarts, max_iter, time_limit"
    )
    ignores: ClassVar[dict[str, str]] = {
        "tol": "the inner back end's tolerance goes in inner_settings (inner_settings.tol)"
    }
    # the default inner's (dls); what it takes is its inner's: capabilities()
    takes = Takes(rows="none")
    settings: ClassVar[dict[str, Any]] = {
        "inner": "dls",  # the back end to restart
        "inner_settings": {},  # its settings
        "max_restarts": 100,  # random starts after the first attempt
        "seed": 0,  # seed of the random starts
        # max_iter caps the inner iterations summed over all attempts (each attempt is also
        # capped by inner_settings.max_iter); by default time_limit or max_restarts ends the search.
        "max_iter": 1_000_000,
        **multistart.SETTINGS,  # when the search stops as a local minimum
    }
    #: ``budget`` was the wall-clock budget of all attempts beside ``time_limit``: one setting now.
    aliases: ClassVar[dict[str, str]] = {"budget": "time_limit"}
    setting_help: ClassVar[dict[str, str]] = {
        "inner": "the back end to restart (any registered one but restarts)",
        "inner_settings": "the inner back end's settings (its max_iter caps each attempt)",
        "max_restarts": "random starts after the first attempt [-]",
        "seed": "seed of the random starts [-]",
        "max_iter": (
            "inner iterations summed over all attempts (each attempt is also capped by "
            "inner_settings.max_iter)"
        ),
        **multistart.HELP,
    }

    def prepare_key(self, st):
        """The inner back end, its settings and the time limit."""
        return (st["inner"], freeze(st["inner_settings"]), st["time_limit"])

    def capabilities(self, st: dict):
        """What the inner back end takes with its settings."""
        cls = self._inner_class(st)
        return cls().capabilities(resolve_settings(cls, st["inner_settings"]))

    def _inner_class(self, st: dict):
        if st["inner"] == self.name:
            raise SolverError("restarts: inner must be another back end, not 'restarts'")
        cls = get_solver(st["inner"])
        ok, why = cls.available()
        if not ok:
            raise SolverError(
                f"restarts: inner solver {st['inner']!r} is not available here: {why}"
            )
        return cls

    def _inner_settings(self, st: dict):
        if not isinstance(st["inner_settings"], dict):
            raise SolverError(
                f"restarts: inner_settings must be a table of the inner back end's settings; "
                f"got {type(st['inner_settings']).__name__}"
            )
        cls = self._inner_class(st)
        ist = resolve_settings(cls, st["inner_settings"])
        limits = [x for x in (st["time_limit"], ist["time_limit"]) if x is not None]
        ist["time_limit"] = float(min(limits)) if limits else None
        ist["history"] = bool(st["history"])
        return cls, ist

    def prepare(self, problem, st):
        """The inner back end, prepared, and its resolved settings."""
        if not (isinstance(st["max_restarts"], (int, np.integer)) and st["max_restarts"] >= 0):
            raise SolverError(
                f"restarts: max_restarts must be an integer >= 0; got {st['max_restarts']!r}"
            )
        multistart.check(self.name, st)
        cls, ist = self._inner_settings(st)
        inner = cls()
        return inner, inner.prepare(problem, ist), ist

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Run the inner back end from q0, then from random starts, keeping the best result."""
        inner, inner_prep, ist = prepared
        rng = np.random.default_rng(st["seed"])
        t_end = time.perf_counter() + (
            float("inf") if st["time_limit"] is None else float(st["time_limit"])
        )
        f_fn = problem.fast("f_fn")
        best = multistart.Multistart.from_settings(st)
        iterations = n_f = n_grad = 0
        inner_stats: dict = {}  # the inner back end's own timed parts (nlpsol stats), summed
        attempts, status, raw, message = 0, Status.MAX_ITER, "max_restarts", ""
        start = np.asarray(q0, dtype=float)
        for attempt in range(int(st["max_restarts"]) + 1):
            if attempt:
                start = problem.figure.random_q(rng)
            remaining = t_end - time.perf_counter()
            if attempt and remaining <= 0:
                status, raw = Status.TIME_LIMIT, "time_limit"
                break
            iters_left = int(st["max_iter"]) - iterations
            if iters_left <= 0:
                status, raw = Status.MAX_ITER, "max_iter"
                break
            sub = recorder.child()
            limit = remaining if ist["time_limit"] is None else min(ist["time_limit"], remaining)
            attempt_st = {
                **ist,
                "time_limit": None if limit == float("inf") else max(limit, 1e-6),
                "max_iter": min(int(ist["max_iter"]), iters_left),
            }
            res = inner.run(problem, inner_prep, start, p, attempt_st, sub)
            attempts += 1
            iterations += int(res.iterations)
            n_f += int(res.n_f)
            n_grad += int(res.n_grad)
            inner_stats = merge(inner_stats, res.eval_stats)
            recorder.extend(sub, restart=attempt)
            q = np.asarray(res.q, dtype=float)
            if q.shape != (problem.dof,) or not np.all(np.isfinite(q)):
                continue
            ok = problem.success(q, p)
            f = float(f_fn(q, p)[0][0, 0])
            best.offer(q, f, ok)
            if ok:  # the successful attempt's own reason, so a report can say what stopped it
                status, raw = Status.SUCCESS, f"success/{res.raw_status}"
                break
            # an inner solve that converged (by its own test) with the goals unmet: a local minimum
            best.ended(f, res.status in (Status.SUCCESS, Status.LOCAL_MINIMUM))
            why = best.local_minimum()
            if why:
                status, raw = Status.LOCAL_MINIMUM, "local_minimum"
                message = f" ({why})"
                break
        else:
            if time.perf_counter() > t_end:
                status, raw = Status.TIME_LIMIT, "time_limit"
            elif best.at_local_minimum():
                status, raw = Status.LOCAL_MINIMUM, "local_minimum"
        q_best = best.q if best.q is not None else np.asarray(q0, dtype=float)
        return RawResult(
            q=q_best,
            status=status,
            raw_status=raw,
            iterations=iterations,
            n_f=n_f,
            n_grad=n_grad,
            message=f"{raw}{message}: {attempts} attempts ({attempts - 1} restarts) of "
            f"{st['inner']!r}",
            eval_stats=inner_stats or None,
        )
