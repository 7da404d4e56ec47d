"""When a search over several starts can stop: the best point and the local-minimum rule.

Back ends that restart (``fastpath``, ``restarts``, and ``auto`` through them) keep the best point
of their attempts — a success over a failure, else the lowest objective f — and stop at the first
success, or as a **local minimum** when the goals cannot be met: once the best point is a
stationary one (an attempt ended where the projected gradient vanishes, not where its iterations
ran out) and either ``repeats`` stationary endings agree on its objective within ``rtol``
(relative), or ``patience`` attempts since it was found have found nothing lower.  The time limit
stays the backstop.

The defaults (5 and 16) were chosen on reachable targets, where a stop is a lost success: on 1000
random Panda poses (5 ms budget, tolerances 1e-4 m / 1e-3 rad) the rule with 2 repeats would have
stopped 23 searches that a later restart solved, with 4 repeats one, with 5 and a patience of 16
none; 400 humanoid targets with five pose goals and 300 chain-100 targets lost none with any of
them (attempts end at the same local minimum of the joint limits a few times before a restart
finds the solution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nlpik.errors import SolverError

#: The settings of the rule, their defaults and meanings (for the back ends that restart).
SETTINGS: dict[str, Any] = {"local_repeats": 5, "local_rtol": 1e-6, "patience": 16}
HELP: dict[str, str] = {
    "local_repeats": "stationary attempts at the same least objective (within local_rtol) that "
    "end the search as a local minimum; 0: never [-]",
    "local_rtol": "relative tolerance on the objective of local_repeats [-]",
    "patience": "attempts since the least stationary objective without a lower one that end the "
    "search as a local minimum; 0: never [-]",
}


def check(name: str, st: dict) -> None:
    """Raise a one-line :class:`SolverError` for an invalid rule setting of back end ``name``."""
    for k in ("local_repeats", "patience"):
        v = st[k]
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0):
            raise SolverError(f"solver {name!r}: {k} must be an integer >= 0; got {v!r}")
    v = st["local_rtol"]
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v < 1):
        raise SolverError(f"solver {name!r}: local_rtol must be a number in [0, 1); got {v!r}")


@dataclass
class Multistart:
    """The best point so far and the stationary endings seen (see the module docstring)."""

    repeats: int = 5
    rtol: float = 1e-6
    patience: int = 16
    q: np.ndarray | None = None
    f: float = math.inf
    ok: bool = False
    objective: float = math.nan
    stationary: list[float] = field(default_factory=list)  # f at every stationary ending
    since: int = 0  # attempts since the least stationary f last went down

    @classmethod
    def from_settings(cls, st: dict) -> Multistart:
        """The rule with a back end's resolved settings (:data:`SETTINGS`)."""
        return cls(int(st["local_repeats"]), float(st["local_rtol"]), int(st["patience"]))

    def offer(self, q, f: float, ok: bool, objective: float | None = None) -> None:
        """Keep (q, f) if it is better: a success over a failure, else a lower f."""
        if self.q is None or (ok and not self.ok) or (ok == self.ok and f < self.f):
            self.q, self.f, self.ok = np.array(q, dtype=float), f, ok
            self.objective = f if objective is None else objective

    def ended(self, f: float, stationary: bool, attempt: bool = True) -> None:
        """Record a search leg's end at objective f: ``stationary`` (a local minimum of f, goals
        unmet) or not; ``attempt``: it ended an attempt (a resumed one's further leg does not
        count towards ``patience``)."""
        least = min(self.stationary, default=math.inf)
        if stationary:
            self.stationary.append(f)
        if stationary and f < least * (1 - self.rtol):
            self.since = 0
        elif attempt:
            self.since += 1

    def local_minimum(self) -> str | None:
        """Why the search can stop as a local minimum, or None (see the module docstring)."""
        least = min(self.stationary, default=math.inf)
        if self.ok or least > self.f * (1 + self.rtol):  # the best point is not a stationary one
            return None
        same = sum(1 for f in self.stationary if f <= least * (1 + self.rtol) + 1e-300)
        if self.repeats and same >= self.repeats:
            return f"{same} stationary attempts end at the least objective f = {least:.9g}"
        if self.patience and self.since >= self.patience:
            return (
                f"{self.since} attempts since the least objective f = {least:.9g} found "
                "nothing lower"
            )
        return None

    def at_local_minimum(self) -> bool:
        """Whether the best point is a stationary one (for a search that ran out of starts)."""
        return not self.ok and min(self.stationary, default=math.inf) <= self.f * (1 + self.rtol)
