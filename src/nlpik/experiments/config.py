"""Experiment configs (TOML): read, apply ``--set`` overrides, validate into frozen dataclasses.

::

    [experiment]      name, description, repetitions, time_limit [s], max_iter, tolerances,
                      executor, restarts (equal start terms), ...
    [[figures]]       name = "chain-7" (built-in, params = {...}) or file = "arm.urdf" (relative
                      to the config file); optional label
    [[goal_sets]]     name, figures (labels; default all), goals (template: "kind:site" or
                      tables), generator = reachable | beyond | conflict | file, targets, seed,
                      hard (goal indices), linear (rows by coordinate name), equal (coordinate
                      groups), tolerances, hard_tolerance
    [starts]          kinds = ["rest", "random", "given"], seeds (one random start each), q
    [[solvers]]       name (default "auto"), settings (a list value is a sweep; restarts =
                      true|false for any back end), label; no [[solvers]] at all runs auto alone
    [report]          shift [s] of the shifted geometric means, penalty [s] of each failure

List-valued figure params and solver settings expand to a cartesian product (a setting whose
default is itself a list sweeps only over a list of lists).  Every error names the file, the key
path (``solvers[2].settings.max_iter``) and the valid choices.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

from nlpik.config.overrides import read_config
from nlpik.config.validate import (
    Source,
    Table,
    join,
    non_negative,
    numbers,
    one_of,
    positive,
    tolerances,
    type_name,
    unique,
)
from nlpik.errors import NlpikError, choices, did_you_mean, unknown
from nlpik.experiments.config_goals import goal_set
from nlpik.experiments.config_solvers import solvers as _solvers
from nlpik.experiments.specs import (
    EXECUTORS,
    START_KINDS,
    Config,
    ExperimentSpec,
    FigureSpec,
    GoalSetSpec,
    ReportSpec,
    SolverSpec,
    StartSpec,
)

__all__ = [
    "Config",
    "ExperimentSpec",
    "FigureSpec",
    "GoalSetSpec",
    "SolverSpec",
    "StartSpec",
    "load_config",
]


# ---- loading ---------------------------------------------------------------------------------
def load_config(
    path: str | Path, overrides: list[str] | tuple[str, ...] = (), text: str | None = None
) -> Config:
    """Read ``path`` (or ``text`` standing for it), apply ``--set`` overrides, validate."""
    path, src, text, data = read_config(path, overrides, text)
    return _validate(src, path, text, tuple(overrides), data)


def _validate(src: Source, path: Path, text: str, overrides: tuple[str, ...], data: dict) -> Config:
    top = Table(
        src, data, "", ("experiment", "figures", "goal_sets", "starts", "solvers", "report")
    )
    experiment = _experiment(src, data.get("experiment", {}), path)
    figures = _figures(src, _array(top, "figures"), path.parent)
    entries = [
        (join("goal_sets", i), goal_set(src, t, join("goal_sets", i), figures, path.parent))
        for i, t in enumerate(_array(top, "goal_sets"))
    ]
    unique(src, [(where, g.name) for where, sets in entries for g in sets], "goal set name")
    goal_sets = tuple(g for _, sets in entries for g in sets)
    starts = _starts(src, data.get("starts", {}), figures)
    # no [[solvers]] table: the default back end, auto
    solvers = _solvers(
        src, _array(top, "solvers") if "solvers" in data else [{"name": "auto"}], experiment
    )
    report = _report(src, data.get("report", {}), experiment, solvers)
    return Config(
        str(path), text, overrides, data, experiment, figures, goal_sets, starts, solvers, report
    )


def _report(src: Source, data: Any, experiment: ExperimentSpec, solvers) -> ReportSpec:
    """The ``[report]`` table: a shift > 0 [s]; a penalty not below any time limit of the study
    (a failure must not cost less than a slow success)."""
    t = Table(src, data, "report", [f for f in ReportSpec.__dataclass_fields__])
    shift = t.get(
        "shift",
        "float",
        None,
        lambda v: (
            None
            if 0 < v < float("inf")
            else "must be a time > 0 [s] (added to every solve time before the geometric mean)"
        ),
    )
    penalty = t.get(
        "penalty",
        "float",
        None,
        lambda v: None if 0 < v < float("inf") else "must be a time > 0 [s]",
    )
    limits = [experiment.time_limit] + [
        float(s.settings["time_limit"]) for s in solvers if s.settings.get("time_limit")
    ]
    if penalty is not None and penalty < max(limits):
        raise t.error(
            "penalty",
            f"{penalty:g} s is below the study's time limit {max(limits):g} s; give a penalty >= "
            f"{max(limits):g} s (the time each failed solve counts at)",
        )
    return ReportSpec(shift, penalty)


def _array(top: Table, key: str) -> list:
    value = top.get(key, "list", default=None)
    if not value:
        raise top.error(key if key in top else None, f"give at least one [[{key}]] table")
    for i, item in enumerate(value):
        if not isinstance(item, dict):
            raise top.error(
                None, f"{join(key, i)}: must be a table; got {type_name(item)} {item!r}"
            )
    return value


def _experiment(src: Source, data: Any, path: Path) -> ExperimentSpec:
    t = Table(src, data, "experiment", [f for f in ExperimentSpec.__dataclass_fields__])
    return ExperimentSpec(
        name=t.get(
            "name",
            "str",
            path.stem,
            lambda v: (
                None if v.strip() and "/" not in v else "must be a non-empty name without '/'"
            ),
        ),
        description=t.get("description", "str", ""),
        repetitions=t.get("repetitions", "int", 1, lambda v: None if v >= 1 else "must be >= 1"),
        time_limit=t.get("time_limit", "float", 10.0, positive),
        max_iter=t.get("max_iter", "int", 1000, lambda v: None if v >= 1 else "must be >= 1"),
        tolerances=tolerances(src, t, "tolerances"),
        executor=t.get("executor", "str", "serial", one_of(EXECUTORS)),
        workers=t.get(
            "workers", "int", 0, lambda v: None if v >= 0 else "must be >= 0 (0: all cores)"
        ),
        timeout_factor=t.get(
            "timeout_factor", "float", 3.0, lambda v: None if v >= 1 else "must be >= 1"
        ),
        timeout_margin=t.get("timeout_margin", "float", 10.0, non_negative),
        build_timeout=t.get("build_timeout", "float", 600.0, positive),
        chunk_size=t.get("chunk_size", "int", 500, lambda v: None if v >= 1 else "must be >= 1"),
        chunk_seconds=t.get("chunk_seconds", "float", 5.0, positive),
        history=t.get("history", "bool", True),
        time_evals=t.get("time_evals", "bool", False),
        restarts=t.get("restarts", "bool", None),
    )


# ---- figures ---------------------------------------------------------------------------------
def _figures(src: Source, tables: list, base: Path) -> tuple[FigureSpec, ...]:
    from nlpik.figure.io import load_figure

    out: list[tuple[str, FigureSpec]] = []
    for i, data in enumerate(tables):
        t = Table(src, data, join("figures", i), ("name", "file", "params", "label"))
        if ("name" in t) == ("file" in t):
            raise t.error(
                None,
                'give either name = "<built-in>" (e.g. "chain-7", "humanoid") or file = "<path>"',
            )
        key = "name" if "name" in t else "file"
        spec = t.get(key, "str")
        source = spec if key == "name" else str((base / spec).resolve())
        params = t.get("params", "table", {})
        keys = list(params)
        grids = [v if isinstance(v, list) else [v] for v in params.values()]
        combos = list(itertools.product(*grids))
        label = t.get("label", "str", None)
        if label is not None and len(combos) > 1:
            raise t.error(
                "label",
                f"a label names one figure, but params sweep {len(combos)} figures; drop the label",
            )
        built = []
        for combo in combos:
            p = dict(zip(keys, combo, strict=True))
            try:
                fig = load_figure(source, **p)
            except NlpikError as exc:
                raise t.error(key, str(exc)) from None
            except OSError as exc:
                raise t.error(key, f"cannot read {source}: {exc}") from None
            swept = {k: v for k, v, g in zip(keys, combo, grids, strict=True) if len(g) > 1}
            built.append((fig, p, swept))
        # The figure's own name labels it (chain-3, chain-4) unless a sweep leaves names equal.
        names = [label or fig.name for fig, _, _ in built]
        distinct = len(set(names)) == len(names)
        for name, (fig, p, swept) in zip(names, built, strict=True):
            if swept and not distinct:
                name += "[" + ",".join(f"{k}={v}" for k, v in swept.items()) + "]"
            out.append(
                (
                    t.path,
                    FigureSpec(
                        name,
                        source,
                        p,
                        fig.dof,
                        tuple(fig.site_index),
                        tuple(fig.dof_names),
                        tuple(fig.meta.get("links_not_sites", ())),
                    ),
                )
            )
    unique(
        src,
        [(path, f.label) for path, f in out],
        "figure label",
        'give each a distinct label = "..."',
    )
    return tuple(f for _, f in out)


# ---- starts ----------------------------------------------------------------------------------
def _starts(src: Source, data: Any, figures: tuple[FigureSpec, ...]) -> tuple[StartSpec, ...]:
    t = Table(src, data, "starts", ("kinds", "seeds", "q"))
    kinds = t.get("kinds", "list", ["rest"])
    if not kinds:
        raise t.error("kinds", f"give at least one start kind; valid: {choices(START_KINDS)}")
    for i, k in enumerate(kinds):
        if k not in START_KINDS:
            raise src.error(
                join(t.at("kinds"), i),
                f"unknown start kind {k!r}{did_you_mean(k, START_KINDS)}; "
                f"valid: {choices(START_KINDS)}",
            )
    seeds = t.get("seeds", "list", [0])
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise src.error(join(t.at("seeds"), i), f"a seed must be an integer >= 0; got {s!r}")
    out = []
    for k in dict.fromkeys(kinds):
        if k == "rest":
            out.append(StartSpec("rest"))
        elif k == "random":
            out.extend(StartSpec("random", s) for s in dict.fromkeys(seeds))
        else:
            out.append(StartSpec("given", -1, _given_q(src, t, figures)))
    return tuple(out)


def _given_q(src: Source, t: Table, figures: tuple[FigureSpec, ...]) -> dict:
    if "q" not in t:
        raise t.error(
            None, 'kind "given" needs q = [...] (all figures) or q = {<figure label> = [...]}'
        )
    q = t.data["q"]
    per = q if isinstance(q, dict) else {f.label: q for f in figures}
    out = {}
    for f in figures:
        if f.label not in per:
            raise t.error(
                "q", f"no start for figure {f.label!r}; give q.{f.label} = [...] ({f.dof} numbers)"
            )
        out[f.label] = numbers(
            src, join(t.at("q"), f.label) if isinstance(q, dict) else t.at("q"), per[f.label], f.dof
        )
    for label in per:
        if label not in out:
            raise src.error(
                join(t.at("q"), label), unknown("figure", label, [f.label for f in figures])
            )
    return out
