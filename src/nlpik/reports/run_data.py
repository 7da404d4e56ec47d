"""Reading a run directory (see ``docs/results-schema.md``): results, history and run.json.

A finished run has ``results.parquet`` and ``history.parquet``; a run still going (or
interrupted) has only ``parts/results-<k>.parquet`` chunks, which are read instead so a report
can be made at any time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.errors import NlpikError, choices
from nlpik.measures import GOAL_MEASURES, VIOLATIONS

#: Result columns a report cannot do without.
REQUIRED_RESULTS = ("case_id", "figure", "solver_label", "status", "success", "solve_time")
#: History columns the convergence plots need.
REQUIRED_HISTORY = ("case_id", "solver_label", "iteration", "elapsed", "objective")
#: Goal-error columns with their units, in report order.
ERROR_COLUMNS = {m.column: m.unit for m in GOAL_MEASURES}
#: Violation columns with their units (joint limits are rad or m, constraints in their own units).
VIOLATION_COLUMNS = {v.column: v.unit for v in VIOLATIONS}


def _parse_settings(s) -> dict:
    if isinstance(s, dict):
        return s
    try:
        v = json.loads(s) if isinstance(s, str) and s else {}
    except ValueError:
        return {}
    return v if isinstance(v, dict) else {}


def settings_codes(results: pd.DataFrame) -> tuple[np.ndarray, list[dict]]:
    """(code per row, the distinct parsed settings): row i's settings are ``distinct[code[i]]``.

    Each distinct ``settings`` string is parsed once (a sweep of a million cases has a few), so
    what is read per row is an integer.
    """
    if "settings" not in results.columns:
        return np.zeros(len(results), np.int64), [{}]
    col = results["settings"]
    if isinstance(col.dtype, pd.CategoricalDtype):  # read as a dictionary: the codes are there
        codes = np.asarray(col.cat.codes, np.int64)
        distinct = [_parse_settings(u) for u in col.cat.categories] + [{}]
        return np.where(codes < 0, len(distinct) - 1, codes), distinct
    codes, uniques = pd.factorize(col.astype(object), use_na_sentinel=False)
    return np.asarray(codes, np.int64), [_parse_settings(u) for u in uniques]


def setting_values(results: pd.DataFrame, value) -> np.ndarray:
    """``value(settings)`` of each row's parsed settings as a float array, computed once per
    distinct settings string."""
    codes, distinct = settings_codes(results)
    return np.array([value(d) for d in distinct], dtype=float)[codes]


def settings_of(results: pd.DataFrame) -> pd.Series:
    """The parsed ``settings`` JSON of each row ({} when absent or unreadable); rows with the
    same settings share one dict (do not change it)."""
    codes, distinct = settings_codes(results)
    return pd.Series([distinct[c] for c in codes], index=results.index, dtype=object)


class ReportError(NlpikError, ValueError):
    """A run directory cannot be reported: missing, empty, or not in the results schema."""


@dataclass
class RunData:
    """What a report is made from.

    ``results`` has one row per solve, ``history`` one row per iteration (``None`` when the run
    recorded none), ``meta`` is run.json (empty when absent); ``notes`` say what was missing or
    partial, for the report to repeat.
    """

    path: Path
    results: pd.DataFrame
    history: pd.DataFrame | None
    meta: dict
    complete: bool
    notes: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """The run's name from run.json, else the directory name."""
        return str(self.meta.get("name") or self.path.resolve().name)


def load_run(run_dir: str | Path) -> RunData:
    """Read ``run_dir``; raises :class:`ReportError` naming what is missing or malformed."""
    path = Path(run_dir)
    if not path.exists():
        raise ReportError(f"run directory {str(path)!r} does not exist")
    if not path.is_dir():
        raise ReportError(
            f"{str(path)!r} is not a directory (expected a run directory from 'nlpik run')"
        )
    notes: list[str] = []
    meta = _read_meta(path, notes)
    results, complete = _read_table(path, "results", notes)
    if results is None:
        raise ReportError(
            f"{str(path)!r} holds no results.parquet and no parts/results-*.parquet "
            f"(is it a run directory from 'nlpik run'?)"
        )
    _check_columns(results, REQUIRED_RESULTS, path / "results.parquet")
    results = _clean_results(results)
    if results.empty:
        raise ReportError(f"{str(path)!r}: the results hold no rows yet")
    history, _ = _read_table(path, "history", notes)
    if history is not None:
        _check_columns(history, REQUIRED_HISTORY, path / "history.parquet")
        if history.empty:
            history = None
        else:
            history = history.drop_duplicates(["case_id", "iteration"], keep="last")
            history = history.sort_values(["case_id", "iteration"], kind="stable").reset_index(
                drop=True
            )
    if not complete:
        done, total = len(results), meta.get("n_cases")
        notes.append(
            f"The run is not complete (no results.parquet): this report covers the {done} "
            f"finished case(s) found in parts/" + (f" of {total}." if total else ".")
        )
    return RunData(
        path=path, results=results, history=history, meta=meta, complete=complete, notes=notes
    )


def _read_meta(path: Path, notes: list[str]) -> dict:
    f = path / "run.json"
    if not f.exists():
        notes.append("run.json is missing: versions, machine and settings are unknown.")
        return {}
    try:
        meta = json.loads(f.read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"{f}: cannot read run metadata: {exc}") from None
    if not isinstance(meta, dict):
        raise ReportError(f"{f}: expected a JSON object, got {type(meta).__name__}")
    return meta


def _read_table(path: Path, kind: str, notes: list[str]) -> tuple[pd.DataFrame | None, bool]:
    """(table, complete): the whole file if there, else the concatenated parts, else None."""
    whole = path / f"{kind}.parquet"
    try:
        if whole.exists():
            return _read(whole), True
        parts = sorted((path / "parts").glob(f"{kind}-*.parquet"), key=_part_number)
        if not parts:
            return None, False
        frames = [_read(p) for p in parts]
    except (OSError, ValueError) as exc:  # pyarrow's errors derive from these
        raise ReportError(
            f"{path}: cannot read {kind} table: {type(exc).__name__}: {exc}"
        ) from None
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(), False
    return pd.concat(frames, ignore_index=True), False


#: String columns with a few distinct values in a million rows: read as categoricals, each
#: distinct string once in memory (a sweep's settings JSON is about 1 kB a row as plain strings).
CATEGORICAL = (
    "figure",
    "goal_set",
    "start",
    "solver",
    "solver_label",
    "settings",
    "status",
    "raw_status",
    "worker",
)


def _read(path: Path) -> pd.DataFrame:
    """A results or history table, its few-valued string columns as categoricals."""
    import pyarrow.parquet as pq

    names = set(pq.read_schema(path).names)
    table = pq.read_table(path, read_dictionary=[c for c in CATEGORICAL if c in names])
    return table.to_pandas()


def _part_number(p: Path) -> tuple[int, str]:
    tail = p.stem.rsplit("-", 1)[-1]
    return (int(tail), p.name) if tail.isdigit() else (1 << 62, p.name)


def _check_columns(df: pd.DataFrame, required, where: Path) -> None:
    if df.empty and len(df.columns) == 0:
        return
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise ReportError(
            f"{where}: missing column(s) {choices(missing)}; the schema "
            f"(docs/results-schema.md) needs {choices(required)}"
        )


def _clean_results(df: pd.DataFrame) -> pd.DataFrame:
    """Drop repeated cases (a resumed run keeps the last), order by case_id, fix dtypes."""
    if df.empty:
        return df
    df = df.drop_duplicates("case_id", keep="last").sort_values("case_id", kind="stable")
    df = df.reset_index(drop=True)
    df["success"] = df["success"].astype(bool)
    df["solve_time"] = df["solve_time"].astype(float)
    for c in ("figure", "solver_label", "status"):
        df[c] = df[c].astype(str)
    return df
