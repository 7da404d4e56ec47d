"""A report that can be checked against its data: the raw results written beside it, and where
they came from (the command and the commit).

:func:`write_data` puts ``results.parquet``, ``run.json`` and ``history.parquet`` (whole when
small, else a documented subset: :func:`thin_history`) into the report's directory, so every
number of the report can be recomputed from files committed with it, and ``nlpik report DIR``
redraws the report from them.  :func:`provenance_block` is the paragraph that says so, with the
command that made the run, the commit it ran at, and the command that made the report.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments.metadata import command_line
from nlpik.reports.document import Paragraph

#: Larger histories are committed as a subset (:func:`thin_history`) [rows].
MAX_HISTORY_ROWS = 50_000
#: Data files a report directory holds.
DATA_FILES = ("results.parquet", "history.parquet", "run.json")


def thin_history(hist: pd.DataFrame, first: int = 20, per_decade: int = 20) -> pd.DataFrame:
    """The rows of ``hist`` at iterations 0..``first`` of each solve, then at about ``per_decade``
    log-spaced iterations per decade, and at each solve's last iteration: what a convergence plot
    on a log axis draws, at a fraction of the rows."""
    it = hist["iteration"].to_numpy()
    last = hist.groupby("case_id")["iteration"].transform("max").to_numpy()
    top = int(it.max()) if it.size else 0
    grid = np.unique(
        np.round(
            np.geomspace(
                max(first, 1),
                max(top, first + 1),
                num=max(2, int(per_decade * np.log10(max(top, first + 1) / max(first, 1))) + 1),
            )
        ).astype(int)
    )
    keep = (it <= first) | np.isin(it, grid) | (it == last)
    return hist[keep].reset_index(drop=True)


def history_subset(
    hist: pd.DataFrame | None, max_rows: int = MAX_HISTORY_ROWS
) -> tuple[pd.DataFrame | None, str]:
    """(the history a report commits and draws from, a sentence on it): the whole history when it
    has at most ``max_rows`` rows, else :func:`thin_history` of it."""
    if hist is None:
        return None, "The run recorded no per-iteration history."
    if len(hist) <= max_rows:
        return hist, f"`history.parquet` holds the whole per-iteration history ({len(hist)} rows)."
    thin = thin_history(hist)
    return thin, (
        f"`history.parquet` holds a subset of the per-iteration history: {len(thin)} of its "
        f"{len(hist)} rows (every iteration up to 20, then about 20 per decade, and each solve's "
        f"last), which the convergence plots are drawn from."
    )


def _write_plain(frame: pd.DataFrame, path: Path) -> None:
    """``frame`` as parquet whose string columns read back as strings: the few-valued columns the
    report reads as categoricals are written from their dictionaries (each distinct string once)
    but without the Arrow schema that would make a reader's pandas return categoricals."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    pq.write_table(table, path, compression="zstd", store_schema=False)


def write_data(out: Path, results: pd.DataFrame, history: pd.DataFrame | None, meta: dict) -> None:
    """``results.parquet``, ``history.parquet`` (as given: already a subset where large) and
    ``run.json`` into ``out``; a stale history file is removed when there is none."""
    out.mkdir(parents=True, exist_ok=True)
    _write_plain(results, out / "results.parquet")
    if history is not None:
        _write_plain(history, out / "history.parquet")
    elif (out / "history.parquet").exists():
        (out / "history.parquet").unlink()
    (out / "run.json").write_text(json.dumps(meta, indent=2, default=str) + "\n", encoding="utf-8")


def provenance_block(meta: dict, data_note: str, data_dir: str | None = ".") -> Paragraph:
    """Where the report's numbers come from: the run's command and commit, the report's command,
    and the data beside it (``data_dir`` relative to the report; None: none is committed)."""
    parts = []
    run = meta.get("command")
    commit = meta.get("git_commit")
    if run:
        parts.append(f"Produced by `{run}`")
    else:
        parts.append("Produced by a run that did not record its command")
    if commit:
        dirty = " with uncommitted changes" if meta.get("git_dirty") else ""
        parts[-1] += f" at commit `{str(commit)[:12]}`{dirty}"
    report = command_line()
    if report and report != run:
        parts.append(f"this report by `{report}`")
    text = "; ".join(parts) + "."
    if data_dir is not None:
        where = (
            "beside this report"
            if data_dir in (".", "")
            else f"in `{data_dir}` (relative to this report)"
        )
        text += (
            f" The data it was made from is {where}: `results.parquet` (one row per solve, "
            f"docs/results-schema.md) and `run.json` (config, settings, seeds, versions, machine). "
            f"{data_note} `nlpik report` on that directory redraws this report."
        )
    return Paragraph(text)
