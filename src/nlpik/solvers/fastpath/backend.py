"""``fastpath``: compiled Levenberg–Marquardt with active-set limits, certified exit, restarts.

The compiled loop keeps the joint limits as an active set, exits early on a residual certificate
of success, and restarts from seeded random joints within the budget.

One solve: the first attempt starts at q0, the next ones at seeded uniform random joint vectors
within the limits (unlimited axes ±π, :meth:`~nlpik.figure.figure.Figure.random_q`; drawn once
per seed and kept).  An attempt runs compiled chunks of ``chunk`` iterations
(:mod:`~nlpik.solvers.fastpath.loop`) until the certificate says every goal is met
(:mod:`~nlpik.solvers.fastpath.certificate`), it stalls, or ``attempt_iter`` iterations are
spent; between chunks the wall clock is checked against ``time_limit``, the budget of the whole
solve.  The best attempt is returned (certified, else the lowest f).  Goal kinds without a
certificate are judged in Python after each attempt (``Problem.success``), slower.

Per solve, outside the compiled calls, the back end writes p and the settings into one
preallocated parameter vector and swaps two preallocated state buffers between chunks: nothing
is allocated per iteration.  With ``history`` on it runs one iteration per call and records each
iterate (slower; benchmarks switch it off).

It takes soft goals and joint limits; hard goals and linear rows are refused (``auto`` sends
those problems to an NLP back end).
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from nlpik.errors import SolverError
from nlpik.goals.verdict import MET as PROVED
from nlpik.goals.verdict import UNDECIDED
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.fastpath.build import CompiledLoop, compiled_loop
from nlpik.solvers.fastpath.certificate import MEASURES
from nlpik.solvers.fastpath.goal_rows import relaxed_scales
from nlpik.solvers.fastpath.step import JUDGE, MET, OPTIONS, RUNNING
from nlpik.solvers.result import RawResult, Recorder, Status

_POSITIVE = ("lam0", "lam_up", "lam_down", "lam_min", "lam_max", "max_step")
#: The unified status of each way a solve ends (any other: a local minimum).
_STATUS = {
    "certified": Status.SUCCESS,
    "success": Status.SUCCESS,
    "time_limit": Status.TIME_LIMIT,
    "max_iter": Status.MAX_ITER,
}


class Prepared:
    """The compiled loop of one problem with its call buffers (reused by every solve)."""

    def __init__(self, problem, loop: CompiledLoop) -> None:
        """Bind the buffers."""
        self.loop = loop
        self.problem = problem
        self.P = np.zeros(loop.n_par)
        n = loop.n
        self.P[loop.n_p : loop.n_p + n] = problem.lbx
        self.P[loop.n_p + n : loop.n_p + 2 * n] = problem.ubx
        t0 = loop.n_p + 2 * n
        self.P[t0 : t0 + len(MEASURES)] = [problem.tolerances.get(k, math.inf) for k in MEASURES]
        self.opt = slice(t0 + len(MEASURES), t0 + len(MEASURES) + len(OPTIONS))
        self.options: list | None = None  # the option values P holds
        self.q0 = np.zeros(n)
        self.A, self.B = np.zeros(loop.n_x), np.zeros(loop.n_x)
        self.start = self._bind(loop.start, self.q0, self.A)
        self.run_ab = self._bind(loop.run, self.A, self.B)
        self.run_ba = self._bind(loop.run, self.B, self.A)
        self.one_ab = self._bind(loop.one, self.A, self.B)
        self.one_ba = self._bind(loop.one, self.B, self.A)
        self.starts: dict[int, np.ndarray] = {}
        self.judge = loop.n_par - 1  # P's judge flag (step.Layout)
        # the goals' relaxed scales (Goal.relaxed_scales): where they sit in p, the rows they scale
        self.scales, self.scaled_rows = relaxed_scales(problem)

    def _bind(self, fn, x_in: np.ndarray, x_out: np.ndarray):
        buf, ev = fn.buffer()
        buf.set_arg(0, memoryview(x_in))
        buf.set_arg(1, memoryview(self.P))
        buf.set_res(0, memoryview(x_out))
        return buf, ev  # keep buf alive with its evaluator

    def random_starts(self, seed: int, count: int) -> np.ndarray:
        """At least ``count`` seeded random joint vectors (rows), drawn once per seed."""
        table = self.starts.get(seed)
        if table is None or table.shape[0] < count:
            rng = np.random.default_rng(seed)
            size = max(count, 64 if table is None else 2 * table.shape[0])
            table = np.array([self.problem.figure.random_q(rng) for _ in range(size)])
            self.starts[seed] = table
        return table


@register
class FastPathSolver(Solver):
    """Compiled Levenberg–Marquardt with active-set limits, certified early exit and restarts."""

    name = "fastpath"
    description = (
        "compiled Levenberg-Marquardt (generated C, cached on disk), joint limits as an active "
        "set, "
        "random restarts within time_limit"
    )
    family = "compiled"
    takes = Takes(rows="none")
    setting_help: ClassVar[dict[str, str]] = {
        "time_limit": "wall-clock budget of the whole solve, every restart included [s] (None: "
        "until max_restarts)",
        "restarts": "random restarts after the first attempt until success or time_limit",
        "max_restarts": "random starts after the first attempt [-]",
        "attempt_iter": "iterations per attempt, the first one too [-]",
        "seed": "seed of the random starts [-]",
        "max_iter": "iterations summed over all attempts [-]",
        "lam0": "initial Levenberg–Marquardt damping λ; the step is damped by λ·f [1/rad²]",
        "lam_up": "λ is multiplied by this after a rejected step [-]",
        "lam_down": "λ is divided by this after an accepted step [-]",
        "lam_min": "smallest λ [1/rad²]",
        "lam_max": "an attempt stalls when λ exceeds this [1/rad²]",
        "max_step": "cap on ‖Δθ‖∞ per step [rad or m]",
        "xtol": "an attempt stalls at a step below this [rad or m]",
        "orientation_first": (
            "each attempt first runs with pose/orientation scales times this, then with the "
            "goals' own if it stalls uncertified [-]"
        ),
        "passes": "1: project the damped step on the limits; 2: re-solve on the face it hits "
        "(compiled in)",
        "chunk": "iterations per compiled call (compiled in) [-]",
        "compile": "True: generate C and build it (cached on disk); 'always': whatever its size; "
        "False: CasADi's virtual machine",
    }
    settings: ClassVar[dict[str, Any]] = {
        "restarts": True,  # random restarts after the first attempt until success or the budget
        "max_restarts": 10_000,  # random starts after the first attempt
        "attempt_iter": 30,  # iterations per attempt (the first one too)
        "seed": 0,  # seed of the random starts
        "max_iter": 1_000_000,  # iterations summed over all attempts
        "lam0": 1.0,  # initial damping λ; the step is damped by λ·f [1/rad²]
        "lam_up": 4.0,  # λ × this after a rejected step
        "lam_down": 1.2,  # λ / this after an accepted step
        "lam_min": 1e-9,
        "lam_max": 1e8,  # an attempt stalls when λ exceeds this
        "max_step": 1.0,  # cap on ‖Δθ‖∞ per step [rad or m]
        "xtol": 1e-14,  # an attempt stalls at a step below this [rad or m]
        # continuation: each attempt first runs with the orientation scales of pose and orientation
        # goals times this (position first), then, if that stalls uncertified, with the goals' own
        "orientation_first": 0.5,
        "passes": 2,  # 1: project the damped step; 2: re-solve on the face it hits (compiled in)
        "chunk": 10,  # iterations per compiled call (compiled in)
        # generate C and build it (cached on disk); "always": whatever its size; False: CasADi's VM
        "compile": True,
    }

    def prepare_key(self, st):
        """Settings that change the compiled artefact (its cache key)."""
        return (st["passes"], st["chunk"], st["compile"])

    def prepare(self, problem, st):
        """Check the settings and build or load the compiled loop (setup time)."""
        for k in ("passes", "chunk", "attempt_iter", "max_restarts"):
            v = st[k]
            low = 0 if k == "max_restarts" else 1
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
                raise SolverError(f"solver 'fastpath': {k} must be an integer >= {low}; got {v!r}")
        if st["compile"] not in (True, False, "always"):
            raise SolverError(
                "solver 'fastpath': compile must be true, false or \"always\"; "
                f"got {st['compile']!r}"
            )
        w = st["orientation_first"]
        if not (isinstance(w, (int, float)) and not isinstance(w, bool) and 0 < w <= 1):
            raise SolverError(f"solver 'fastpath': orientation_first must be in (0, 1]; got {w!r}")
        for k in _POSITIVE:
            v = st[k]
            if not (
                isinstance(v, (int, float))
                and not isinstance(v, bool)
                and v > 0
                and math.isfinite(v)
            ):
                raise SolverError(f"solver 'fastpath': {k} must be a positive number; got {v!r}")
        loop = compiled_loop(problem, int(st["passes"]), int(st["chunk"]), st["compile"])
        return Prepared(problem, loop)

    def run(self, problem, prepared: Prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Run the attempts within the budget; return the best point."""
        pr = prepared
        loop = pr.loop
        P = pr.P
        P[: loop.n_p] = p
        options = [st[k] for k in OPTIONS]
        if options != pr.options:  # written once per change of settings
            P[pr.opt] = options
            pr.options = options
        t0 = recorder.t0
        tl = st["time_limit"]
        deadline = math.inf if tl is None else t0 + float(tl)
        history = recorder.enabled
        attempts_max = 1 + (int(st["max_restarts"]) if st["restarts"] else 0)
        attempt_iter, iter_cap = int(st["attempt_iter"]), int(st["max_iter"])
        per_call = 1 if history else loop.chunk
        calls = (pr.one_ab, pr.one_ba) if history else (pr.run_ab, pr.run_ba)
        si, n = loop.status_index, loop.n
        vi = si - 1  # the verdict at X's point
        starts = None
        best_q, best_f, best_ok = None, math.inf, False
        best_objective = math.nan
        iterations = attempts = 0
        reason = "max_restarts"
        clock = time.perf_counter
        weight = float(st["orientation_first"])
        scaled = pr.scales.size > 0 and weight != 1.0
        phases = (0, 1) if scaled else (1,)

        def judged(X) -> bool:
            """The judge's verdict at X's point: the certificate's where it decides."""
            if not loop.certified:
                return problem.success(X[:n], p)
            v = X[vi]
            return v == PROVED or (v == UNDECIDED and problem.success(X[:n], p))

        for attempt in range(attempts_max):
            if attempt:
                if clock() > deadline:
                    reason = "time_limit"
                    break
                if starts is None or attempt > starts.shape[0]:
                    starts = pr.random_starts(int(st["seed"]), attempt)
                pr.q0[:] = starts[attempt - 1]
            else:
                pr.q0[:] = q0
            attempts += 1
            P[pr.judge] = 1.0  # an undecided verdict stops the loop for the judge
            ok = False
            for phase in phases:
                if scaled:  # phase 0: orientation scales × orientation_first; 1: the goals' own
                    P[pr.scales] = p[pr.scales] * (weight if phase == 0 else 1.0)
                pr.start[1]()
                X = pr.A
                if history:
                    r = X[n : n + loop.m]
                    recorder.record(X[:n], float(r @ r), restart=attempt)
                budget = min(attempt_iter, iter_cap - iterations)
                k = 0
                while True:
                    while X[si] == RUNNING and k * per_call < budget:
                        calls[k & 1][1]()
                        X = pr.B if k & 1 == 0 else pr.A
                        k += 1
                        if history:
                            r = X[n : n + loop.m]
                            recorder.record(X[:n], float(r @ r), restart=attempt)
                        if clock() > deadline:
                            break
                    if X[si] != JUDGE:
                        break
                    if problem.success(X[:n], p):  # the judge accepts what the rows cannot tell
                        ok = True
                        break
                    P[pr.judge] = 0.0  # rejected: run on, the judge is asked at the end
                    X[si] = RUNNING
                    if clock() > deadline:
                        break
                iterations += int(X[-1])
                ok = ok or X[si] == MET
                if ok or clock() > deadline or iterations >= iter_cap:
                    break
                pr.q0[:] = X[:n]  # phase 1 goes on from where phase 0 stalled
            if not ok:
                ok = judged(X)
            r = X[n : n + loop.m]
            f = float(r @ r)
            # a judged success is never displaced; among failures the lowest f is kept
            if best_q is None or (ok and not best_ok) or (ok == best_ok and f < best_f):
                best_q, best_f, best_ok = X[:n].copy(), f, bool(ok)
                best_objective = f
                if scaled and phase == 0:  # the orientation rows ran at orientation_first × scale
                    ro = r[pr.scaled_rows]
                    best_objective = f + float(ro @ ro) * (1.0 / weight**2 - 1.0)
            if ok:
                reason = "certified" if loop.certified else "success"
                break
            if iterations >= iter_cap:
                reason = "max_iter"
                break
            if clock() > deadline:
                reason = "time_limit"
                break
        how = ("compiled" if loop.compiled else "CasADi VM") + (
            ", matrix form" if loop.form == "mx" else ""
        )
        return RawResult(
            q=best_q,
            status=_STATUS.get(reason, Status.LOCAL_MINIMUM),
            raw_status=reason,
            iterations=iterations,
            n_f=iterations + attempts,
            n_grad=iterations + attempts,
            objective=best_objective,
            message=f"{reason}: {attempts} attempts ({attempts - 1} restarts), {iterations} "
            f"iterations, {how}",
        )
