"""A run's numbers beside a reference run's (``make quickstart`` against the committed
``reports/quickstart``): per solver and figure, the cases, the success rate and the median solve
time of each, and the ratio of the times — the same summary as ``nlpik show``
(:func:`nlpik.experiments.summary.summarize`) for both, rows matched by solver label and group.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from nlpik.experiments.summary import read_results, summarize


def comparison(run_dir: str | Path, reference_dir: str | Path) -> pd.DataFrame:
    """One row per (solver_label, group) of either run: cases, success_rate and median_time
    [s] of the run (``_run``) and of the reference (``_ref``), and ``time_ratio`` run / ref."""
    new, _ = read_results(Path(run_dir))
    ref = pd.read_parquet(Path(reference_dir) / "results.parquet")
    keys = ["solver_label", "group"]
    cols = ["cases", "success_rate", "median_time"]
    out = summarize(new)[keys + cols].merge(
        summarize(ref)[keys + cols], on=keys, how="outer", suffixes=("_run", "_ref")
    )
    out["time_ratio"] = out["median_time_run"] / out["median_time_ref"]
    return out


def print_comparison(run_dir: str | Path, reference_dir: str | Path) -> None:
    """Print :func:`comparison` as a table, with where and on what the reference was run."""
    from rich.console import Console
    from rich.table import Table

    table = comparison(run_dir, reference_dir)
    meta_path = Path(reference_dir) / "run.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    machine = meta.get("machine") or {}
    where = ", ".join(
        str(v) for v in (machine.get("cpu"), machine.get("cores"), meta.get("nlpik_version")) if v
    )
    out = Table(
        title=f"this run ({run_dir}) against the reference ({reference_dir})",
        caption="times depend on the machine"
        + (f"; the reference ran on {where}" if where else "")
        + "; success rates should agree",
    )
    for col in ("solver", "group", "cases", "success run / ref", "median time run / ref", "ratio"):
        out.add_column(col, justify="left" if col in ("solver", "group") else "right")

    def pct(v) -> str:
        return "-" if pd.isna(v) else f"{100 * v:.0f} %"

    def ms(v) -> str:
        return "-" if pd.isna(v) else f"{1e3 * v:.3g} ms"

    for r in table.itertuples():
        cases = f"{0 if pd.isna(r.cases_run) else int(r.cases_run)} / " + (
            "-" if pd.isna(r.cases_ref) else str(int(r.cases_ref))
        )
        out.add_row(
            str(r.solver_label),
            str(r.group),
            cases,
            f"{pct(r.success_rate_run)} / {pct(r.success_rate_ref)}",
            f"{ms(r.median_time_run)} / {ms(r.median_time_ref)}",
            "-" if pd.isna(r.time_ratio) else f"{r.time_ratio:.2f}x",
        )
    Console(width=160).print(out)
