"""A batch's targets and starts, checked before anything is solved.

Targets are an N × p array of the problem's parameter vectors (:meth:`~nlpik.problem.Problem.pack`
gives one; :func:`describe_parameters` says what each column holds) or a sequence of goal lists
of the problem's structure, packed once here.  Starts are None (each target's first start is
chosen by the batch's ``starts``), one joint vector for every target, or an N × dof array.

A row is bad when its parameters or its start have a NaN or infinite entry, or a goal's weight
in it is negative.  :func:`check_rows` refuses bad rows, naming them, before any work is done —
or, with ``bad_rows="mark"``, returns them so that the batch marks them and solves the rest.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nlpik.errors import BatchError, NlpikError
from nlpik.solvers.batch import target_parameters

BAD_ROWS = ("refuse", "mark")
#: Bad rows named in a message (the rest are counted).
SHOWN = 10


def describe_parameters(problem) -> str:
    """What the p columns hold: each goal's weight and values, e.g.
    ``pose:tip (weight, target 3, x_axis 3, y_axis 3, scale 2)``."""
    parts = []
    for b in problem.blocks:
        fields = ", ".join(f"{name} {n}" for name, n in b.goal.value_layout())
        parts.append(
            f"{b.goal.name} (columns {b.p_slice.start}-{b.p_slice.stop - 1}: weight, {fields})"
        )
    return "; ".join(parts)


def parameters(problem, targets) -> np.ndarray:
    """The targets as an ``(N, p)`` float array (a copy when they were goal lists)."""
    n_p = problem.p0.size
    if isinstance(targets, np.ndarray) or _numeric_rows(targets):
        P = np.asarray(targets, dtype=float)
        if P.ndim != 2 or P.shape[1] != n_p:
            raise BatchError(
                f"targets must be an N x {n_p} array (one parameter vector per row: "
                f"{describe_parameters(problem)}); got shape {P.shape}"
            )
        return P
    if not isinstance(targets, Sequence) or isinstance(targets, (str, bytes)):
        raise BatchError(
            "targets must be an N x p array of parameter vectors or a sequence of goal lists; "
            f"got {type(targets).__name__}"
        )
    P = np.empty((len(targets), n_p))
    for i, t in enumerate(targets):
        try:
            P[i] = target_parameters(problem, t)
        except (NlpikError, ValueError) as exc:
            raise BatchError(f"targets[{i}]: {exc}") from exc
    return P


def _numeric_rows(targets) -> bool:
    """Whether ``targets`` is a nested sequence of numbers (rows of p), not of goals."""
    try:
        first = targets[0]
        return (
            isinstance(first, (Sequence, np.ndarray))
            and all(isinstance(x, (int, float, np.number)) for x in list(first)[:3])
            and len(first) > 0
        )
    except (TypeError, IndexError, KeyError):
        return False


def starts(problem, q0, n_targets: int) -> np.ndarray | None:
    """The first starts as an ``(N, dof)`` array, or None (chosen by the batch)."""
    if q0 is None:
        return None
    Q = np.asarray(q0, dtype=float)
    dof = problem.dof
    if Q.shape == (dof,):
        return np.broadcast_to(Q, (n_targets, dof))
    if Q.shape != (n_targets, dof):
        raise BatchError(
            f"q0 must be one joint vector ({dof} entries for {problem.figure.name!r}) or one per "
            f"target ({n_targets} x {dof}); got shape {Q.shape}"
        )
    return Q


def bad_rows(problem, P: np.ndarray, Q: np.ndarray | None) -> dict[str, np.ndarray]:
    """The bad rows, by why: ``"non-finite target"``, ``"negative weight"``,
    ``"non-finite q0"`` (row indices, ascending)."""
    out = {}
    finite = np.isfinite(P).all(axis=1)
    out["non-finite target"] = np.flatnonzero(~finite)
    w = P[:, [b.p_slice.start for b in problem.blocks]]
    out["negative weight"] = np.flatnonzero(finite & (w < 0).any(axis=1))
    if Q is not None and Q.ndim == 2 and Q.shape[0] == P.shape[0]:
        out["non-finite q0"] = np.flatnonzero(~np.isfinite(Q).all(axis=1))
    return {k: v for k, v in out.items() if v.size}


def check_rows(problem, P: np.ndarray, Q: np.ndarray | None, how: str = "refuse") -> np.ndarray:
    """The mask of bad rows (all False when there are none); with ``how="refuse"`` bad rows
    raise :class:`~nlpik.errors.BatchError` naming them."""
    if how not in BAD_ROWS:
        raise BatchError(f"bad_rows must be one of {BAD_ROWS}; got {how!r}")
    bad = bad_rows(problem, P, Q)
    mask = np.zeros(P.shape[0], bool)
    for rows in bad.values():
        mask[rows] = True
    if bad and how == "refuse":
        what = "; ".join(f"{why} in {_rows(rows)}" for why, rows in bad.items())
        raise BatchError(
            f"{int(mask.sum())} of {P.shape[0]} targets are bad ({what}); fix or drop them, or "
            "pass bad_rows='mark' to mark them and solve the rest"
        )
    return mask


def _rows(rows: np.ndarray) -> str:
    shown = ", ".join(str(int(r)) for r in rows[:SHOWN])
    more = f" and {rows.size - SHOWN} more" if rows.size > SHOWN else ""
    return f"row{'s' if rows.size > 1 else ''} {shown}{more}"
