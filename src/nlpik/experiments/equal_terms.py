"""Equal start terms for a comparison: the same start budget for every back end, set once in
``[experiment]`` or per back end, refused where a back end cannot take them.

- **Starts.**  ``restarts`` (``[experiment] restarts = true|false``, or a setting of any
  ``[[solvers]]`` entry, sweepable: ``settings = { restarts = [false, true] }``) gives a back end
  random restarts within its time limit, or a single start.  ``auto`` and ``fastpath`` take it as
  their own setting; ``restarts`` is it (false: ``max_restarts = 0``); any other back end is run
  inside ``restarts`` (TRAC-IK style: from q0, then from seeded random starts until a success or
  the time limit; each attempt capped by the back end's ``max_iter``).  A back end that draws its
  own starts (:data:`OWN_STARTS`) cannot be given equal start terms: refused.
- **Stopping.**  Every back end stops on the problem's tolerances — the experiment's (and goal
  set's) ``tolerances``, the ones success is judged on: the back ends with their own loop when
  every goal is met within them, the NLP back ends by their own tolerance tightened for goals
  asked below 1e-3 (:func:`~nlpik.solvers.base.scaled_tol`), auto's fast path by its certificate.
  A comparison at 1e-9 sets ``tolerances`` to 1e-9; the report states what stopped each row.

Each refusal is one line naming the key, the back end and what would be valid.
"""

from __future__ import annotations

from typing import Any

#: Back ends that restart by their own ``restarts`` setting.
NATIVE_RESTARTS = ("auto", "fastpath")
#: Back ends whose starts are their own method, so no one else's start budget applies.
OWN_STARTS = {
    "nlopt-mlsl": "it draws its own low-discrepancy starts (multi-level single linkage)",
}
#: Random starts the ``restarts`` wrapper may make under equal terms: the time limit decides.
MAX_RESTARTS = 10_000


def start_terms_refusal(name: str, restarts: bool) -> str | None:
    """Why back end ``name`` cannot run with ``restarts`` (True/False), or None."""
    if name in OWN_STARTS:
        return (
            f"solver {name!r} cannot be given equal start terms (restarts = "
            f"{str(restarts).lower()}): {OWN_STARTS[name]}; drop it from this comparison or drop "
            f"restarts"
        )
    return None


def with_restarts(name: str, settings: dict, restarts: bool) -> tuple[str, dict]:
    """(back end, settings) that run ``name`` with ``settings`` under start terms ``restarts``.

    ``settings`` are the entry's own (unresolved, ``time_limit`` included); the result is what
    :func:`~nlpik.solvers.resolve_settings` of the returned back end takes.
    """
    if name in NATIVE_RESTARTS:
        return name, {**settings, "restarts": restarts}
    if name == "restarts":
        return name, settings if restarts else {**settings, "max_restarts": 0}
    if not restarts:
        return name, settings
    outer = ("time_limit", "history", "time_evals", "strict")
    inner: dict[str, Any] = {k: v for k, v in settings.items() if k not in ("time_limit",)}
    wrapper = {k: settings[k] for k in outer if k in settings}
    return "restarts", {
        **wrapper,
        "inner": name,
        "inner_settings": inner,
        "max_restarts": MAX_RESTARTS,
        "seed": 0,
    }
