"""The columnar result of a batch: one array per quantity, a row per target.

:class:`BatchResult` holds arrays — joints, status, success, goal errors, iterations, attempts,
times — instead of N :class:`~nlpik.solvers.SolveResult` objects; ``result[i]`` builds the
SolveResult of target i on demand.  :meth:`BatchResult.table` is the Parquet table the batch
writes (``docs/batch.md`` lists its columns) and :meth:`BatchResult.from_table` reads one back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np
import pyarrow as pa

from nlpik.measures import MEASURES
from nlpik.solvers.result import History, SolveResult, Status

#: The status codes of :attr:`BatchResult.status`, in order.
STATUSES: tuple[Status, ...] = tuple(Status)
CODE = {s: i for i, s in enumerate(STATUSES)}
_ROWS = (
    "index",
    "q",
    "status",
    "success",
    "iterations",
    "attempts",
    "objective",
    "violation",
    "time",
    "reason",
)


@dataclass
class BatchResult:
    """Outcome of :func:`~nlpik.batch.solve_batch`, one row per target (arrays of length N).

    Attributes:
        index: the target's row in the batch's targets ``(N,)``.
        q: the returned joints ``(N, dof)`` [rad or m]; NaN where nothing was returned.
        status: codes into :data:`STATUSES` ``(N,)`` (:attr:`statuses` as names); success is
            decided on FK recomputed from ``q``, never by the loop's own flag.
        success: ``(N,)`` bool.
        iterations, attempts: summed over a target's attempts ``(N,)``.
        objective: f at ``q`` with the goals' own scales ``(N,)``.
        violation: the largest joint-limit or constraint violation at ``q`` ``(N,)``.
        time: the target's share of the wall time of the compiled calls it took part in (its own
            solve time on the per-target route) [s] ``(N,)``.
        reason: why each target ended (``met``, ``max_restarts``, ``max_iter``, the back end's raw
            status on the per-target route, ``bad input`` for a marked row) ``(N,)``.
        errors: ``{goal label: {measure: (N,)}}`` on recomputed FK, goals in block order.
        violations: ``{name: (N,)}`` of :data:`nlpik.measures.VIOLATIONS` (bounds, linear, hard).
        meta: the run's terms: solver, route, settings, starts, seed, block, workers, times.
    """

    index: np.ndarray
    q: np.ndarray
    status: np.ndarray
    success: np.ndarray
    iterations: np.ndarray
    attempts: np.ndarray
    objective: np.ndarray
    violation: np.ndarray
    time: np.ndarray
    reason: np.ndarray
    errors: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    violations: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.index.size)

    @property
    def statuses(self) -> np.ndarray:
        """The status names ``(N,)``."""
        return np.array([s.value for s in STATUSES])[self.status]

    @property
    def success_rate(self) -> float:
        """Share of targets solved (NaN for an empty batch)."""
        return float(self.success.mean()) if len(self) else float("nan")

    def max_error(self, measure: str) -> np.ndarray:
        """The largest error of ``measure`` over the goals at each row (NaN where none has it)."""
        cols = [m[measure] for m in self.errors.values() if measure in m]
        if not cols:
            return np.full(len(self), np.nan)
        return np.max(np.vstack(cols), axis=0)

    def __getitem__(self, i: int) -> SolveResult:
        """Target row ``i`` as a :class:`~nlpik.solvers.SolveResult` (no history)."""
        i = int(i)
        errs = [{k: float(v[i]) for k, v in m.items()} for m in self.errors.values()]
        return SolveResult(
            solver=str(self.meta.get("solver", "")),
            q=self.q[i].copy(),
            status=STATUSES[int(self.status[i])],
            success=bool(self.success[i]),
            raw_status=str(self.reason[i]),
            message=f"batch target {int(self.index[i])}: {self.reason[i]}, {int(self.attempts[i])} "
            f"attempts, {int(self.iterations[i])} iterations ({self.meta.get('route', '')})",
            iterations=int(self.iterations[i]),
            n_f=int(self.iterations[i] + self.attempts[i]),
            n_grad=int(self.iterations[i] + self.attempts[i]),
            solve_time=float(self.time[i]),
            setup_time=float(self.meta.get("setup_time", float("nan"))),
            objective=float(self.objective[i]),
            goal_errors=errs,
            violations={k: float(v[i]) for k, v in self.violations.items()},
            history=History(),
            settings=dict(self.meta.get("settings", {})),
        )

    def take(self, rows) -> BatchResult:
        """The rows ``rows`` (indices or a mask) as a new result."""
        errors = {g: {k: v[rows] for k, v in m.items()} for g, m in self.errors.items()}
        viol = {k: v[rows] for k, v in self.violations.items()}
        return replace(
            self, **{k: getattr(self, k)[rows] for k in _ROWS}, errors=errors, violations=viol
        )

    @classmethod
    def concat(cls, parts: list[BatchResult], meta: dict | None = None) -> BatchResult:
        """Rows of ``parts`` one after another (their goals and measures must agree)."""
        if not parts:
            raise ValueError("no parts to concatenate")
        first = parts[0]
        cols = {k: np.concatenate([getattr(p, k) for p in parts]) for k in _ROWS}
        errors = {
            g: {k: np.concatenate([p.errors[g][k] for p in parts]) for k in m}
            for g, m in first.errors.items()
        }
        viol = {k: np.concatenate([p.violations[k] for p in parts]) for k in first.violations}
        return cls(
            **cols, errors=errors, violations=viol, meta=dict(first.meta if meta is None else meta)
        )

    def sorted(self) -> BatchResult:
        """The rows in target order."""
        order = np.argsort(self.index, kind="stable")
        return self if np.all(order == np.arange(len(self))) else self.take(order)

    def summary(self) -> dict:
        """Counts, success, statuses and time totals (JSON-ready)."""
        names, counts = np.unique(self.statuses, return_counts=True)
        return {
            "targets": len(self),
            "success_rate": self.success_rate,
            "statuses": {str(n): int(c) for n, c in zip(names, counts, strict=True)},
            "iterations_mean": float(self.iterations.mean()) if len(self) else float("nan"),
            "attempts_mean": float(self.attempts.mean()) if len(self) else float("nan"),
            "time_sum": float(self.time.sum()),
            **{k: self.meta[k] for k in ("wall_time", "setup_time") if k in self.meta},
        }

    # ---- Parquet -----------------------------------------------------------------------
    def table(self) -> pa.Table:
        """The rows as an Arrow table (columns in ``docs/batch.md``; ``meta`` in the schema)."""
        dof = self.q.shape[1]
        cols = {
            "target": pa.array(self.index, pa.int64()),
            "success": pa.array(self.success, pa.bool_()),
            "status": pa.array(self.statuses, pa.string()).dictionary_encode(),
            "reason": pa.array(self.reason.astype(str), pa.string()).dictionary_encode(),
            "iterations": pa.array(self.iterations, pa.int64()),
            "attempts": pa.array(self.attempts, pa.int64()),
            "objective": pa.array(self.objective, pa.float64()),
            "violation": pa.array(self.violation, pa.float64()),
            "time": pa.array(self.time, pa.float64()),
        }
        for m in MEASURES:
            if any(m in e for e in self.errors.values()):
                cols[MEASURES[m].column] = pa.array(self.max_error(m), pa.float64())
        for k, v in self.violations.items():
            cols[f"viol_{k}"] = pa.array(v, pa.float64())
        for g, errs in self.errors.items():
            for k, v in errs.items():
                cols[f"{g}.{k}"] = pa.array(v, pa.float64())
        flat = pa.array(np.ascontiguousarray(self.q, dtype=float).ravel(), pa.float64())
        cols["q"] = pa.FixedSizeListArray.from_arrays(flat, dof)
        meta = {"nlpik.batch": json.dumps(_jsonable(self.meta))}
        meta["nlpik.batch.goals"] = json.dumps({g: list(m) for g, m in self.errors.items()})
        return pa.table(cols).replace_schema_metadata(meta)

    @classmethod
    def from_table(cls, table: pa.Table) -> BatchResult:
        """A result from :meth:`table`'s Arrow table (or the Parquet file it was written to)."""
        md = table.schema.metadata or {}
        meta = json.loads(md.get(b"nlpik.batch", b"{}"))
        goals = json.loads(md.get(b"nlpik.batch.goals", b"{}"))
        col = {name: table.column(name) for name in table.column_names}
        q = col["q"].combine_chunks()
        dof = q.type.list_size
        statuses = np.asarray(col["status"].cast(pa.string()).to_numpy(zero_copy_only=False))
        return cls(
            index=col["target"].to_numpy(),
            q=np.asarray(q.flatten().to_numpy(), float).reshape(-1, dof),
            status=np.array([CODE[Status(s)] for s in statuses], np.int8),
            success=col["success"].to_numpy(zero_copy_only=False).astype(bool),
            iterations=col["iterations"].to_numpy(),
            attempts=col["attempts"].to_numpy(),
            objective=col["objective"].to_numpy(),
            violation=col["violation"].to_numpy(),
            time=col["time"].to_numpy(),
            reason=np.asarray(col["reason"].cast(pa.string()).to_numpy(zero_copy_only=False)),
            errors={g: {k: col[f"{g}.{k}"].to_numpy() for k in ms} for g, ms in goals.items()},
            violations={
                n[5:]: col[n].to_numpy() for n in table.column_names if n.startswith("viol_")
            },
            meta=meta,
        )


def _jsonable(v):
    """``v`` with numpy scalars and arrays as plain Python (for the schema's metadata)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v if isinstance(v, (str, int, float, bool)) or v is None else str(v)
