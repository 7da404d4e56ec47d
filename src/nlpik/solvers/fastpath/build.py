"""Build (or load from the disk cache) the compiled functions of one problem's fast path.

:func:`compiled_loop` returns a :class:`CompiledLoop`: ``start(θ₀, P) -> X``, ``run(X, P) -> X``
(``chunk`` iterations, early exit) and ``one(X, P) -> X`` (a single iteration, for recorded
histories), with the sizes needed to read X, and the figure's site FK built into the same library
(the judge's FK: :meth:`~nlpik.problem.ProblemCache.offer`).  On a cache hit nothing symbolic is
built beyond the hash of the problem's residual.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from nlpik.problem import Problem, jacobian
from nlpik.solvers.fastpath import cache, certificate, loop, step

#: Steps of more CasADi instructions than this are not compiled unless asked (``compile="always"``):
#: gcc -O2 took 2 s for the Panda's step (4 k instructions), 21–33 s for the 50-DoF humanoid
#: with five pose goals (68 k) and 45 s for a chain of 100 (52 k), and more than 12 minutes for
#: a chain of 1000 (520 k; 19 MB of C).  Above the limit the loop runs in CasADi's VM.
MAX_COMPILE_INSTRUCTIONS = 100_000


@dataclass(frozen=True)
class CompiledLoop:
    """The functions and the sizes of X = [θ (n), r (m), nonzeros of J, λ, status, iterations]."""

    start: ca.Function
    run: ca.Function
    one: ca.Function
    fk_sites: ca.Function  # the kinematics' site FK, compiled with the loop (for the judge)
    n: int
    m: int
    n_x: int
    n_par: int
    n_p: int
    chunk: int
    certified: bool
    compiled: bool
    key: str

    @property
    def status_index(self) -> int:
        """Index of the status entry of X."""
        return self.n_x - 2


def _key(problem: Problem, passes: int, chunk: int) -> str:
    res = ca.Function("r", [problem.x, problem.p], [problem.residual]).serialize()
    res += problem.kinematics.sites_fn.serialize()  # the judge's FK is in the library too
    kinds = ",".join(f"{b.goal.kind}{'!' if b.hard else ''}" for b in problem.blocks)
    src = cache.source_digest(step, loop, certificate, jacobian)
    return cache.artefact_key(res, kinds, src, f"passes={passes}", f"chunk={chunk}")


def compiled_loop(
    problem: Problem, passes: int = 2, chunk: int = 10, compile: bool | str = True
) -> CompiledLoop:
    """The fast path's functions for ``problem`` (see the module docstring).

    ``compile=True`` loads the cached library or builds it when the step has at most
    :data:`MAX_COMPILE_INSTRUCTIONS` instructions (else the VM, with a warning once);
    ``"always"`` builds it whatever its size; ``False`` keeps CasADi's virtual machine.
    """
    key = _key(problem, passes, chunk)
    names = ["start", "run_chunk", "run_one", "fk_sites"]
    fns = cache.load("fastpath", key, names) if compile else None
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
        init, stp, lay, size = step.build_step(problem, passes)
        start, run = loop.build_loop(init, stp, lay, chunk)
        _, one = loop.build_loop(init, stp, lay, 1)
        one = ca.Function("run_one", one.mx_in(), one.call(one.mx_in()), ["X", "P"], ["X_next"])
        fns = [start, run, one, problem.kinematics.sites_fn]
        if compile is True and size > MAX_COMPILE_INSTRUCTIONS:
            cache.warn_once(
                f"its step has {size} instructions, more than the {MAX_COMPILE_INSTRUCTIONS} "
                'compiled without asking (gcc takes minutes); set compile = "always" to build '
                "it once (cached)"
            )
        elif compile:
            fns, compiled = cache.compile_functions("fastpath", key, fns)
    start, run, one, fk_sites = fns
    n, m = problem.dof, int(problem.residual.shape[0])
    return CompiledLoop(
        start,
        run,
        one,
        fk_sites,
        n,
        m,
        int(start.nnz_out(0)),
        int(start.nnz_in(1)),
        int(problem.p.shape[0]),
        chunk,
        certified,
        compiled,
        key,
    )
