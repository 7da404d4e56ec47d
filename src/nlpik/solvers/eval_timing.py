"""Where a solve's time goes: CasADi function evaluations against the back end's own work.

Two sources, merged into one ``{part: {"n": calls, "t": seconds, "eval": bool}}`` table per solve
(``eval``: the part is a function evaluation, else a timed part of the back end's own work):

- back ends built on CasADi's ``nlpsol`` (IPOPT, sqpmethod, fatrop) report their evaluations
  themselves: :func:`casadi_stats` reads the ``n_call_nlp_*`` / ``t_wall_nlp_*`` entries of
  ``solver.stats()`` (and keeps the solver's other timed parts, such as ``QP`` or the Python
  ``callback_fun``, as parts of the back end's own work);
- back ends with their own loop (dls, zhao-badler, ccd, NLopt, ...) evaluate through the problem's
  buffered Functions: :class:`EvalTimer` times each call of their ``eval`` during the solve
  (about 0.2 µs per call, against 1–10 µs for the call itself).

``eval_time`` is the sum over the evaluations; the rest of the solve time is the back end's own
work (linear algebra, QPs, line searches, bookkeeping).
"""

from __future__ import annotations

import time
from collections.abc import Iterable

#: Prefix of the nlpsol stats entries that are function evaluations (``nlp_f``, ``nlp_jac_g``, ...).
NLP_PREFIX = "nlp_"


def casadi_stats(stats: dict) -> dict[str, dict]:
    """``{part: {"n", "t", "eval"}}`` of every timed part of an nlpsol ``stats()`` that was called;
    the ``nlp_*`` parts are the function evaluations."""
    out = {}
    for key, t in stats.items():
        if key.startswith("t_wall_") and key != "t_wall_total":
            name = key[len("t_wall_") :]
            n = int(stats.get(f"n_call_{name}", 0))
            if n:
                out[name] = {"n": n, "t": float(t), "eval": name.startswith(NLP_PREFIX)}
    return out


def eval_time(stats: dict[str, dict]) -> float:
    """Seconds spent in function evaluations according to ``stats``."""
    return float(sum(v["t"] for v in stats.values() if v.get("eval", True)))


def merge(*tables: dict[str, dict] | None) -> dict[str, dict]:
    """The sum of several ``{part: {"n", "t", "eval"}}`` tables (None ones skipped)."""
    out: dict[str, dict] = {}
    for table in tables:
        for name, v in (table or {}).items():
            acc = out.setdefault(name, {"n": 0, "t": 0.0, "eval": bool(v.get("eval", True))})
            acc["n"] += int(v["n"])
            acc["t"] += float(v["t"])
    return out


class EvalTimer:
    """Times every ``eval`` of a set of :class:`~nlpik.compiled.buffered.BufferedFunction`
    while active.

    Use as a context manager around a back end's run: :meth:`wrap` replaces a function's
    ``eval`` (which its ``__call__`` and the back ends' hot loops both use) with a timed one;
    leaving the context puts every original back.
    """

    def __init__(self) -> None:
        self.stats: dict[str, dict] = {}
        self._originals: list[tuple[object, object]] = []
        self._wrapped: set[int] = set()

    def wrap(self, name: str, bf) -> None:
        """Time ``bf.eval`` under ``name`` until the timer is left (a function is wrapped once)."""
        if id(bf) in self._wrapped:
            return
        self._wrapped.add(id(bf))
        original = bf.eval
        acc = self.stats.setdefault(name, {"n": 0, "t": 0.0, "eval": True})
        clock = time.perf_counter

        def timed():
            t0 = clock()
            original()
            acc["t"] += clock() - t0
            acc["n"] += 1

        self._originals.append((bf, original))
        bf.eval = timed

    def wrap_all(self, functions: Iterable[tuple[str, object]]) -> None:
        """:meth:`wrap` each (name, function)."""
        for name, bf in functions:
            self.wrap(name, bf)

    def __enter__(self) -> EvalTimer:
        return self

    def __exit__(self, *exc) -> None:
        for bf, original in reversed(self._originals):
            bf.eval = original
        self._originals.clear()
        self._wrapped.clear()

    def result(self) -> dict[str, dict]:
        """The functions that were called, with their call counts and seconds."""
        return {k: dict(v) for k, v in self.stats.items() if v["n"]}


def buffered_in(prepared, depth: int = 2) -> list[tuple[str, object]]:
    """(name, function) of the buffered Functions a back end's prepared state holds directly or in
    a tuple, list or dict, or as the ``fn`` of an object in them (the joint axes of CCD and
    FABRIK), ``depth`` levels deep."""
    from nlpik.compiled.buffered import BufferedFunction

    out = []

    def visit(obj, d):
        if isinstance(obj, BufferedFunction):
            out.append((obj.fn.name(), obj))
        elif isinstance(getattr(obj, "fn", None), BufferedFunction):
            out.append((obj.fn.fn.name(), obj.fn))
        elif d > 0 and isinstance(obj, (tuple, list)):
            for x in obj:
                visit(x, d - 1)
        elif d > 0 and isinstance(obj, dict):
            for x in obj.values():
                visit(x, d - 1)

    visit(prepared, depth)
    return out
