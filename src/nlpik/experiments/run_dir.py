"""A run's output folder before anything runs: fresh, resumed, or a finished run moved aside; and
``cases.parquet``, the expanded case list a resumed run is checked against.

``cases.parquet`` holds one row per case (the case keys of :data:`~nlpik.experiments.columns.
CASE_KEYS`, the settings dictionary-encoded: one string per solver label), written a chunk at a
time, so a sweep of a million cases lists itself in tens of megabytes.  ``--resume`` compares
the config's expansion with it column by column and refuses a config that differs, saying how
many cases were added, removed or changed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from nlpik.errors import NlpikError
from nlpik.experiments.cases import Case
from nlpik.experiments.columns import CASE_KEYS
from nlpik.experiments.specs import Config
from nlpik.experiments.store import ResultStore, atomic_write

CASES_FILE = "cases.parquet"
#: Cases per row group of cases.parquet.
CHUNK = 65536


class RunError(NlpikError, RuntimeError):
    """A run cannot start or continue: an output directory that holds another run, a changed
    config."""


def case_table(cases: list[Case]) -> pa.Table:
    """The case keys of ``cases`` as a table (:data:`CASE_KEYS`, settings dictionary-encoded)."""
    cols: dict[str, list] = {c.name: [] for c in CASE_KEYS}
    for case in cases:
        for k, v in case.keys().items():
            cols[k].append(v)
    arrays = {c.name: pa.array(cols[c.name], c.type) for c in CASE_KEYS}
    arrays["settings"] = arrays["settings"].dictionary_encode()
    return pa.table(arrays)


def write_cases(path: Path, cases: list[Case]) -> None:
    """``cases.parquet`` at ``path``, atomically, :data:`CHUNK` cases at a time."""

    def write(tmp):
        writer = None
        for lo in range(0, max(len(cases), 1), CHUNK):
            table = case_table(cases[lo : lo + CHUNK])
            writer = writer or pq.ParquetWriter(tmp, table.schema)
            writer.write_table(table)
        writer.close()

    atomic_write(path, write)


def _codes(column: pa.ChunkedArray) -> np.ndarray:
    """A settings column as strings' positions in its own dictionary, and that dictionary — read
    without materialising a million copies of a few strings."""
    arr = column.combine_chunks()
    if not pa.types.is_dictionary(arr.type):
        arr = arr.dictionary_encode()
    return arr.indices.to_numpy(zero_copy_only=False), arr.dictionary.to_pylist()


def _settings_equal(a, b) -> bool:
    (ai, ad), (bi, bd) = _codes(pa.chunked_array([a])), _codes(pa.chunked_array([b]))
    where = {s: i for i, s in enumerate(bd)}
    mapped = np.array([where.get(x, -1) for x in ad], np.int64)[ai] if len(ai) else ai
    return np.array_equal(mapped, bi)


def _same_cases(path: Path, cases: list[Case]) -> bool:
    """Whether cases.parquet at ``path`` lists ``cases``, read :data:`CHUNK` rows at a time."""
    names = [c.name for c in CASE_KEYS]
    listed = pq.ParquetFile(path, read_dictionary=["settings"])
    if listed.metadata.num_rows != len(cases) or listed.schema_arrow.names[: len(names)] != names:
        return False
    lo = 0
    for batch in listed.iter_batches(batch_size=CHUNK, columns=names):
        new = case_table(cases[lo : lo + batch.num_rows])
        lo += batch.num_rows
        for n in names:
            a, b = batch.column(n), new.column(n).combine_chunks()
            if not (_settings_equal(a, b) if n == "settings" else a.equals(b)):
                return False
    return True


def check_cases(out: Path, cases: list[Case]) -> None:
    """Raise :class:`RunError` unless ``out``'s cases.parquet lists exactly ``cases`` (a chunk at a
    time; only a config that differs is read whole, to count what changed)."""
    if _same_cases(out / CASES_FILE, cases):
        return
    names = [c.name for c in CASE_KEYS]
    old = pq.read_table(out / CASES_FILE, read_dictionary=["settings"]).select(names)
    new = pa.concat_tables(
        case_table(cases[lo : lo + CHUNK]) for lo in range(0, len(cases), CHUNK)
    ).select(names)
    old, new = old.unify_dictionaries(), new.unify_dictionaries()
    (oi, od), (ni, nd) = _codes(old.column("settings")), _codes(new.column("settings"))
    where = {s: i for i, s in enumerate(nd)}
    old_in_new = np.array([where.get(s, -1) for s in od], np.int64)[oi] if len(oi) else oi
    before = dict(zip(old.column("case_id").to_pylist(), range(old.num_rows), strict=True))
    now = dict(zip(new.column("case_id").to_pylist(), range(new.num_rows), strict=True))
    both = np.array([(before[k], now[k]) for k in now.keys() & before.keys()], dtype=np.int64)
    changed = 0
    if both.size:
        diff = old_in_new[both[:, 0]] != ni[both[:, 1]]
        for n in names:
            if n != "settings":
                x = old.column(n).take(pa.array(both[:, 0])).to_pylist()
                y = new.column(n).take(pa.array(both[:, 1])).to_pylist()
                diff |= np.array([u != v for u, v in zip(x, y, strict=True)])
        changed = int(diff.sum())
    raise RunError(
        f"{out}: the config does not match the run being resumed "
        f"({len(now.keys() - before.keys())} cases added, {len(before.keys() - now.keys())} "
        f"removed, {changed} changed in settings or seeds); resume with the same config, or "
        "choose another --out"
    )


def _n_done(out: Path) -> int:
    try:
        return len(np.unique(ResultStore(out).finished_indices()))
    except OSError:
        return 0


def open_run_dir(
    out: Path, config: Config, cases: list[Case], resume: bool
) -> tuple[dict, ResultStore]:
    """Check ``out`` against ``resume``; write cases.parquet; return (the run.json of the run
    being resumed, or {}; the store)."""
    run_json, listed = out / "run.json", out / CASES_FILE
    has_parts = (out / "parts").is_dir() and any((out / "parts").glob("results-*.parquet"))
    exists = listed.exists() or has_parts or (out / "cases.json").exists()
    meta = {}
    if exists and not resume and _n_done(out) == 0 and not (out / "results.parquet").exists():
        exists = False  # a run that never finished a case: nothing to keep, start it afresh
    if exists and not resume:
        prev = json.loads(run_json.read_text()) if run_json.exists() else {}
        if not prev.get("finished"):
            raise RunError(
                f"{out} holds an unfinished run ({_n_done(out)} cases done); continue it with "
                "--resume, or choose another --out"
            )
        # A finished run is kept, moved aside, and a fresh one starts (``make quickstart`` twice
        # works).
        aside = out.with_name(f"{out.name}.{prev['finished'].replace(':', '-')}")
        out.rename(aside)
        print(f"nlpik run: note: {out} held a finished run; moved it to {aside}", file=sys.stderr)
        exists = False
    if exists:
        if not listed.exists():
            raise RunError(
                f"{out} was written by an earlier nlpik (cases.json, no {CASES_FILE}); it cannot "
                "be resumed by this one: run the config again into a new --out"
            )
        check_cases(out, cases)
        if run_json.exists():
            meta = json.loads(run_json.read_text())
    out.mkdir(parents=True, exist_ok=True)
    store = ResultStore(out, config.experiment.chunk_size, config.experiment.chunk_seconds)
    store.remove_orphans()
    if not exists:
        write_cases(listed, cases)
    return meta, store
