"""Solver back ends behind one contract: ``solve(problem, solver=..., settings=...) -> SolveResult``.

Back ends register themselves by name when their module is imported; :func:`_load_backends`
imports every back-end module that exists.
"""

from __future__ import annotations

import importlib

from nlpik.solvers.base import (
    COMMON_SETTINGS,
    Solver,
    available_solvers,
    get_solver,
    register,
    resolve_settings,
    solve,
    solver_names,
)
from nlpik.solvers.result import History, RawResult, Recorder, SolveResult, Status

# One module per back end (or family); each registers its Solver classes on import.
_BACKEND_MODULES = (
    "nlpik.solvers.ipopt",
    "nlpik.solvers.sqp",
    "nlpik.solvers.nlopt_backend",
    "nlpik.solvers.zhao_badler",
    "nlpik.solvers.jacobian_transpose",
    "nlpik.solvers.dls",
    "nlpik.solvers.ccd",
    "nlpik.solvers.fabrik",
    "nlpik.solvers.restarts",
    "nlpik.solvers.fastpath.backend",
    "nlpik.solvers.auto",
)
_loaded = False


def _load_backends() -> None:
    global _loaded
    if _loaded:
        return
    for name in _BACKEND_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
    _loaded = True


__all__ = [
    "COMMON_SETTINGS",
    "History",
    "RawResult",
    "Recorder",
    "SolveResult",
    "Solver",
    "Status",
    "available_solvers",
    "get_solver",
    "register",
    "resolve_settings",
    "solve",
    "solver_names",
]
