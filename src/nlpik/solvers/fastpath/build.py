"""Build (or load from the disk cache) the compiled functions of one problem's fast path.

:func:`compiled_loop` returns a :class:`CompiledLoop`: ``start(θ₀, P) -> X``, ``run(X, P) -> X``
(``chunk`` iterations, early exit) and ``one(X, P) -> X`` (a single iteration, for recorded
histories), with the sizes needed to read X.  On a cache hit nothing symbolic is built beyond the
hash of the problem's residual.  The judge does not use this code: it evaluates the kinematics'
own FK (a back end is not judged by its own code).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import casadi as ca

from nlpik.goals import verdict
from nlpik.kinematics import fk
from nlpik.problem import Problem, jacobian
from nlpik.solvers.fastpath import cache, certificate, goal_rows, loop, step

#: Steps written out scalar by scalar with more CasADi instructions than this take the matrix
#: form, and code of more than this is not compiled unless asked (``compile="always"``): gcc -O2
#: took 2 s for the Panda's step (4 k instructions), 21–33 s for the 50-DoF humanoid with five
#: pose goals (68 k), 45 s for a chain of 100 (52 k), and more than 12 minutes for a chain of 1000
#: written out (520 k; 19 MB of C); that chain's matrix form (its r and J, 51 k) took 100 s.
#: Above the limit the loop runs in CasADi's VM.
MAX_COMPILE_INSTRUCTIONS = 100_000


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
    form: str  # "sx": the step written out scalar by scalar; "mx": matrix operations

    @property
    def status_index(self) -> int:
        """Index of the status entry of X."""
        return self.n_x - 2


def _key(problem: Problem, passes: int, chunk: int, form: str) -> str:
    res = ca.Function("r", [problem.x, problem.p], [problem.residual]).serialize()
    kinds = ",".join(f"{b.goal.kind}{'!' if b.hard else ''}" for b in problem.blocks)
    # the joint axes the Jacobian is made of come from fk.py, beside the residual; each goal
    # kind's module writes its certificate into the loop
    goal_modules = sorted({sys.modules[type(b.goal).__module__] for b in problem.blocks}, key=str)
    src = cache.source_digest(
        step, loop, certificate, goal_rows, verdict, jacobian, fk, *goal_modules
    )
    return cache.artefact_key(res, kinds, src, f"passes={passes}", f"chunk={chunk}", f"form={form}")


def compiled_loop(
    problem: Problem, passes: int = 2, chunk: int = 10, compile: bool | str = True
) -> CompiledLoop:
    """The fast path's functions for ``problem`` (see the module docstring).

    The step is written scalar by scalar (:func:`~nlpik.solvers.fastpath.step.build_step`'s
    ``"sx"`` form) unless that has more than :data:`MAX_COMPILE_INSTRUCTIONS` instructions; then
    its matrix form (``"mx"``: loops in C, r and J written once).  ``compile=True`` loads the
    cached library or builds it when the form's code has at most
    :data:`MAX_COMPILE_INSTRUCTIONS` instructions (else the VM, with a warning once);
    ``"always"`` builds it whatever its size; ``False`` keeps CasADi's virtual machine.
    """
    names = ["start", "run_chunk", "run_one"]
    keys = {form: _key(problem, passes, chunk, form) for form in ("sx", "mx")}
    fns, form = None, "sx"
    if compile:  # a library built earlier, of either form
        hits = ((f, cache.load("fastpath", k, names)) for f, k in keys.items())
        form, fns = next(((f, h) for f, h in hits if h is not None), ("sx", None))
    certified = (
        certificate.certificate(
            problem,
            ca.SX.sym("r", problem.residual.shape[0]),
            problem.p,
            ca.SX.sym("tol", len(certificate.MEASURES)),
        )
        is not None
    )
    compiled = fns is not None
    if fns is None:
        init, stp, lay, size = step.build_step(problem, passes, "sx")
        if size > MAX_COMPILE_INSTRUCTIONS:
            form = "mx"
            init, stp, lay, size = step.build_step(problem, passes, form)
        start, run = loop.build_loop(init, stp, lay, chunk)
        _, one = loop.build_loop(init, stp, lay, 1)
        one = ca.Function("run_one", one.mx_in(), one.call(one.mx_in()), ["X", "P"], ["X_next"])
        fns = [start, run, one]
        if compile is True and size > MAX_COMPILE_INSTRUCTIONS:
            cache.warn_once(
                f"its step has {size} instructions, more than the {MAX_COMPILE_INSTRUCTIONS} "
                'compiled without asking (gcc takes minutes); set compile = "always" to build '
                "it once (cached)"
            )
        elif compile:
            fns, compiled = cache.compile_functions("fastpath", keys[form], fns)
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
        certified,
        compiled,
        keys[form],
        form,
    )
