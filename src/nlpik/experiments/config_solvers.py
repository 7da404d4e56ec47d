"""The ``[[solvers]]`` part of an experiment config: registered back ends, settings checked against
their defaults, list values expanded into a grid, unique labels."""

from __future__ import annotations

import itertools
import re
from typing import Any

from nlpik.config.validate import Source, Table, join, type_name, unique
from nlpik.errors import NlpikError, choices, did_you_mean
from nlpik.experiments.specs import ExperimentSpec, SolverSpec


# ---- solvers ---------------------------------------------------------------------------------
def solvers(src: Source, tables: list, experiment: ExperimentSpec) -> tuple[SolverSpec, ...]:
    """The ``[[solvers]]`` tables as solver specs, one per combination of swept settings."""
    from nlpik.solvers import COMMON_SETTINGS, get_solver, resolve_settings, solver_names
    from nlpik.solvers.base import canonical_settings

    out: list[tuple[str, SolverSpec]] = []
    for i, data in enumerate(tables):
        t = Table(src, data, join("solvers", i), ("name", "settings", "label"))
        name = t.get("name", "str", "auto")
        if name not in solver_names():
            raise t.error(
                "name",
                f"unknown solver {name!r}{did_you_mean(name, solver_names())}; "
                f"registered solvers: {choices(solver_names(), limit=60)}",
            )
        cls = get_solver(name)
        ok, why = cls.available()
        if not ok:
            raise t.error("name", f"solver {name!r} is not available here: {why}")
        defaults = {**COMMON_SETTINGS, **cls.settings}
        # restarts: the start terms, a setting of every back end (equal_terms)
        defaults.setdefault("restarts", False)
        spath = t.at("settings")
        raw = t.get("settings", "table", {})
        for k in raw:
            if k not in defaults and k not in cls.aliases:
                raise src.error(
                    join(spath, k),
                    f"unknown setting for {name!r}{did_you_mean(k, defaults)}; "
                    f"valid: {choices(sorted(defaults), limit=60)}",
                )
        try:
            # old names (restarts' budget) as the current ones
            settings = canonical_settings(cls, raw)
        except NlpikError as exc:
            raise src.error(spath, str(exc)) from None
        keys = list(settings)
        extra = cls.setting_choices
        grids = [
            _grid(src, join(spath, k), settings[k], defaults[k], extra.get(k, ())) for k in keys
        ]
        label = t.get(
            "label",
            "str",
            name,
            lambda v: (
                None if v.strip() and "/" not in v else "must be a non-empty name without '/'"
            ),
        )
        for combo in itertools.product(*grids):
            chosen = dict(zip(keys, combo, strict=True))
            chosen.setdefault("time_limit", experiment.time_limit)
            # one iteration budget for every back end
            chosen.setdefault("max_iter", experiment.max_iter)
            chosen.setdefault("history", experiment.history)
            chosen.setdefault("time_evals", experiment.time_evals)
            runs, chosen = _equal_terms(src, t, name, cls, chosen, experiment)
            try:
                resolved = resolve_settings(get_solver(runs), chosen)
            except NlpikError as exc:
                bad = next((k for k in keys if re.search(rf"\b{re.escape(k)}\b", str(exc))), None)
                raise src.error(join(spath, bad) if bad else spath, str(exc)) from None
            swept = {k: v for k, v, g in zip(keys, combo, grids, strict=True) if len(g) > 1}
            full = label + (
                "[" + ",".join(f"{k}={_fmt(v)}" for k, v in swept.items()) + "]" if swept else ""
            )
            out.append((t.path, SolverSpec(runs, full, resolved, swept)))
    unique(
        src,
        [(p, s.label) for p, s in out],
        "solver label",
        'give each [[solvers]] entry a distinct label = "..."',
    )
    return tuple(s for _, s in out)


def _equal_terms(
    src: Source, t: Table, name: str, cls, chosen: dict, experiment: ExperimentSpec
) -> tuple[str, dict]:
    """(the back end that runs, its settings) for entry ``t`` of back end ``name`` under the
    experiment's and the entry's start terms (:mod:`~nlpik.experiments.equal_terms`); a back end
    that cannot take them is a one-line error at the key that asked."""
    from nlpik.experiments.equal_terms import NATIVE_RESTARTS, start_terms_refusal, with_restarts

    own = "restarts" in chosen
    restarts = chosen.get("restarts") if own else experiment.restarts
    if name not in NATIVE_RESTARTS:
        chosen.pop("restarts", None)
    where = join(t.at("settings"), "restarts") if own else "experiment.restarts"
    if restarts is not None and (why := start_terms_refusal(name, bool(restarts))):
        raise src.error(where, why)
    if restarts is None:
        return name, chosen
    return with_restarts(name, chosen, bool(restarts))


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"  # as in the TOML it came from
    return repr(v) if isinstance(v, str) else str(v)


def _grid(src: Source, path: str, value: Any, default: Any, extra: tuple = ()) -> list:
    """The values a setting sweeps over; each checked against the type of its default (or one of
    the ``extra`` values its back end also takes)."""
    list_default = isinstance(default, (list, tuple))
    if isinstance(value, list) and (
        not list_default or (value and all(isinstance(v, list) for v in value))
    ):
        if not value:
            raise src.error(path, "an empty array sweeps over nothing; give at least one value")
        values = value
    else:
        values = [value]
    for j, v in enumerate(values):
        where = join(path, j) if len(values) > 1 or values is value else path
        if not any(v == x and type(v) is type(x) for x in extra):
            _check_setting(src, where, v, default)
    return values


def _check_setting(src: Source, path: str, value: Any, default: Any) -> None:
    if default is None:
        return
    number = (int, float)
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, number) and not isinstance(value, bool)
    elif isinstance(default, str):
        ok = isinstance(value, str)
    elif isinstance(default, dict):
        ok = isinstance(value, dict)
    elif isinstance(default, (list, tuple)):
        ok = isinstance(value, list)
    else:
        ok = True
    if not ok:
        raise src.error(
            path,
            f"must be {type_name(default)} like the default {default!r}; got {type_name(value)} "
            f"{value!r}",
        )
