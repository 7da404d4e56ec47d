"""``auto``: the default back end — for each problem the fastest reliable path it can take.

The choice, made once per problem when it is prepared:

- **soft goals and joint limits only** (no hard goals, no linear rows): ``fastpath``, the
  compiled Levenberg–Marquardt with active-set limits and random restarts;
- **anything else** (hard goals, linear rows): ``restarts`` around ``ipopt`` (the ``nlp``
  setting), IPOPT from q0 and then from seeded random starts while the budget lasts.

``time_limit`` is the wall-clock budget of the whole solve, restarts included (auto's default is
1 s, not None: a default back end must end; ``budget`` is accepted as an old name for it).  Settings
for the chosen back end go in ``fast_settings`` or ``nlp_settings``; ``restarts = false`` makes one
attempt from q0.

What it chose is recorded in the result: ``raw_status`` is ``"<chosen>/<its raw status>"``
(``"fastpath/certified"``, ``"ipopt/Solve_Succeeded"``), ``message`` starts with
``"auto: <chosen> (<why>)"``, and ``result.settings["chosen"]`` names the back end that ran,
``result.settings["chosen_settings"]`` the settings it ran with.
"""

from __future__ import annotations

from typing import Any, ClassVar

from nlpik.errors import SolverError
from nlpik.solvers.base import Solver, freeze, get_solver, register, resolve_settings
from nlpik.solvers.result import RawResult, Recorder

#: NLP back ends auto may hand constrained problems to.
NLP_CHOICES = ("ipopt", "ipopt-lbfgs", "sqp-gauss-newton", "fatrop", "nlopt-slsqp")


def choose(problem) -> tuple[str, str]:
    """(back end, why) for ``problem``: ``fastpath`` for soft goals and limits, else the NLP."""
    if problem.hard_goals:
        return "nlp", f"{len(problem.hard_goals)} hard goals"
    if problem.linear is not None and problem.linear.m:
        return "nlp", f"{problem.linear.m} linear rows"
    return "fastpath", "soft goals and joint limits"


@register
class AutoSolver(Solver):
    """Picks and configures a back end per problem: the compiled fast path or an NLP solver."""

    name = "auto"
    description = (
        "default: compiled fast path (soft goals + limits) or IPOPT (hard goals, linear rows), "
        "with restarts"
    )
    family = "wrapper"
    stops = (
        "as the back end it chooses: fastpath — every goal within the problem's tolerances "
        "(raw 'fastpath/certified'), a local minimum ('fastpath/local_minimum'), time_limit; "
        "the NLP route — restarts of nlp until an attempt the judge accepts or a local minimum, "
        "time_limit"
    )
    settings: ClassVar[dict[str, Any]] = {
        "time_limit": 1.0,  # wall-clock budget [s] of the whole solve, restarts included
        "restarts": True,  # random restarts within the budget
        "seed": 0,  # seed of the random starts
        "nlp": "ipopt",  # back end for hard goals and linear rows
        "fast_settings": {},  # settings of fastpath
        "nlp_settings": {},  # settings of the NLP back end
        "max_iter": 1_000_000,  # iterations summed over all attempts
        "tol": None,  # None: the chosen back end's own (fastpath's stationarity test, IPOPT's)
    }

    aliases: ClassVar[dict[str, str]] = {"budget": "time_limit"}
    setting_help: ClassVar[dict[str, str]] = {
        "time_limit": "wall-clock budget of the whole solve, every restart included [s]",
        "restarts": "random restarts after the first attempt while the budget lasts",
        "seed": "seed of the random starts [-]",
        "nlp": "the NLP back end for hard goals and linear rows",
        "fast_settings": "settings passed to fastpath when it is chosen",
        "nlp_settings": "settings passed to the NLP back end when it is chosen",
        "max_iter": "iterations summed over all attempts",
        "tol": "the chosen back end's own convergence tolerance (fastpath: its stationarity test; "
        "the NLP back end: its KKT test); null: each one's default",
    }

    def prepare_key(self, st):
        """Settings that change what is prepared (time_limit is taken per solve)."""
        # time_limit is left out: the fast path takes it per solve, the NLP route re-prepares
        # per budget
        return (
            st["restarts"],
            st["seed"],
            st["nlp"],
            freeze(st["fast_settings"]),
            freeze(st["nlp_settings"]),
            st["history"],
            st["max_iter"],
            st["tol"],
        )

    def _plan(self, problem, st) -> tuple[str, str, str, dict]:
        """(chosen name, why, back end to run, its settings)."""
        if st["nlp"] not in NLP_CHOICES:
            raise SolverError(f"solver 'auto': nlp must be one of {NLP_CHOICES}; got {st['nlp']!r}")
        for key in ("fast_settings", "nlp_settings"):
            if not isinstance(st[key], dict):
                raise SolverError(
                    f"solver 'auto': {key} must be a table of settings; "
                    f"got {type(st[key]).__name__}"
                )
        if st["time_limit"] is None:
            raise SolverError(
                "solver 'auto': time_limit must be a positive number of seconds (the "
                "budget of the whole solve); got None"
            )
        budget = float(st["time_limit"])
        route, why = choose(problem)
        common = {"history": st["history"], "max_iter": st["max_iter"]}
        if st["tol"] is not None:
            common["tol"] = st["tol"]
        if route == "fastpath":
            sub = {
                **common,
                "restarts": st["restarts"],
                "seed": st["seed"],
                **st["fast_settings"],
                "time_limit": budget,
            }
            return "fastpath", why, "fastpath", sub
        nlp = st["nlp"]
        inner = {**({} if st["tol"] is None else {"tol": st["tol"]}), **st["nlp_settings"]}
        if not st["restarts"]:
            return nlp, why, nlp, {**inner, "history": st["history"], "time_limit": budget}
        inner.setdefault("max_iter", 200)
        return (
            nlp,
            why,
            "restarts",
            {
                "inner": nlp,
                "inner_settings": inner,
                "seed": st["seed"],
                "time_limit": budget,
                "history": st["history"],
            },
        )

    def prepare(self, problem, st):
        """Prepare the chosen route for this budget (setup time).

        Other budgets of the NLP route are prepared when first used.
        """
        prepared: dict = {}  # per budget: (chosen, why, backend, settings, its prepared state)
        self._route(problem, prepared, st)
        return prepared

    def _route(self, problem, prepared: dict, st):
        fast = prepared.get(None)
        if fast is not None:  # the fast path was chosen when prepared: only the budget is new
            if st["time_limit"] is None:
                self._plan(problem, st)  # raises with the message
            chosen, why, backend, resolved, inner = fast
            return chosen, why, backend, {**resolved, "time_limit": float(st["time_limit"])}, inner
        chosen, why, runner, sub = self._plan(problem, st)
        # IPOPT fixes its wall time when prepared
        key = None if runner == "fastpath" else sub["time_limit"]
        if key not in prepared:
            cls = get_solver(runner)
            ok, reason = cls.available()
            if not ok:
                raise SolverError(
                    f"solver 'auto': the chosen back end {runner!r} is not available here: {reason}"
                )
            backend = cls()
            resolved = resolve_settings(cls, sub)
            prepared[key] = (chosen, why, backend, resolved, backend.prepare(problem, resolved))
        chosen, why, backend, resolved, inner = prepared[key]
        if runner == "fastpath":
            resolved = {**resolved, "time_limit": sub["time_limit"]}
        return chosen, why, backend, resolved, inner

    def run(self, problem, prepared, q0, p, st, recorder: Recorder) -> RawResult:
        """Run the chosen back end; record the choice in the result."""
        chosen, why, backend, sub, inner = self._route(problem, prepared, st)
        raw = backend.run(problem, inner, q0, p, sub, recorder)
        st["chosen"] = chosen
        st["chosen_settings"] = sub
        raw.raw_status = f"{chosen}/{raw.raw_status}"
        raw.message = f"auto: {chosen} ({why}); {raw.message}"
        return raw
