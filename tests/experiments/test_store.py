"""The results store: history rows built from each case's arrays carry that case's keys, in its
iteration order, whether the parts come from this session's memory or from disk, and a case
stored again in a later session keeps only its latest rows.  The expected tables are written out
here row by row with pandas."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from nlpik.experiments.columns import HISTORY_KEYS, HISTORY_SCHEMA, RESULT_COLUMNS, empty_row
from nlpik.experiments.store import ResultStore

MEASURED = HISTORY_SCHEMA.names[len(HISTORY_KEYS) :]


def _case(cid: str, n: int, seed: int) -> tuple[dict, dict | None]:
    """A results row for case ``cid`` and ``n`` history iterations of made-up numbers."""
    keys = {}
    for c in RESULT_COLUMNS:
        if c.empty is None:
            keys[c.name] = cid if c.name == "case_id" else (seed if c.type_name == "int" else cid)
    keys |= {"figure": f"fig-{seed % 2}", "solver": f"s{seed}", "target": seed, "repetition": 1}
    keys["case_index"] = ord(cid[-1]) - ord("a")  # c/a, c/b, ... in expansion order
    row = empty_row(keys) | {"iterations": n}
    if n == 0:
        return row, None
    rng = np.random.default_rng(seed)
    hist = {
        "iteration": np.arange(n, dtype=np.int64),
        "elapsed": np.cumsum(rng.random(n)),
        "objective": rng.random(n),
        "violation": rng.random(n),
        **{name: rng.random(n) for name in MEASURED if name.startswith("err_")},
    }
    hist["err_aim"] = np.full(n, math.nan)  # a measure no goal has
    return row, hist


def _expected(cases: list[tuple[dict, dict | None]]) -> pd.DataFrame:
    rows = []
    for row, hist in cases:
        for i in range(len(hist["iteration"]) if hist else 0):
            rows.append(
                {k: row[k] for k in HISTORY_KEYS} | {name: hist[name][i] for name in MEASURED}
            )
    df = pd.DataFrame(rows, columns=HISTORY_SCHEMA.names)
    return df.sort_values(["case_index", "iteration"], kind="stable").reset_index(drop=True)


@pytest.mark.parametrize("keep_bytes", [256 * 2**20, 0])  # parts from memory, from disk
def test_history_rows_carry_their_cases_keys_across_sessions(tmp_path, keep_bytes):
    first = [_case("c/b", 3, 1), _case("c/a", 0, 2), _case("c/d", 5, 3), _case("c/f", 2, 5)]
    store = ResultStore(tmp_path, chunk_size=2, keep_bytes=keep_bytes)
    for row, hist in first:
        store.add(row, hist)
    store.flush()
    assert store.part_numbers() == [0, 1]
    # a second session on the directory (as --resume would); c/d is stored again, other numbers
    store = ResultStore(tmp_path, chunk_size=2, keep_bytes=keep_bytes)
    row_c, hist_c = _case("c/c", 2, 4)
    store.add(row_c, hist_c)
    row_d, hist_d = _case("c/d", 4, 7)
    store.add(row_d, hist_d)
    assert store.finalize(group_rows=2) == (5, 3 + 2 + 4 + 2)  # row groups of 2 cases
    kept = [first[0], first[1], (row_c, hist_c), (row_d, hist_d), first[3]]
    history = pd.read_parquet(tmp_path / "history.parquet")
    pd.testing.assert_frame_equal(history, _expected(kept))
    res = pd.read_parquet(tmp_path / "results.parquet")
    assert list(res.case_id) == ["c/a", "c/b", "c/c", "c/d", "c/f"]
    its = {"c/a": 0, "c/b": 3, "c/c": 2, "c/d": 4, "c/f": 2}
    assert res.set_index("case_id").iterations.to_dict() == its
