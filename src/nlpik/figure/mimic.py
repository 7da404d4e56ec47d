"""Mimic joints: resolving who follows whom, the limits they imply, making them free again.

A mimic joint's coordinate is multiplier · θ_source + offset (:attr:`Joint.mimic
<nlpik.figure.joint.Joint.mimic>`); what that means for a figure's joint vector is in
:class:`~nlpik.figure.figure.Figure`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from nlpik.errors import FigureError, choices
from nlpik.figure.joint import Joint

if TYPE_CHECKING:
    from nlpik.figure.figure import Figure


def resolve_mimic(figure: str, joints: tuple[Joint, ...]) -> dict[str, tuple[str, float, float]]:
    """Mimic joint → (the free joint it follows, multiplier, offset).

    Chains (a joint that mimics a mimic joint) are composed; raises on an unknown or unsuitable
    source or a cycle.
    """
    by_name = {j.name: j for j in joints}
    out: dict[str, tuple[str, float, float]] = {}
    for j in joints:
        if j.mimic is None:
            continue
        a, b, seen, cur = 1.0, 0.0, [j.name], j
        while cur.mimic is not None:
            src, m, o = cur.mimic
            if src not in by_name:
                valid = sorted(n for n, k in by_name.items() if k.dof == 1 and n != cur.name)
                raise FigureError(
                    f"figure {figure!r}: joint {cur.name!r} mimics unknown joint "
                    f"{src!r}; valid: {choices(valid)}"
                )
            if src in seen:
                raise FigureError(
                    f"figure {figure!r}: mimic joints form a cycle: {' -> '.join(seen + [src])}"
                )
            source = by_name[src]
            if source.dof != 1:
                raise FigureError(
                    f"figure {figure!r}: joint {cur.name!r} mimics {src!r}, a "
                    f"{source.type} joint with {source.dof} coordinates; a mimic "
                    "source has exactly one"
                )
            a, b = a * m, a * o + b
            seen.append(src)
            cur = source
        out[j.name] = (cur.name, a, b)
    return out


def limits_with_mimic(
    figure: str,
    lo: np.ndarray,
    hi: np.ndarray,
    mimics: dict[str, tuple[int, float, float]],
    joint: Callable[[str], Joint],
    names: tuple[str, ...],
) -> tuple[np.ndarray, np.ndarray]:
    """The free coordinates' limits intersected with those the mimic joints imply.

    A mimic joint m on coordinate k needs lower_m ≤ multiplier · θ_k + offset ≤ upper_m;
    ``lo`` and ``hi`` are changed in place and returned.

    Args:
        figure: the figure's name, for messages.
        lo: the free joints' own lower limits, shape (dof,).
        hi: their upper limits, shape (dof,).
        mimics: mimic joint → (index k in θ, multiplier, offset), resolved.
        joint: name → :class:`Joint`.
        names: the names of θ's entries.

    Raises:
        FigureError: a mimic joint held outside its limits, or no θ_k that keeps it within them.
    """
    for name, (k, a, b) in mimics.items():
        j = joint(name)
        mlo, mhi = j.lower[0], j.upper[0]
        if a == 0.0:
            if not mlo <= b <= mhi:
                raise FigureError(
                    f"figure {figure!r}: mimic joint {name!r} is held at its "
                    f"offset {b}, outside its limits [{mlo}, {mhi}]"
                )
            continue
        ends = sorted(((mlo - b) / a, (mhi - b) / a))
        lo[k], hi[k] = max(lo[k], ends[0]), min(hi[k], ends[1])
        if lo[k] > hi[k]:
            raise FigureError(
                f"figure {figure!r}: mimic joint {name!r} ({a:g} × {names[k]} + {b:g}) cannot "
                f"stay within its limits [{mlo}, {mhi}] while {names[k]} stays within its own: "
                "no joint vector is feasible"
            )
    return lo, hi


def with_free_mimic_joints(figure: Figure) -> Figure:
    """``figure`` with every mimic joint made a free coordinate of its own.

    The couplings are kept in ``meta["mimic"]``; a figure without mimic joints comes back as is.
    """
    if not figure.mimics:
        return figure
    coupled = {j.name: j.mimic for j in figure.joints if j.mimic}
    meta = {**figure.meta, "mimic": {**figure.meta.get("mimic", {}), **coupled}}
    joints = tuple(dataclasses.replace(j, mimic=None) if j.mimic else j for j in figure.joints)
    return dataclasses.replace(figure, joints=joints, meta=meta)
