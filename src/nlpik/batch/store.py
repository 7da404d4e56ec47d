"""A batch streamed to Parquet: a part file per finished block, merged into one file at the end.

While a batch runs, each finished block is written to ``OUT.parts/part-LO-HI.parquet`` (targets
LO … HI − 1), atomically (a temporary file, then a rename), next to a ``batch.json`` manifest that
says which batch the parts belong to.  When every target is there the parts are merged, in target
order, into ``OUT`` (again through a temporary file) and the folder is removed.  An interrupted
batch leaves its parts; run it again with ``resume`` and only the targets no part holds are
solved — by target index, so the block size may change.  A manifest that differs (other targets,
figure, goals, solver or settings) is refused, naming what differs.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from nlpik.batch.result import BatchResult
from nlpik.errors import BatchError

_PART = re.compile(r"^part-(\d+)-(\d+)\.parquet$")


def atomic_write(path: Path, write) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class PartStore:
    """The part files of the batch written to ``out`` (see the module docstring)."""

    def __init__(self, out, manifest: dict, resume: bool = False) -> None:
        self.out = Path(out)
        self.dir = self.out.with_name(self.out.name + ".parts")
        self.manifest = json.loads(json.dumps(manifest, default=str))
        if not self.out.parent.is_dir():
            raise BatchError(f"{self.out}: its folder {self.out.parent} does not exist")
        if self.dir.exists():
            if not resume:
                raise BatchError(
                    f"{self.dir} holds the parts of an unfinished batch; resume it (resume=True, "
                    "--resume) or delete the folder to start again"
                )
            self._check_manifest()
        else:
            self.dir.mkdir()
            text = json.dumps(self.manifest, indent=2) + "\n"
            atomic_write(self.dir / "batch.json", lambda tmp: Path(tmp).write_text(text))

    def _check_manifest(self) -> None:
        path = self.dir / "batch.json"
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise BatchError(f"{path}: cannot read the batch's manifest ({exc})") from exc
        differ = sorted(
            k for k in set(old) | set(self.manifest) if old.get(k) != self.manifest.get(k)
        )
        if differ:
            raise BatchError(
                f"{self.dir} holds parts of another batch: {', '.join(differ)} differ; delete the "
                "folder to start this one"
            )

    def done(self) -> list[tuple[int, int]]:
        """The target ranges [lo, hi) the parts hold, sorted."""
        out = []
        for p in self.dir.iterdir():
            m = _PART.match(p.name)
            if m:
                out.append((int(m.group(1)), int(m.group(2))))
        return sorted(out)

    def todo(self, n: int) -> list[tuple[int, int]]:
        """The ranges of targets 0 … n − 1 that no part holds."""
        gaps, at = [], 0
        for lo, hi in self.done():
            if lo > at:
                gaps.append((at, lo))
            at = max(at, hi)
        if at < n:
            gaps.append((at, n))
        return gaps

    def write(self, lo: int, hi: int, result: BatchResult, columns: dict | None = None) -> None:
        """Write the rows of targets lo … hi − 1 as one part (``columns`` after ``target``: the
        targets' own numbers)."""
        path = self.dir / f"part-{lo:012d}-{hi:012d}.parquet"
        table = result.table()
        for i, (name, values) in enumerate((columns or {}).items()):
            table = table.add_column(1 + i, name, pa.array(values))
        atomic_write(path, lambda tmp: pq.write_table(table, tmp))

    def parts(self) -> list[Path]:
        """The part files in target order."""
        return [self.dir / f"part-{lo:012d}-{hi:012d}.parquet" for lo, hi in self.done()]

    def finalize(self, meta: dict) -> None:
        """Merge the parts in target order into ``out`` (with ``meta`` in its schema) and remove
        the parts folder."""
        parts = self.parts()
        if not parts:
            raise BatchError(f"{self.dir}: no parts to merge")

        def merge(tmp: str) -> None:
            writer = None
            try:
                for p in parts:
                    table = pq.read_table(p)
                    md = dict(table.schema.metadata or {})
                    md[b"nlpik.batch"] = json.dumps(meta, default=str).encode()
                    table = table.replace_schema_metadata(md)
                    if writer is None:
                        writer = pq.ParquetWriter(tmp, table.schema)
                    writer.write_table(table.cast(writer.schema))
            finally:
                if writer is not None:
                    writer.close()

        atomic_write(self.out, merge)
        shutil.rmtree(self.dir)

    def summary(self) -> dict:
        """Success rate and status counts of the merged file (two columns read)."""
        t = pq.read_table(self.out, columns=["success", "status"])
        counts = pc.value_counts(t.column("status").cast(pa.string()).combine_chunks())
        statuses = {str(c["values"]): int(c["counts"]) for c in counts.to_pylist()}
        ok = t.column("success").to_numpy()
        return {"success_rate": float(ok.mean()) if ok.size else float("nan"), "statuses": statuses}


def read_batch(path) -> BatchResult:
    """The :class:`BatchResult` in a Parquet file a batch wrote."""
    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise BatchError(f"{path}: cannot read a batch result ({exc})") from exc
    return BatchResult.from_table(table)
