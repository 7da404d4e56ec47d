"""Solver back ends behind one contract:
``solve(problem, solver=..., settings=...) -> SolveResult``.

Every back-end module is imported here and registers its :class:`Solver` classes by name, so the
registry is complete whenever :mod:`nlpik.solvers` is imported; a module that fails to import
fails loudly.
"""

from __future__ import annotations

from nlpik.solvers.base import (
    COMMON_SETTINGS,
    ROWS,
    Solver,
    Takes,
    available_solvers,
    get_solver,
    register,
    resolve_settings,
    solve,
    solver_names,
)
from nlpik.solvers.batch import solve_many
from nlpik.solvers.result import History, RawResult, Recorder, SolveResult, Status

# One module per back end (or family); each registers its Solver classes on import, in this order
# (the order solver_names() lists them in).
# isort: off
from nlpik.solvers import (  # noqa: E402, F401  (imported to register)
    ccd,
    dls,
    fabrik,
    ipopt,
    jacobian_transpose,
    nlopt_backend,
    restarts,
    sqp,
    zhao_badler,
)
from nlpik.solvers import auto  # noqa: E402, F401  (after the back ends it chooses among)
from nlpik.solvers.fastpath import backend as fastpath_backend  # noqa: E402, F401
# isort: on

__all__ = [
    "COMMON_SETTINGS",
    "ROWS",
    "History",
    "RawResult",
    "Recorder",
    "SolveResult",
    "Solver",
    "Status",
    "Takes",
    "available_solvers",
    "get_solver",
    "register",
    "resolve_settings",
    "solve",
    "solve_many",
    "solver_names",
]
