"""The ``[[goal_sets]]`` part of an experiment config: goal templates, generators, targets from a
file, hard goals, linear rows by coordinate name, tolerances."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from nlpik.config.validate import (
    Source,
    Table,
    join,
    non_negative,
    numbers,
    one_of,
    type_name,
)
from nlpik.errors import ConfigError, NlpikError, choices, closest, did_you_mean
from nlpik.experiments.goal_sweeps import expand, numbers_or_sweep, swept_tolerances
from nlpik.experiments.specs import GENERATORS, FigureSpec, GoalSetSpec
from nlpik.figure.figure import no_site_message


# ---- goal sets -------------------------------------------------------------------------------
def _template(src: Source, t: Table, key: str) -> tuple[dict, ...]:
    """The goal template at ``key``: ``"kind:site"`` strings or tables of kind, site, weight and the
    kind's own template keys (:attr:`~nlpik.goals.base.Goal.template_keys`)."""
    from nlpik.goals import GOAL_KINDS
    from nlpik.goals.registry import template_keys

    extra = template_keys()
    items = t.get(key, "list")
    if not items:
        raise t.error(key, 'give at least one goal ("kind:site" or a table {kind, site, ...})')
    out = []
    for i, item in enumerate(items):
        path = join(t.at(key), i)
        if isinstance(item, str):
            kind, _, site = item.partition(":")
            d = {"kind": kind} | ({"site": site} if site else {})
        elif isinstance(item, dict):
            d = dict(Table(src, item, path, ("kind", "site", "weight", *extra)).data)
        else:
            raise src.error(
                path, f'must be a "kind:site" string or a table; got {type_name(item)} {item!r}'
            )
        kind = d.get("kind")
        if kind not in GOAL_KINDS:
            raise src.error(
                path,
                f"unknown goal kind {kind!r}{did_you_mean(kind, GOAL_KINDS)}; "
                f"valid kinds: {choices(GOAL_KINDS)}",
            )
        cls = GOAL_KINDS[kind]
        if cls.takes_site() and not isinstance(d.get("site"), str):
            raise src.error(path, f'a {kind} goal needs a site ("{kind}:<site>")')
        for k in d:
            if k in extra and k not in cls.template_keys:
                takers = [name for name, c in GOAL_KINDS.items() if k in c.template_keys]
                raise src.error(
                    join(path, k), f"applies to {' and '.join(takers)} goals, not {kind}"
                )
        for k, n in {"weight": 1, **cls.template_keys}.items():
            if k not in d:
                continue
            if k == "weight":  # a number, or an array of numbers: a sweep (goal_sweeps)
                d[k] = numbers_or_sweep(src, join(path, k), d[k])
                d[k] = d[k] if isinstance(item.get(k), list) else d[k][0]
            elif isinstance(n, str):  # a kind's key of another type: "number", "name", ...
                d[k] = _typed(src, join(path, k), d[k], n)
            elif n > 1:
                d[k] = numbers(src, join(path, k), d[k], n)
            elif isinstance(d[k], bool) or not isinstance(d[k], (int, float)) or d[k] < 0:
                raise src.error(join(path, k), f"must be a number >= 0; got {d[k]!r}")
        out.append(d)
    return tuple(out)


def _typed(src: Source, path: str, value, tag: str):
    """A template key of type ``tag`` (:attr:`~nlpik.goals.base.Goal.template_keys`): "number"
    (any finite number), "bool", "name" (a string), "names" (a list of them) or "any" (checked by
    the goal kind itself when the goals are drawn)."""
    ok = {
        "number": isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value),
        "bool": isinstance(value, bool),
        "name": isinstance(value, str) and bool(value),
        "names": isinstance(value, list) and all(isinstance(v, str) and v for v in value),
        "any": True,
    }[tag]
    if not ok:
        raise src.error(path, f"must be a {tag}; got {value!r}")
    return tuple(value) if tag == "names" else value


def _file_targets(src: Source, t: Table, base: Path) -> tuple[str, tuple[tuple[dict, ...], ...]]:
    """Targets from a TOML file: ``[[target]]`` tables each with ``[[target.goal]]``, or
    ``[[goal]]`` (one target)."""
    from nlpik.goals import goal_from_dict

    if "file" not in t:
        raise t.error(None, 'generator = "file" needs file = "<targets.toml>"')
    path = (base / t.get("file", "str")).resolve()
    fsrc = Source(str(path))
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise t.error("file", f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise t.error("file", f"{path} is not valid TOML: {exc}") from None
    if "target" in data:
        raw = [
            (join("target", i), (tt or {}).get("goal", [])) for i, tt in enumerate(data["target"])
        ]
    elif "goal" in data:
        raw = [("", data["goal"])]
    else:
        raise t.error(
            "file", f"{path} holds no [[target]] (with [[target.goal]]) or [[goal]] tables"
        )
    targets, first = [], None
    for where, goals in raw:
        if not isinstance(goals, list) or not goals:
            raise fsrc.error(where or "goal", "a target needs at least one goal table")
        parsed = []
        for j, g in enumerate(goals):
            gpath = join(join(where, "goal") if where else "goal", j)
            try:
                goal, _ = goal_from_dict(g, where=gpath)
            except NlpikError as exc:
                raise ConfigError(f"{path}: {exc}") from None
            parsed.append(goal.structure())
        if first is None:
            first = parsed
        elif parsed != first:
            raise fsrc.error(
                where, "every target must have the same goals (kinds, sites, order) as the first"
            )
        targets.append(tuple(dict(g) for g in goals))
    return str(path), tuple(targets)


def goal_set(
    src: Source, data: dict, path: str, figures: tuple[FigureSpec, ...], base: Path
) -> tuple[GoalSetSpec, ...]:
    """The goal set(s) of one ``[[goal_sets]]`` entry: one, or one per combination of what it sweeps
    (goal weights, tolerances, the hard tolerance: :mod:`~nlpik.experiments.goal_sweeps`)."""
    t = Table(
        src,
        data,
        path,
        (
            "name",
            "figures",
            "goals",
            "generator",
            "targets",
            "seed",
            "hard",
            "linear",
            "equal",
            "tolerances",
            "hard_tolerance",
            "factor",
            "file",
            "batch",
        ),
    )
    name = t.get(
        "name",
        "str",
        check=lambda v: (
            None if v.strip() and "/" not in v else "must be a non-empty name without '/'"
        ),
    )
    labels = [f.label for f in figures]
    applies = t.get("figures", "list", labels)
    for i, label in enumerate(applies):
        if label not in labels:
            raise src.error(
                join(t.at("figures"), i),
                f"unknown figure {label!r}{did_you_mean(label, labels)}; "
                f"valid figure labels: {closest(label, labels)}",
            )
    generator = t.get("generator", "str", "reachable", one_of(GENERATORS))
    file, file_targets, template = None, (), ()
    if generator == "file":
        if "goals" in t:
            raise t.error("goals", 'generator = "file" takes its goals from the file; drop goals')
        file, file_targets = _file_targets(src, t, base)
        n_targets = t.get(
            "targets",
            "int",
            len(file_targets),
            lambda v: (
                None
                if 1 <= v <= len(file_targets)
                else f"must be 1..{len(file_targets)} (the file's targets)"
            ),
        )
        file_targets = file_targets[:n_targets]
        sited = [(join("file", i), g.get("site")) for i, g in enumerate(file_targets[0])]
    else:
        if "file" in t:
            raise t.error("file", f'file applies to generator = "file", not {generator!r}')
        template = _template(src, t, "goals")
        n_targets = t.get("targets", "int", 1, lambda v: None if v >= 1 else "must be >= 1")
        sited = [(join(t.at("goals"), i), d.get("site")) for i, d in enumerate(template)]
    spec = GoalSetSpec(
        name=name,
        figures=tuple(applies),
        template=template,
        generator=generator,
        targets=n_targets,
        seed=t.get("seed", "int", 0, non_negative),
        hard=(),
        linear=tuple(_linear_rows(src, t)),
        equal=tuple(_equal_groups(src, t)),
        tolerances={},
        hard_tolerance=0.0,
        factor=t.get(
            "factor", "float", 1.5, lambda v: None if v > 1 else "must be > 1 (times the reach)"
        ),
        file=file,
        file_targets=file_targets,
        batch=_batch(src, t),
    )
    hard = t.get("hard", "list", [])
    for i, h in enumerate(hard):
        if isinstance(h, bool) or not isinstance(h, int) or not 0 <= h < spec.n_goals:
            raise src.error(
                join(t.at("hard"), i),
                f"must be a goal index 0..{spec.n_goals - 1}"
                + (
                    " (conflict: goals 2i and 2i+1 pair template goal i)"
                    if generator == "conflict"
                    else ""
                )
                + f"; got {h!r}",
            )
    object.__setattr__(spec, "hard", tuple(hard))
    for label in applies:
        fig = next(f for f in figures if f.label == label)
        for where, site in sited:
            if site is not None and site not in fig.sites:
                raise src.error(
                    where,
                    no_site_message(label, site, fig.sites, fig.links_not_sites)
                    + " (or limit the goal set with figures = [...])",
                )
        _check_linear(src, t, spec, fig)
    weights = {
        i: d["weight"] for i, d in enumerate(spec.template) if isinstance(d.get("weight"), list)
    }
    hard_tol = numbers_or_sweep(src, t.at("hard_tolerance"), t.data.get("hard_tolerance", 0.0))
    return expand(spec, weights, swept_tolerances(src, t, "tolerances"), hard_tol)


def _batch(src: Source, t: Table) -> dict:
    """``batch = true`` or ``batch = {block = N, starts = "random"}``: {} for no batch."""
    from nlpik.experiments.batches import DEFAULTS

    v = t.data.get("batch", False)
    if isinstance(v, bool):
        return dict(DEFAULTS) if v else {}
    # imported only here: the batch engine it lives in costs every other config 0.25 s to import
    from nlpik.batch.starts import STARTS

    if not isinstance(v, dict):
        raise t.error("batch", f"must be true, false or a table {{block, starts}}; got {v!r}")
    b = Table(src, v, t.at("batch"), ("block", "starts"))
    return {
        "block": b.get(
            "block", "int", DEFAULTS["block"], lambda n: None if n >= 1 else "must be >= 1"
        ),
        "starts": b.get("starts", "str", DEFAULTS["starts"], one_of(STARTS)),
    }


def _linear_rows(src: Source, t: Table) -> list[dict]:
    rows = t.get("linear", "list", [])
    out = []
    for i, row in enumerate(rows):
        r = Table(src, row, join(t.at("linear"), i), ("coeffs", "lb", "ub", "eq", "name"))
        coeffs = r.get("coeffs", "table")
        for k, v in coeffs.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise r.error("coeffs", f"{k!r}: a coefficient must be a number; got {v!r}")
        if "eq" in r and ("lb" in r or "ub" in r):
            raise r.error("eq", "give eq for an equality, or lb/ub, not both")
        d = {"coeffs": dict(coeffs), "name": r.get("name", "str", f"{t.at('linear')}[{i}]")}
        for k in ("lb", "ub", "eq"):
            if k in r:
                d[k] = r.get(k, "float")
        out.append(d)
    return out


def _equal_groups(src: Source, t: Table) -> list[tuple[str, ...]]:
    groups = t.get("equal", "list", [])
    for i, g in enumerate(groups):
        if not isinstance(g, list) or len(g) < 2 or not all(isinstance(x, str) for x in g):
            raise src.error(
                join(t.at("equal"), i),
                f"must be an array of two or more coordinate names; got {g!r}",
            )
    return [tuple(g) for g in groups]


def _check_linear(src: Source, t: Table, spec: GoalSetSpec, fig: FigureSpec) -> None:
    named = [
        (join(join(join(t.at("linear"), i), "coeffs"), n), n)
        for i, r in enumerate(spec.linear)
        for n in r["coeffs"]
    ]
    named += [
        (join(join(t.at("equal"), i), j), n)
        for i, g in enumerate(spec.equal)
        for j, n in enumerate(g)
    ]
    for where, name in named:
        if name not in fig.dof_names:
            raise src.error(
                where,
                f"figure {fig.label!r} has no coordinate "
                f"{name!r}{did_you_mean(name, fig.dof_names)}; valid: "
                f"{closest(name, fig.dof_names)}",
            )
