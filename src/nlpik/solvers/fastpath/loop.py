"""The compiled loop: ``chunk`` iterations of the step, skipped once the status is not RUNNING.

``run_chunk(X, P) -> X`` folds ``chunk`` copies of a conditional body (``Function.fold``, so the
generated C has a loop, not ``chunk`` unrolled copies): while the status entry of X is 0 the body
is one :func:`~nlpik.solvers.fastpath.step.build_step` iteration, afterwards it returns X
unchanged — an early exit at the cost of a branch.  Between chunks the caller reads the status,
checks the wall clock and decides to go on, restart or stop.
"""

from __future__ import annotations

import casadi as ca

from nlpik.solvers.fastpath.step import Layout


def build_loop(init: ca.Function, step: ca.Function, lay: Layout, chunk: int) -> list[ca.Function]:
    """[init, run_chunk] as MX Functions ready for code generation."""
    X = ca.MX.sym("X", lay.n_x)
    P = ca.MX.sym("P", lay.n_par)
    keep = ca.Function("keep", [X, P], [X], ["X", "P"], ["X_next"])
    # conditional(c, X, P): c = 0 runs the step, any other value keeps X
    branch = ca.Function.conditional("branch", [step], keep)
    status = X[lay.status_index]
    body = ca.Function("body", [X, P], [branch(status, X, P)], ["X", "P"], ["X_next"])
    folded = body.fold(chunk)
    Xc = ca.MX.sym("X", lay.n_x)
    Pc = ca.MX.sym("P", lay.n_par)
    run = ca.Function("run_chunk", [Xc, Pc], [folded(Xc, Pc)], ["X", "P"], ["X_next"])
    q0 = ca.MX.sym("q0", lay.n)
    Pi = ca.MX.sym("P", lay.n_par)
    start = ca.Function("start", [q0, Pi], [init(q0, Pi)], ["q0", "P"], ["X0"])
    return [start, run]
