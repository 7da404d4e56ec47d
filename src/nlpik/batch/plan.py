"""What a batch runs: the route each target takes and the per-target budget, from the settings.

``auto`` on a problem of soft goals and joint limits, and ``fastpath``, take the **compiled
route**: the fast path's compiled loop over many targets per call (:mod:`.attempts`).  Every other
back end, and ``auto`` where it picks an NLP solver (hard goals, linear rows), takes the
**per-target route**: :func:`~nlpik.solvers.solve` once per target, with the same columns.

The compiled route reads no clock, so a target's answer is the same whatever the block size, the
workers or the load.  Its budget per target is therefore a number of attempts, not
``time_limit``: ``1 + max_restarts`` attempts (``max_restarts`` from the settings when given —
``fast_settings.max_restarts`` for ``auto`` — else :data:`BATCH_RESTARTS`), each of the fast
path's ``attempt_iter`` iterations, ``max_iter`` iterations in all — and fastpath's
local-minimum rule (:mod:`nlpik.solvers.multistart`).  A ``time_limit`` given in the
settings is refused there (it would make the answers depend on the load); ``auto``'s default one
does not apply.
"""

from __future__ import annotations

from dataclasses import dataclass

import nlpik.solvers  # noqa: F401  (the registry complete)
from nlpik.batch.attempts import AttemptRules
from nlpik.errors import BatchError
from nlpik.solvers.auto import choose
from nlpik.solvers.base import get_solver, resolve_settings

#: Random restarts per target on the compiled route unless the settings give ``max_restarts``.
BATCH_RESTARTS = 63


@dataclass(frozen=True)
class Plan:
    """The route (``"compiled"`` or ``"per-target"``), why, the fastpath settings of the compiled
    route, the attempt rules, the seed of the restarts, and the back end's resolved settings."""

    solver: str
    route: str
    why: str
    fast_settings: dict
    rules: AttemptRules | None
    seed: int
    settings: dict


def plan(problem, solver: str, settings: dict | None) -> Plan:
    """The :class:`Plan` of ``solver`` with ``settings`` on ``problem``."""
    given = dict(settings or {})
    cls = get_solver(solver)
    st = resolve_settings(cls, given)
    if solver == "auto":
        route, why = choose(problem)
        if route != "fastpath":
            return Plan(
                solver,
                "per-target",
                f"auto chooses an NLP back end ({why})",
                {},
                None,
                int(st["seed"]),
                st,
            )
        own = dict(st["fast_settings"])
        fast = {"restarts": st["restarts"], "seed": st["seed"], "max_iter": st["max_iter"], **own}
        timed = "time_limit" in given or "budget" in given or "time_limit" in own
        why = f"auto chooses the fast path ({why})"
    elif solver == "fastpath":
        own = fast = dict(given)
        timed = "time_limit" in given
        why = "the fast path"
    else:
        return Plan(
            solver,
            "per-target",
            f"{solver!r} has no compiled loop",
            {},
            None,
            int(st.get("seed", 0) or 0),
            st,
        )
    if timed:
        raise BatchError(
            "time_limit is not taken by a batch on the compiled route: a wall-clock budget would "
            "make each answer depend on the load and the workers; the budget per target is "
            "max_restarts attempts (fast_settings.max_restarts for auto) and max_iter"
        )
    fast = {**fast, "history": False}
    if "max_restarts" not in own:
        fast["max_restarts"] = BATCH_RESTARTS
    fst = resolve_settings(get_solver("fastpath"), fast)
    attempts = 1 + (int(fst["max_restarts"]) if fst["restarts"] else 0)
    rules = AttemptRules(
        attempts=attempts,
        attempt_iter=int(fst["attempt_iter"]),
        max_iter=int(fst["max_iter"]),
        orientation_first=float(fst["orientation_first"]),
        repeats=int(fst["local_repeats"]),
        rtol=float(fst["local_rtol"]),
        patience=int(fst["patience"]),
        restarts=bool(fst["restarts"]),
    )
    return Plan(solver, "compiled", why, fast, rules, int(fst["seed"]), st)
