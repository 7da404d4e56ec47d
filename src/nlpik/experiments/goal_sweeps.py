"""Sweeps inside a ``[[goal_sets]]`` entry: goal weights, success tolerances, the hard tolerance.

A list where a number is expected sweeps it, as a list of solver settings does::

    goals = ["pose:tip", { kind = "position", site = "mid", weight = [0.1, 1, 10] }]
    tolerances = { position = [1e-3, 1e-4] }
    hard_tolerance = [0, 1e-3]

The entry expands into one goal set per combination, named after what it sweeps —
``tip[w1=0.1,position=0.001]`` (``w<i>``: goal i's weight) — so each is its own problem in the
cases, the results (``goal_set``) and the reports, which never pool goal sets.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Any

from nlpik.config.validate import Source, Table, join, type_name
from nlpik.experiments.specs import GoalSetSpec


def numbers_or_sweep(
    src: Source, path: str, value: Any, least: float = 0.0, strict: bool = False
) -> list[float]:
    """``value`` as a list of numbers >= ``least`` (> with ``strict``): a number, or a non-empty
    list of them (a sweep)."""
    values = value if isinstance(value, list) else [value]
    if not values:
        raise src.error(path, "an empty array sweeps over nothing; give at least one value")
    for j, v in enumerate(values):
        where = join(path, j) if isinstance(value, list) else path
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise src.error(
                where,
                f"must be a number (or an array of numbers to sweep); got {type_name(v)} {v!r}",
            )
        if v < least or (strict and v == least) or v != v:
            raise src.error(where, f"must be {'>' if strict else '>='} {least:g}; got {v!r}")
    return [float(v) for v in values]


def swept_tolerances(src: Source, t: Table, key: str) -> dict[str, list[float]]:
    """The success-tolerance table at ``key``: measure -> its values (one, or several to sweep),
    each > 0."""
    from nlpik.measures import MEASURES

    tol = Table(src, t.get(key, "table", {}), t.at(key), tuple(MEASURES))
    return {k: numbers_or_sweep(src, tol.at(k), v, 0.0, strict=True) for k, v in tol.data.items()}


def _fmt(v: float) -> str:
    return f"{v:g}"


def expand(
    spec: GoalSetSpec,
    weights: dict[int, list[float]],
    tolerances: dict[str, list[float]],
    hard_tolerances: list[float],
) -> tuple[GoalSetSpec, ...]:
    """One goal set per combination of the swept values (``spec`` alone when nothing sweeps)."""
    axes: list[tuple[str, list[float]]] = [(f"w{i}", v) for i, v in sorted(weights.items())]
    axes += [(m, v) for m, v in tolerances.items()]
    axes += [("hard_tolerance", hard_tolerances)]
    out = []
    for combo in itertools.product(*(values for _, values in axes)):
        chosen = dict(zip([name for name, _ in axes], combo, strict=True))
        template = tuple(
            {**d, "weight": chosen[f"w{i}"]} if f"w{i}" in chosen else dict(d)
            for i, d in enumerate(spec.template)
        )
        swept = {name: chosen[name] for name, values in axes if len(values) > 1}
        name = spec.name + (
            "[" + ",".join(f"{k}={_fmt(v)}" for k, v in swept.items()) + "]" if swept else ""
        )
        out.append(
            dataclasses.replace(
                spec,
                name=name,
                template=template,
                swept=swept,
                hard_tolerance=chosen["hard_tolerance"],
                tolerances={m: chosen[m] for m in tolerances},
            )
        )
    return tuple(out)
