"""The results store of one run directory (``docs/results-schema.md``).

Rows are buffered and written as numbered part files, each atomically (a temporary file in the
same directory, then ``os.replace``): history part k first, then results part k, so a results
part on disk means its history is there too.  Killing the process loses at most the buffered
rows.  A case's history comes as arrays of its measured columns (the worker takes them from the
solve's history); the store repeats the case keys beside them from the results row, so the
process that stores every case joins arrays rather than converting one dict per iteration.

:meth:`ResultStore.finished_indices` reads the ``case_index`` column of the results parts (what
``--resume`` skips).  :meth:`ResultStore.finalize` writes ``results.parquet`` sorted by case
index (the config's expansion order) and ``history.parquet`` sorted by (case index, iteration),
so a resumed run's tables equal an uninterrupted run's apart from timing and worker columns.  It
streams: one pass reads the case indices of every part (8 bytes a row), the next writes the
tables a row group at a time from the parts that hold its rows — the cases finish in about their
expansion order, so each group reads a few parts — and memory stays bounded by a row group and
the parts it draws on, for a million cases as for ten.  The schemas are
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
import pyarrow.compute as pc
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
        keep_bytes: int = 64 * 2**20,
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

    def finished_indices(self) -> np.ndarray:
        """Case indices (int64, unsorted, maybe repeated) of the rows in the results parts on
        disk."""
        out = [np.empty(0, np.int64)]
        for k in self.part_numbers():
            out.append(self._indices(k))
        return np.concatenate(out)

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

    def _indices(self, k: int) -> np.ndarray:
        if k in self._kept:
            return self._kept[k][0].column("case_index").to_numpy()
        path = self.parts / f"results-{k}.parquet"
        if "case_index" not in pq.read_schema(path).names:
            raise StoreError(
                f"{path} was written by an earlier nlpik (no case_index column); run the config "
                "again into a new --out"
            )
        return pq.read_table(path, columns=["case_index"]).column(0).to_numpy()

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
        """Part k's results and history (None if its history part is gone), from memory if this
        session wrote it, else from disk."""
        if k in self._kept:
            return self._kept[k]
        r = pq.read_table(self.parts / f"results-{k}.parquet").cast(RESULTS_SCHEMA)
        hp = self.parts / f"history-{k}.parquet"
        return r, (pq.read_table(hp).cast(HISTORY_SCHEMA) if hp.exists() else None)

    def finalize(self, group_rows: int = 8192) -> tuple[int, int]:
        """Write results.parquet and history.parquet from all parts, sorted by case index (and
        iteration), ``group_rows`` cases per row group, streaming (module docstring).  Returns
        the rows written to each.

        Should a case appear in several parts (two sessions on one directory), the latest part
        wins, with its own history rows.
        """
        self.flush()
        numbers = self.part_numbers()
        idx = [self._indices(k) for k in numbers]
        part = np.repeat(np.array(numbers, np.int64), [len(i) for i in idx])
        row = np.concatenate([np.arange(len(i)) for i in idx] or [np.empty(0, np.int64)])
        idx = np.concatenate(idx or [np.empty(0, np.int64)])
        order = np.lexsort((-part, idx))  # by case index, the latest part first
        first = np.r_[True, idx[order][1:] != idx[order][:-1]] if order.size else order > 0
        keep = order[first]
        part, row, idx = part[keep], row[keep], idx[keep]
        n_hist = 0
        with (
            _Writer(self.out / "results.parquet", RESULTS_SCHEMA) as res,
            _Writer(self.out / "history.parquet", HISTORY_SCHEMA) as hist,
        ):
            loaded: dict[int, tuple[pa.Table, pa.Table | None]] = {}
            for lo in range(0, len(idx), group_rows):
                p, r, i = (
                    part[lo : lo + group_rows],
                    row[lo : lo + group_rows],
                    idx[lo : lo + group_rows],
                )
                wanted = list(dict.fromkeys(p.tolist()))
                loaded = {k: loaded.get(k) or self._read_part(k) for k in wanted}
                rows, hrows, at = [], [], []
                for k in wanted:
                    m = np.flatnonzero(p == k)
                    results, history = loaded[k]
                    rows.append(results.take(pa.array(r[m])))
                    at.append(m)
                    if history is not None and history.num_rows:
                        mask = pc.is_in(history.column("case_index"), value_set=pa.array(i[m]))
                        hrows.append(history.filter(mask))
                group = pa.concat_tables(rows).take(pa.array(np.argsort(np.concatenate(at))))
                res.write(group)
                if hrows:
                    h = pa.concat_tables(hrows).sort_by(
                        [("case_index", "ascending"), ("iteration", "ascending")]
                    )
                    hist.write(h)
                    n_hist += h.num_rows
        return len(idx), n_hist


class StoreError(OSError):
    """A run directory's parts cannot be read as this version writes them."""


class _Writer:
    """A Parquet file written a row group at a time into a temporary file, moved into place when
    the ``with`` block ends without an error (an empty table if nothing was written)."""

    def __init__(self, path: Path, schema: pa.Schema) -> None:
        self.path, self.schema = path, schema

    def __enter__(self) -> _Writer:
        fd, self.tmp = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
        )
        os.close(fd)
        self.writer = pq.ParquetWriter(self.tmp, self.schema)
        return self

    def write(self, table: pa.Table) -> None:
        """Append ``table`` as a row group."""
        self.writer.write_table(table.cast(self.schema))

    def __exit__(self, kind, exc, tb) -> None:
        self.writer.close()
        if kind is None:
            os.replace(self.tmp, self.path)
        elif os.path.exists(self.tmp):
            os.unlink(self.tmp)
