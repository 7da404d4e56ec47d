"""The result columns have one definition: the store's schemas, a worker's empty row, the
docs' tables and the measures all agree with ``nlpik.experiments.columns``."""

from __future__ import annotations

from pathlib import Path

import pytest

from nlpik.experiments.columns import (
    HISTORY_COLUMNS,
    HISTORY_SCHEMA,
    RESULT_COLUMNS,
    RESULTS_SCHEMA,
    empty_row,
    markdown_table,
)
from nlpik.measures import DEFAULT_TOLERANCES, GOAL_MEASURES, VIOLATIONS

DOC = Path(__file__).resolve().parents[2] / "docs" / "results-schema.md"


@pytest.mark.parametrize("columns", [RESULT_COLUMNS, HISTORY_COLUMNS], ids=["results", "history"])
def test_the_schema_doc_holds_the_generated_table(columns):
    assert markdown_table(columns) in DOC.read_text()


def test_every_measure_and_violation_has_its_column_in_both_tables():
    names = [c.name for c in RESULT_COLUMNS]
    assert [m.column for m in GOAL_MEASURES] == [n for n in names if n.startswith("err_")]
    assert [v.column for v in VIOLATIONS] == [n for n in names if n.startswith("viol_")]
    assert [m.column for m in GOAL_MEASURES] == [
        c.name for c in HISTORY_COLUMNS if c.name.startswith("err_")
    ]
    assert set(DEFAULT_TOLERANCES) == {m.name for m in GOAL_MEASURES} | {"constraint"}


def test_schemas_and_empty_rows_follow_the_columns():
    assert RESULTS_SCHEMA.names == [c.name for c in RESULT_COLUMNS]
    assert HISTORY_SCHEMA.names == [c.name for c in HISTORY_COLUMNS]
    keys = {c.name: "x" for c in RESULT_COLUMNS if c.empty is None}
    row = empty_row(keys)
    assert list(row) == RESULTS_SCHEMA.names
    assert row["status"] == "error" and row["success"] is False and row["q"] == []
    with pytest.raises(KeyError, match="case_id"):
        empty_row({k: v for k, v in keys.items() if k != "case_id"})


def test_history_rows_of_a_solve_use_the_history_columns():
    import numpy as np

    from nlpik.solvers import History

    h = History(
        iteration=np.arange(2),
        elapsed=np.array([0.0, 1e-3]),
        objective=np.array([1.0, 0.5]),
        violation=np.zeros(2),
        errors={"position": np.array([0.1, 0.05])},
    )
    rows = h.as_rows()
    assert set(rows[0]) <= {c.name for c in HISTORY_COLUMNS}
    assert rows[1]["err_position"] == 0.05
