"""Many targets of one problem at once, near the compiled limit, on every core.

:func:`solve_batch` solves an N × p array of targets (or N goal lists) of one built problem and
returns a columnar :class:`BatchResult`; :func:`write_batch` streams the same to a Parquet file,
block by block, resumable by target index; :func:`read_batch` reads one back.

Modules: :mod:`.targets` (checking targets and starts), :mod:`.plan` (the route and the
per-target budget), :mod:`.starts` (where attempts start), :mod:`.compiled` (the fast path's
compiled loop over rows of targets), :mod:`.attempts` (the attempts of many targets in flight),
:mod:`.judge` (errors and success on recomputed FK, a block at once), :mod:`.worker` and
:mod:`.engine` (blocks on one or more processes), :mod:`.result`, :mod:`.store` (Parquet parts
and resume), :mod:`.table` (target files), :mod:`.api`.
"""

from __future__ import annotations

from nlpik.batch.api import solve_batch, write_batch
from nlpik.batch.result import STATUSES, BatchResult
from nlpik.batch.store import read_batch

__all__ = ["STATUSES", "BatchResult", "read_batch", "solve_batch", "write_batch"]
