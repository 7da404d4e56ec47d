"""The fast path's functions for one problem: loaded from the disk cache, or made now.

:func:`compiled_loop` returns a :class:`CompiledLoop`: ``start(θ₀, P) -> X``, ``run(X, P) -> X``
(``chunk`` iterations, early exit) and ``one(X, P) -> X`` (a single iteration, for recorded
histories), with the sizes needed to read X.  On a cache hit nothing symbolic is built beyond the
hash of the problem's residual.

**No solve waits on a C compiler.**  On a miss (``compile=True``, the default) the loop is built
at once in its ``"vm"`` form — matrix operations around r and J, CasADi's own linear solver, run
in its virtual machine: tens of milliseconds to build, no code generated — and the compiled
library is built in a background process (:func:`build_library` through
:mod:`nlpik.compiled.background`); the back end switches to it between solves once it is in the
cache (:attr:`CompiledLoop.pending`), and later processes load it at once.  ``compile="wait"``
builds it in the foreground (at most :data:`MAX_COMPILE_INSTRUCTIONS` instructions, else the VM),
``"always"`` whatever its size, ``False`` never.  All forms share one layout of X and P, so a
switch changes nothing but speed.  The judge does not use this code: it evaluates the
kinematics' own FK (a back end is not judged by its own code).
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass

import casadi as ca

from nlpik.compiled import background, cache
from nlpik.compiled.build import compile_functions
from nlpik.goals import verdict
from nlpik.kinematics import fk
from nlpik.problem import Problem, jacobian
from nlpik.solvers.fastpath import certificate, goal_rows, loop, step

#: Steps written out scalar by scalar with more CasADi instructions than this take the matrix
#: form, and code of more than this is not compiled unless asked (``compile="always"``): gcc -O2
#: took 2 s for the Panda's step (4 k instructions), 21–33 s for the 50-DoF humanoid with five
#: pose goals (68 k), 45 s for a chain of 100 (52 k), and more than 12 minutes for a chain of 1000
#: written out (520 k; 19 MB of C); that chain's matrix form (its r and J, 51 k) took 100 s.
#: Above the limit the loop runs in CasADi's VM.
MAX_COMPILE_INSTRUCTIONS = 100_000
#: The functions of a fast-path library.
NAMES = ("start", "run_chunk", "run_one")


@dataclass(frozen=True)
class CompiledLoop:
    """The functions and the sizes of X = [θ (n), r (m), nonzeros of J, λ, status, iterations]."""

    start: ca.Function
    run: ca.Function
    one: ca.Function
    n: int
    m: int
    n_x: int
    n_par: int
    n_p: int
    chunk: int
    certified: bool
    compiled: bool
    key: str
    form: str  # "sx": the step written out scalar by scalar; "mx": matrix operations; "vm"
    pending: background.Job | None = None  # the background build of the compiled library

    @property
    def names(self) -> list[str]:
        """The functions of the library."""
        return list(NAMES)

    @property
    def status_index(self) -> int:
        """Index of the status entry of X."""
        return self.n_x - 2


def _key(problem: Problem, passes: int, chunk: int, form: str) -> str:
    """The library's name: a hash of the residual, the goal kinds, the source of the modules
    that write the loop and the structural settings (the per-problem part computed once)."""
    return cache.artefact_key(
        problem.cache.prepared(("fastpath_structure",), lambda: _structure(problem)),
        f"passes={passes}",
        f"chunk={chunk}",
        f"form={form}",
    )


def _structure(problem: Problem) -> str:
    res = ca.Function("r", [problem.x, problem.p], [problem.residual]).serialize()
    kinds = ",".join(f"{b.goal.kind}{'!' if b.hard else ''}" for b in problem.blocks)
    # the joint axes the Jacobian is made of come from fk.py, beside the residual; each goal
    # kind's module writes its certificate into the loop
    goal_modules = sorted({sys.modules[type(b.goal).__module__] for b in problem.blocks}, key=str)
    src = _sources(step, loop, certificate, goal_rows, verdict, jacobian, fk, *goal_modules)
    return cache.artefact_key(res, kinds, src)


@functools.cache
def _sources(*modules) -> str:
    return cache.source_digest(*modules)


def _is_certified(problem: Problem) -> bool:
    return certificate.certificate_function(problem) is not None


def _functions(init, stp, lay, chunk: int) -> list[ca.Function]:
    start, run = loop.build_loop(init, stp, lay, chunk)
    _, one = loop.build_loop(init, stp, lay, 1)
    one = ca.Function("run_one", one.mx_in(), one.call(one.mx_in()), ["X", "P"], ["X_next"])
    return [start, run, one]


def _written_form(problem: Problem, passes: int):
    """(form, init, step, layout, size): the step scalar by scalar, or in matrix form when that
    has more than :data:`MAX_COMPILE_INSTRUCTIONS` instructions."""
    init, stp, lay, size = step.build_step(problem, passes, "sx")
    if size <= MAX_COMPILE_INSTRUCTIONS:
        return "sx", init, stp, lay, size
    init, stp, lay, size = step.build_step(problem, passes, "mx")
    return "mx", init, stp, lay, size


def build_library(problem: Problem, passes: int, chunk: int) -> None:
    """Build the compiled library of ``problem``'s loop into the cache, whatever its size (what
    a background builder runs)."""
    form, init, stp, lay, _ = _written_form(problem, passes)
    compile_functions(
        "fastpath", _key(problem, passes, chunk, form), _functions(init, stp, lay, chunk)
    )


def cached_library(problem: Problem, passes: int, chunk: int):
    """(form, functions) of ``problem``'s loop loaded from the cache, or None."""
    for form in ("sx", "mx"):
        fns = cache.load("fastpath", _key(problem, passes, chunk, form), list(NAMES))
        if fns is not None:
            return form, fns
    return None


def compiled_loop(
    problem: Problem, passes: int = 2, chunk: int = 10, compile: bool | str = True
) -> CompiledLoop:
    """The fast path's functions for ``problem`` (see the module docstring for ``compile``)."""
    hit = cached_library(problem, passes, chunk) if compile else None
    pending = None
    if hit is not None:
        form, fns = hit
        compiled = True
    elif compile in ("wait", "always"):
        form, init, stp, lay, size = _written_form(problem, passes)
        fns = _functions(init, stp, lay, chunk)
        compiled = False
        if compile == "wait" and size > MAX_COMPILE_INSTRUCTIONS:
            cache.warn_vm(
                f"its step has {size} instructions, more than the {MAX_COMPILE_INSTRUCTIONS} "
                "built in the foreground (gcc takes minutes); compile = true builds it in the "
                'background, "always" here'
            )
        else:
            fns, compiled = compile_functions("fastpath", _key(problem, passes, chunk, form), fns)
    else:
        form = "vm"
        init, stp, lay, _ = step.build_step(problem, passes, "vm")
        fns = _functions(init, stp, lay, chunk)
        compiled = False
        if compile:
            pending = background.request(
                "fastpath",
                _key(problem, passes, chunk, "sx"),  # the form it gets is found when loading
                "nlpik.solvers.fastpath.build:build_library",
                (problem, passes, chunk),
            )
    start, run, one = fns
    n, m = problem.dof, int(problem.residual.shape[0])
    return CompiledLoop(
        start,
        run,
        one,
        n,
        m,
        int(start.nnz_out(0)),
        int(start.nnz_in(1)),
        int(problem.p.shape[0]),
        chunk,
        _is_certified(problem),
        compiled,
        "" if form == "vm" else _key(problem, passes, chunk, form),
        form,
        pending,
    )
