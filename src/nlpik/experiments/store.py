"""The results store of one run directory (``docs/results-schema.md``).

Rows are buffered and written as numbered part files, each atomically (a temporary file in the
same directory, then ``os.replace``): history part k first, then results part k, so a results
part on disk means its history is there too.  Killing the process loses at most the buffered
rows.  A case's history comes as arrays of its measured columns (the worker takes them from the
solve's history); the store repeats the case keys beside them from the results row, so the
process that stores every case joins arrays rather than converting one dict per iteration.
:meth:`ResultStore.finished_ids` reads the case_ids of the results parts (what ``--resume``
skips); :meth:`ResultStore.finalize` writes ``results.parquet`` sorted by case_id and
``history.parquet`` sorted by (case_id, iteration), so a resumed run's tables equal an
uninterrupted run's apart from timing and worker columns.  The schemas are
:mod:`nlpik.experiments.columns`'.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from nlpik.experiments.columns import HISTORY_KEYS, HISTORY_SCHEMA, RESULTS_SCHEMA

_PART = re.compile(r"^results-(\d+)\.parquet$")


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``, then move it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path: Path, data: dict) -> None:
    """``data`` as indented JSON at ``path``, atomically."""
    atomic_write(
        path, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=2, default=str) + "\n")
    )


def _table(rows: list[dict], schema: pa.Schema) -> pa.Table:
    return pa.Table.from_pylist(rows, schema=schema) if rows else schema.empty_table()


def _history(rows: list[dict], hists: list[dict]) -> pa.Table:
    """The history table of the cases ``rows`` whose measured columns are ``hists``: each case's
    keys repeated over its iterations."""
    if not rows:
        return HISTORY_SCHEMA.empty_table()
    counts = np.array([len(h["iteration"]) for h in hists])
    which = pa.array(np.repeat(np.arange(len(rows)), counts))
    cols = {
        k: pa.array([r[k] for r in rows], HISTORY_SCHEMA.field(k).type).take(which)
        for k in HISTORY_KEYS
    }
    for name in HISTORY_SCHEMA.names[len(HISTORY_KEYS) :]:
        cols[name] = np.concatenate([h[name] for h in hists])
    return pa.table(cols, schema=HISTORY_SCHEMA)


class ResultStore:
    """Part files of one run directory; ``chunk_size`` rows or ``chunk_seconds`` per part.

    The parts it writes are also kept in memory, up to ``keep_bytes``, so :meth:`finalize`
    reads back from disk only what earlier sessions (or a large run) wrote.
    """

    def __init__(
        self,
        out: str | Path,
        chunk_size: int = 500,
        chunk_seconds: float = 5.0,
        keep_bytes: int = 256 * 2**20,
    ) -> None:
        self.out = Path(out)
        self.parts = self.out / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.chunk_size, self.chunk_seconds = chunk_size, chunk_seconds
        self.keep_bytes = keep_bytes
        self._kept: dict[int, tuple[pa.Table, pa.Table]] = {}  # part k -> (results, history)
        self._kept_bytes = 0
        self._rows: list[dict] = []
        self._hist: list[tuple[dict, dict]] = []  # (results row, history columns)
        self._last = time.monotonic()
        self._next = max(self.part_numbers(), default=-1) + 1
        self.n_written = 0

    # ---- reading -----------------------------------------------------------------------------
    def part_numbers(self) -> list[int]:
        """Numbers k of the results parts on disk."""
        return sorted(int(m.group(1)) for p in self.parts.iterdir() if (m := _PART.match(p.name)))

    def finished_ids(self) -> set[str]:
        """case_ids in the results parts on disk."""
        ids: set[str] = set()
        for k in self.part_numbers():
            ids.update(
                pq.read_table(self.parts / f"results-{k}.parquet", columns=["case_id"])
                .column(0)
                .to_pylist()
            )
        return ids

    def remove_orphans(self) -> list[str]:
        """Delete history parts without their results part and stale temporary files (from a
        kill)."""
        keep = set(self.part_numbers())
        gone = []
        for p in self.parts.iterdir():
            m = re.match(r"^history-(\d+)\.parquet$", p.name)
            if (m and int(m.group(1)) not in keep) or p.name.endswith(".tmp"):
                p.unlink()
                gone.append(p.name)
        return gone

    # ---- writing -----------------------------------------------------------------------------
    def add(self, row: dict, history: dict | None = None) -> None:
        """Buffer one case's row and the measured columns of its history rows (arrays of equal
        length, :func:`nlpik.experiments.worker.history_columns`); writes a part when the chunk
        is full or old enough."""
        self._rows.append(row)
        if history is not None and len(history["iteration"]):
            self._hist.append((row, history))
        if (
            len(self._rows) >= self.chunk_size
            or time.monotonic() - self._last >= self.chunk_seconds
        ):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as the next part (history first, results last)."""
        self._last = time.monotonic()
        if not self._rows:
            return
        k = self._next
        rows = _table(self._rows, RESULTS_SCHEMA)
        hist = _history([r for r, _ in self._hist], [h for _, h in self._hist])
        atomic_write(self.parts / f"history-{k}.parquet", lambda tmp: pq.write_table(hist, tmp))
        atomic_write(self.parts / f"results-{k}.parquet", lambda tmp: pq.write_table(rows, tmp))
        size = rows.nbytes + hist.nbytes
        if self._kept_bytes + size <= self.keep_bytes:
            self._kept[k] = (rows, hist)
            self._kept_bytes += size
        self._next += 1
        self.n_written += len(self._rows)
        self._rows, self._hist = [], []

    def _read_part(self, k: int) -> tuple[pa.Table, pa.Table | None]:
        """Part k's results and history (None if its history part is gone) from disk."""
        r = pq.read_table(self.parts / f"results-{k}.parquet").cast(RESULTS_SCHEMA)
        hp = self.parts / f"history-{k}.parquet"
        return r, (pq.read_table(hp).cast(HISTORY_SCHEMA) if hp.exists() else None)

    def finalize(self) -> tuple[pa.Table, pa.Table]:
        """Write results.parquet and history.parquet from all parts, sorted; returns both tables.

        Should a case_id appear in several parts (two runs on one directory), the latest part wins,
        with its own history rows.
        """
        self.flush()
        res, hist = [], []
        for k in self.part_numbers():
            r, h = self._kept.get(k) or self._read_part(k)
            res.append(r.append_column("_part", pa.array([k] * r.num_rows, pa.int64())))
            if h is not None:
                hist.append(h.append_column("_part", pa.array([k] * h.num_rows, pa.int64())))
        results = (
            pa.concat_tables(res)
            if res
            else RESULTS_SCHEMA.empty_table().append_column("_part", pa.array([], pa.int64()))
        )
        history = (
            pa.concat_tables(hist)
            if hist
            else HISTORY_SCHEMA.empty_table().append_column("_part", pa.array([], pa.int64()))
        )
        results, history = _latest(results, history)
        results = results.sort_by([("case_id", "ascending")]).drop_columns(["_part"])
        history = history.sort_by(
            [("case_id", "ascending"), ("iteration", "ascending")]
        ).drop_columns(["_part"])
        atomic_write(self.out / "results.parquet", lambda tmp: pq.write_table(results, tmp))
        atomic_write(self.out / "history.parquet", lambda tmp: pq.write_table(history, tmp))
        return results, history


def _latest(results: pa.Table, history: pa.Table) -> tuple[pa.Table, pa.Table]:
    """Keep each case_id's rows from its latest part only."""
    ids = results.column("case_id").to_pylist()
    if len(set(ids)) == len(ids):
        return results, history
    parts = results.column("_part").to_pylist()
    latest: dict[str, int] = {}
    for cid, k in zip(ids, parts, strict=True):
        latest[cid] = max(k, latest.get(cid, -1))
    keep_r = [latest[c] == k for c, k in zip(ids, parts, strict=True)]
    keep_h = [
        latest.get(c) == k
        for c, k in zip(
            history.column("case_id").to_pylist(), history.column("_part").to_pylist(), strict=True
        )
    ]
    return results.filter(pa.array(keep_r)), history.filter(pa.array(keep_h))
