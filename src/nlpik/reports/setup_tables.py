"""The tables a report opens with, from run.json and the result rows: versions, machine, run
settings, solver settings and the success tolerances in force."""

from __future__ import annotations

import json

import pandas as pd

from nlpik.measures import DEFAULT_TOLERANCES, MEASURES
from nlpik.reports.document import Block, Details, Heading, Note, Paragraph, Table
from nlpik.reports.tables import label_backends, label_settings, settings_summary


def _value(v) -> str:
    return v if isinstance(v, str) else json.dumps(v, sort_keys=True)


def key_value_table(d: dict, key: str = "property", value: str = "value") -> Table:
    """A two-column table of a flat mapping (nested values as JSON)."""
    return Table([key, value], [[f"`{k}`", _value(v)] for k, v in d.items()])


def shown_path(path: str, base: str | None = None) -> str:
    """``path`` relative to ``base`` (default: the current directory) when it lies below it."""
    from pathlib import Path

    try:
        return str(Path(path).resolve().relative_to(Path(base or ".").resolve()))
    except ValueError:
        return str(path)


def run_summary(meta: dict, run_path: str) -> Paragraph:
    """One sentence: where, what config, which commit, when, how many cases."""
    parts = [f"Run directory `{shown_path(run_path)}`"]
    if meta.get("config_path"):
        parts.append(f"config `{shown_path(meta['config_path'], meta.get('cwd'))}`")
    if meta.get("overrides"):
        parts.append("overrides " + ", ".join(f"`{o}`" for o in meta["overrides"]))
    if meta.get("git_commit"):
        dirty = " (with uncommitted changes)" if meta.get("git_dirty") else ""
        parts.append(f"git commit `{str(meta['git_commit'])[:12]}`{dirty}")
    if meta.get("started"):
        parts.append(
            f"started {meta['started']}, "
            + (f"finished {meta['finished']}" if meta.get("finished") else "not finished")
        )
    if meta.get("n_cases") is not None:
        parts.append(f"{meta.get('n_done', '?')} of {meta['n_cases']} cases done")
    if meta.get("executor"):
        w = meta.get("workers")
        parts.append(
            f"executor {meta['executor']}" + (f" ({w} worker{'s' if w != 1 else ''})" if w else "")
        )
    return Paragraph("; ".join(parts) + ".")


def tolerance_table(meta: dict) -> tuple[Table, str]:
    """Success tolerances per goal set (defaults ← experiment ← goal set) and a sentence on where
    they came from."""
    defaults = dict(DEFAULT_TOLERANCES)
    cr = meta.get("config_resolved") or {}
    exp = cr.get("experiment") or {}
    base = exp.get("tolerances") or cr.get("tolerances") or {}
    goal_sets = cr.get("goal_sets") or []
    measures = list(MEASURES)
    cols = ["goal set"] + [f"{m} [{MEASURES[m].unit}]" for m in measures] + ["hard-goal tolerance"]
    rows = []
    for gs in goal_sets or [{"name": "(all)"}]:
        tol = {**defaults, **base, **(gs.get("tolerances") or {})}
        hard = gs.get("hard_tolerance")
        rows.append(
            [str(gs.get("name", "?"))]
            + [f"{tol[m]:g}" if m in tol else "–" for m in measures]
            + ["–" if hard is None else f"{float(hard):g}"]
        )
    src = [f"nlpik defaults {json.dumps(defaults)}"]
    if base:
        src.append(f"the experiment's `tolerances` {json.dumps(base, sort_keys=True)}")
    if any(gs.get("tolerances") for gs in goal_sets):
        src.append("each goal set's own `tolerances`")
    how = (
        "A solve succeeds when, on forward kinematics recomputed at the returned joints, every "
        "goal's error is within these tolerances and no joint limit or constraint is violated by "
        "more than the `constraint` tolerance. Tolerances: " + ", overridden by ".join(src) + "."
    )
    if not cr:
        how += " run.json records no resolved config, so the defaults are shown."
    return Table(cols, rows, numeric=set(range(1, len(cols)))), how


def _pairs(d: dict[str, str]) -> str:
    return ", ".join(f"`{k}={v}`" for k, v in d.items())


def solver_settings_blocks(meta: dict, results: pd.DataFrame) -> list[Block]:
    """One row per solver label with the settings worth reading (those that differ from the
    defaults or were swept, :func:`~nlpik.reports.tables.settings_summary`), the ones every label
    shares said once above, and every resolved setting folded away below."""
    full = label_settings(results)
    if not any(full.values()):
        return [Note("The results record no solver settings.")]
    entries = (meta.get("config_resolved") or {}).get("solvers") or []
    swept = {
        str(e.get("label")): list(e.get("swept") or {}) for e in entries if isinstance(e, dict)
    }
    common, shown = settings_summary(results, swept)
    backend = label_backends(results)
    # a label is not its back end's name
    named = any(backend.get(label, label) != label for label in shown)
    blocks: list[Block] = []
    if common:
        blocks.append(Paragraph(f"Every solver label ran with {_pairs(common)}."))
    rows = [
        [label, *([f"`{backend.get(label, '–')}`"] if named else []), _pairs(row) or "– (defaults)"]
        for label, row in shown.items()
    ]
    blocks.append(
        Table(
            ["solver", *(["back end"] if named else []), "settings"],
            rows,
            caption=(
                "Settings that differ from the defaults (nlpik's common defaults for `max_iter`, "
                "`time_limit`, `tol`, `history` and `strict`; the back end's own for the others) "
                "or that the config sweeps; values as JSON, `time_limit` [s] per solve. Every "
                "resolved setting is listed below."
            ),
        )
    )
    blocks.append(
        Details(
            "Resolved settings of each solver label, as recorded with its results",
            [Table(["solver", "settings"], [[label, _pairs(row)] for label, row in full.items()])],
        )
    )
    return blocks


def ran_settings(meta: dict) -> dict:
    """The ``[experiment]`` settings as they ran: the executor and workers that the run used (the
    command line's ``--executor``/``--workers`` win over the config, and 0 workers means all
    cores), with the config's value beside where it differs."""
    exp = (meta.get("config_resolved") or {}).get("experiment") or {}
    out = {k: v for k, v in exp.items() if k not in ("name", "description", "tolerances")}
    serial = meta.get("executor", out.get("executor")) == "serial"
    for key in ("executor", "workers"):
        if (
            meta.get(key) is not None
            and key in out
            and meta[key] != out[key]
            and not (serial and key == "workers")
        ):
            out[key] = f"{meta[key]} (config: {out[key]})"
        elif meta.get(key) is not None:
            out[key] = meta[key]
    return out


def setup_blocks(meta: dict, results: pd.DataFrame) -> list[Block]:
    """Versions, machine, run settings, solver settings and tolerances."""
    blocks: list[Block] = [Heading(2, "Setup")]
    versions = meta.get("versions") or {}
    blocks.append(Heading(3, "Versions"))
    blocks.append(
        key_value_table(versions, "package", "version")
        if versions
        else Note("run.json records no package versions.")
    )
    machine = meta.get("machine") or {}
    blocks.append(Heading(3, "Machine"))
    blocks.append(
        key_value_table(machine) if machine else Note("run.json records no machine information.")
    )
    run_settings = ran_settings(meta)
    if run_settings:
        blocks.append(Heading(3, "Run settings"))
        blocks.append(key_value_table(run_settings, "setting"))
    blocks.append(Heading(3, "Solver settings"))
    blocks += solver_settings_blocks(meta, results)
    blocks.append(Heading(3, "Tolerances"))
    table, how = tolerance_table(meta)
    blocks += [table, Paragraph(how)]
    return blocks
