"""The columns of ``results.parquet`` and ``history.parquet``, defined once.

Each :class:`Column` has its name, Arrow type, meaning and the value it holds in the row of a case
that produced no result.  The store's Arrow schemas, the empty row a worker fills in, and the
tables of ``docs/results-schema.md`` (:func:`markdown_table`; a test holds the doc to it) all
come from these lists.  The error and violation columns come from :mod:`nlpik.measures`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pyarrow as pa

from nlpik.measures import GOAL_MEASURES, VIOLATIONS

_TYPE_NAMES = {
    pa.string(): "str",
    pa.int64(): "int",
    pa.float64(): "float",
    pa.bool_(): "bool",
    pa.list_(pa.float64()): "list<float>",
}


@dataclass(frozen=True)
class Column:
    """One column: ``name``, Arrow ``type``, ``meaning`` (Markdown) and ``empty`` (its value when a
    case produced no result; ``None`` for the case keys, which are always filled in)."""

    name: str
    type: pa.DataType
    meaning: str
    empty: Any = None

    @property
    def type_name(self) -> str:
        """The type as the docs write it (``str``, ``int``, ``float``, ``bool``,
        ``list<float>``)."""
        return _TYPE_NAMES[self.type]


def _str(name: str, meaning: str, empty: Any = None) -> Column:
    return Column(name, pa.string(), meaning, empty)


def _int(name: str, meaning: str, empty: Any = None) -> Column:
    return Column(name, pa.int64(), meaning, empty)


def _float(name: str, meaning: str, empty: Any = math.nan) -> Column:
    return Column(name, pa.float64(), meaning, empty)


#: The columns that identify a case (``Case.keys()`` fills them; ``cases.parquet`` lists them).
CASE_KEYS: tuple[Column, ...] = (
    _str("case_id", "stable id: `figure/goal_set/t<target>/<start>/<solver_label>/r<rep>`"),
    _str("figure", "figure label (e.g. `chain-7`, `humanoid`)"),
    _str("goal_set", "goal-set name from the config"),
    _int("target", "index of the target within the goal set"),
    _int(
        "target_seed",
        "seed that generated this target: the goal set's seed + target (-1 for "
        "targets read from a file)",
    ),
    _str("start", "`rest`, `random`, or `given` (in case_id: `rest`, `random<seed>`, `given`)"),
    _int("start_seed", "seed of a random start (-1 otherwise)"),
    _str("solver", "back-end name (`ipopt`, `nlopt-slsqp`, `zhao-badler`, `dls`, ...)"),
    _str("solver_label", "name plus swept settings, e.g. `dls[damping=0.1]`"),
    _str("settings", "JSON of the resolved settings"),
    _int("repetition", "repetition index"),
    _int(
        "case_index",
        "the case's position in the config's expansion (`cases.parquet`): the order of "
        "`results.parquet`",
    ),
)

#: One row per solve.
RESULT_COLUMNS: tuple[Column, ...] = (
    *CASE_KEYS[:2],
    _int("dof", "degrees of freedom of the figure"),
    CASE_KEYS[2],
    _int("n_goals", "number of goals (soft + hard)"),
    *CASE_KEYS[3:],
    _str(
        "status",
        "unified status: success, max_iter, time_limit, infeasible, local_minimum, "
        "error, timeout, refused (the back end does not take the problem: not run, "
        "not a failure)",
        "error",
    ),
    Column("success", pa.bool_(), "judged on recomputed FK", False),
    _str("raw_status", "the back end's own status", ""),
    _str("message", "error message or back-end message (empty when none)", ""),
    _int("iterations", "iterations the back end reports", 0),
    _int("n_f", "objective evaluations", 0),
    _int("n_grad", "gradient evaluations", 0),
    _float("setup_time", "s, preparing the back end for this problem (0 when reused)", 0.0),
    _float(
        "build_time",
        "s, building the problem (figure × goal set): on the first case each "
        "worker ran on that problem, 0 on the cases that reused it (so a column "
        "sum is the total build cost)",
        0.0,
    ),
    _float(
        "solve_time",
        "s, this solve, failures included (a `timeout` row holds the budget it "
        "was killed at; NaN when no solve ran)",
    ),
    _float(
        "eval_time",
        "s of solve_time spent in CasADi function evaluations (the rest is the back "
        "end's own work): reported by nlpsol back ends (IPOPT, SQP, fatrop), timed for "
        "the others with the `time_evals` setting; NaN when not measured",
    ),
    _str(
        "eval_stats",
        "JSON {part: {n: calls, t: s, eval: is an evaluation}} of the timed parts of the "
        "solve (CasADi's per-function `n_call_*`/`t_wall_*`, QP and callback times)",
        "{}",
    ),
    _float("objective", "final f"),
    *(
        _float(
            m.column,
            f"largest {m.name} error over the goals [{m.unit}] (NaN if no goal has it): "
            f"{m.meaning}",
        )
        for m in GOAL_MEASURES
    ),
    *(_float(v.column, f"{v.meaning} [{v.unit}]") for v in VIOLATIONS),
    _float("joint_jump", "max abs joint change from the start configuration [rad or m]"),
    Column("q", pa.list_(pa.float64()), "returned joint vector", ()),
    _str("worker", "executor/worker that ran it", ""),
)

#: The case keys a history row repeats.
HISTORY_KEYS = (
    "case_id",
    "figure",
    "goal_set",
    "solver",
    "solver_label",
    "target",
    "repetition",
    "case_index",
)

#: One row per recorded iteration of each solve.
HISTORY_COLUMNS: tuple[Column, ...] = (
    *({c.name: c for c in CASE_KEYS}[k] for k in HISTORY_KEYS),
    _int("iteration", "iteration number (0: the start point)"),
    _float("elapsed", "s since the solve started"),
    _float("objective", "f at the iterate"),
    _float("violation", "largest limit or constraint violation at the iterate"),
    *(
        _float(m.column, f"largest {m.name} error over the goals [{m.unit}] (NaN when absent)")
        for m in GOAL_MEASURES
    ),
)

RESULTS_SCHEMA = pa.schema([(c.name, c.type) for c in RESULT_COLUMNS])
HISTORY_SCHEMA = pa.schema([(c.name, c.type) for c in HISTORY_COLUMNS])
#: Columns that measure time or say where a case ran: they differ between runs of the same config.
TIMING_COLUMNS = ("setup_time", "build_time", "solve_time", "eval_time", "eval_stats", "worker")


def empty_row(keys: dict) -> dict:
    """A results row with the case ``keys`` (plus ``dof`` and ``n_goals``) and every measured
    column empty: what a case that produced no result records."""
    row = {}
    for c in RESULT_COLUMNS:
        if c.name in keys:
            row[c.name] = keys[c.name]
        elif c.empty is None:
            raise KeyError(f"empty_row: the case keys lack {c.name!r}")
        else:
            row[c.name] = list(c.empty) if isinstance(c.empty, tuple) else c.empty
    return row


def markdown_table(columns: tuple[Column, ...]) -> str:
    """The docs' table of ``columns``: ``| column | type | meaning |``."""
    lines = ["| column | type | meaning |", "|---|---|---|"]
    lines += [f"| {c.name} | {c.type_name} | {c.meaning} |" for c in columns]
    return "\n".join(lines)
