"""``fastpath``: compiled Levenberg–Marquardt with active-set limits, certified exit, restarts.

The compiled loop keeps the joint limits as an active set, exits early on a residual certificate
of success, and restarts from seeded random joints within the budget.

One solve: the first attempt starts at q0, the next ones at seeded uniform random joint vectors
within the limits (unlimited axes ±π, :meth:`~nlpik.figure.figure.Figure.random_q`; drawn once
per seed and kept).  An attempt runs compiled chunks of ``chunk`` iterations
(:mod:`~nlpik.solvers.fastpath.loop`) until the certificate says every goal is met
(:mod:`~nlpik.solvers.fastpath.certificate`), it reaches a stationary point, or ``attempt_iter``
iterations are spent; between chunks the wall clock is checked against ``time_limit``, the
budget of the whole solve.  The search stops at a success, or as a local minimum when
stationary attempts agree on the least objective (:mod:`~nlpik.solvers.fastpath.search`); the
best attempt is returned (a success, else the lowest f).  Goal kinds without a certificate are
judged in Python after each attempt (``Problem.success``), slower.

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
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from nlpik.compiled import cache
from nlpik.compiled.build import compiled_function
from nlpik.errors import SolverError
from nlpik.solvers import multistart
from nlpik.solvers.base import Solver, Takes, register
from nlpik.solvers.fastpath import search
from nlpik.solvers.fastpath.build import CompiledLoop, cached_library, compiled_loop
from nlpik.solvers.fastpath.certificate import MEASURES
from nlpik.solvers.fastpath.goal_rows import relaxed_scales
from nlpik.solvers.fastpath.step import OPTIONS
from nlpik.solvers.result import RawResult, Recorder

#: How often [s] a solve looks for the library a background build is making.
UPGRADE_EVERY = 0.05
_POSITIVE = ("lam0", "lam_up", "lam_down", "lam_min", "lam_max", "max_step")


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
        self._bind_all()
        self.next_check = 0.0  # when to look for the background build next
        # the judge's FK compiled on its own (the kinematics' Function, not this back end's code)
        fk, self.judge_job = compiled_function("fk", problem.kinematics.sites_fn)
        if fk is not None:
            problem.cache.offer("fk_sites", fk)
        self.starts: dict[int, np.ndarray] = {}
        self.judge = loop.n_par - 1  # P's judge flag (step.Layout)
        # the goals' relaxed scales (Goal.relaxed_scales): where they sit in p, the rows they scale
        self.scales, self.scaled_rows = relaxed_scales(problem)

    def _bind_all(self) -> None:
        loop = self.loop
        self.start = self._bind(loop.start, self.q0, self.A)
        self.run_ab = self._bind(loop.run, self.A, self.B)
        self.run_ba = self._bind(loop.run, self.B, self.A)
        self.one_ab = self._bind(loop.one, self.A, self.B)
        self.one_ba = self._bind(loop.one, self.B, self.A)

    def upgrade(self, passes: int) -> bool:
        """Switch to the compiled library once its background build has put it in the cache
        (checked at most every :data:`UPGRADE_EVERY` seconds); True when it switched."""
        job = self.loop.pending
        now = time.perf_counter()
        if now < self.next_check:
            return False
        self.next_check = now + UPGRADE_EVERY
        if self.judge_job is not None and self.judge_job.ready():
            fk = cache.load("fk", self.judge_job.key, [self.problem.kinematics.sites_fn.name()])
            if fk is not None:
                self.problem.cache.offer("fk_sites", fk[0])
            self.judge_job = None
        if job is None:
            return False
        if not (job.ready() or not job.running()):
            return False
        hit = cached_library(self.problem, passes, self.loop.chunk)
        if hit is None:  # the build failed: the VM it stays
            self.loop = replace(self.loop, pending=None)
            return False
        form, (start, run, one) = hit
        if int(start.nnz_out(0)) != self.loop.n_x or int(start.nnz_in(1)) != self.loop.n_par:
            self.loop = replace(self.loop, pending=None)  # not this layout: keep the VM
            return False
        self.loop = replace(
            self.loop, start=start, run=run, one=one, compiled=True, form=form, pending=None
        )
        self._bind_all()
        return True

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
            table = self.problem.figure.random_q(rng, n=size)  # the rows of one draw each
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
    stops = (
        "every goal within the problem's tolerances (the certificate, or the judge where it "
        "cannot tell: raw 'certified'), a local minimum (the best point stationary and "
        "local_repeats stationary attempts at its objective, or patience attempts without a lower "
        "one: raw 'local_minimum'), max_restarts, max_iter, time_limit (the backstop)"
    )
    ignores: ClassVar[dict[str, str]] = {
        "time_evals": "its loop is one compiled call with no CasADi evaluations of its own to "
        "time; solve_time is the loop"
    }
    takes = Takes(rows="none")
    setting_choices: ClassVar[dict[str, tuple]] = {"compile": (True, False, "wait", "always")}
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
        "tol": "an attempt is at a stationary point when the projected gradient's largest "
        "entry is below tol·|r|·‖J‖ (the cosine of r and J's columns, MINPACK's gtol) [-]",
        **multistart.HELP,
        "orientation_first": (
            "each attempt first runs with pose/orientation scales times this, then with the "
            "goals' own if it stalls uncertified [-]"
        ),
        "passes": "1: project the damped step on the limits; 2: re-solve on the face it hits "
        "(compiled in)",
        "chunk": "iterations per compiled call (compiled in) [-]",
        "compile": "true: the cached library, else run in CasADi's VM at once and build the "
        'library in the background (switched to when ready); "wait": build it now (up to '
        '100 000 instructions); "always": now, whatever its size; false: the VM only',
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
        "tol": 1e-6,  # stationary: projected gradient below tol·|r|·‖J‖ (a cosine)
        **multistart.SETTINGS,  # when the search stops as a local minimum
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
        multistart.check(self.name, st)
        for k in ("passes", "chunk", "attempt_iter", "max_restarts"):
            v = st[k]
            low = 0 if k == "max_restarts" else 1
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
                raise SolverError(f"solver 'fastpath': {k} must be an integer >= {low}; got {v!r}")
        if st["compile"] not in (True, False, "wait", "always"):
            raise SolverError(
                'solver \'fastpath\': compile must be true, false, "wait" or "always"; '
                f"got {st['compile']!r}"
            )
        w = st["orientation_first"]
        if not (isinstance(w, (int, float)) and not isinstance(w, bool) and 0 < w <= 1):
            raise SolverError(f"solver 'fastpath': orientation_first must be in (0, 1]; got {w!r}")
        for k in (*_POSITIVE, "tol"):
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
        """Run the attempts within the budget (:mod:`~nlpik.solvers.fastpath.search`)."""
        pr = prepared
        if pr.loop.pending is not None or pr.judge_job is not None:
            pr.upgrade(int(st["passes"]))
        pr.P[: pr.loop.n_p] = p
        options = [st[k] for k in OPTIONS]
        if options != pr.options:  # written once per change of settings
            pr.P[pr.opt] = options
            pr.options = options
        return search.run(problem, pr, q0, p, st, recorder)
