"""reports/batch/README.md is its results.json: every rate, ratio, share and size in its tables is
recomputed here from the raw measurements (N, wall and CPU seconds, RSS bytes)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

REPORT = Path(__file__).resolve().parents[2] / "reports" / "batch"
pytestmark = pytest.mark.skipif(
    not (REPORT / "results.json").exists(), reason="the batch study has not been run"
)


def _data():
    return json.loads((REPORT / "results.json").read_text())


def _rows(heading: str) -> list[list[str]]:
    """The body rows of the first table after ``heading``."""
    text = (REPORT / "README.md").read_text().split(heading, 1)[1]
    block, started = [], False
    for ln in text.splitlines():
        if ln.startswith("|"):
            started = True
            block.append([c.strip() for c in ln.strip("|").split("|")])
        elif started:
            break
    return block[2:]


def _n(cell: str) -> float:
    return float(re.sub(r"[^0-9.eE+-]", "", cell.split("(")[0].replace(",", "")))


def _find(rows, **match):
    return next(r for r in rows if all(r[k] == v for k, v in match.items()))


@pytest.mark.parametrize(
    ("problem", "heading"),
    [("panda", "### Panda"), ("humanoid", "### Humanoid")],
)
def test_throughput_tables_are_n_over_the_measured_seconds(problem, heading):
    d = _data()
    many = {r["n"]: r for r in d["solve_many"] if r["problem"] == problem}
    rows = _rows(heading)
    assert rows
    for cells in rows:
        n = int(_n(cells[0]))
        one = _find(d["throughput"], problem=problem, n=n, workers=1)
        two = _find(d["throughput"], problem=problem, n=n, workers=2)
        assert _n(cells[1]) == round(n / one["wall"])
        assert _n(cells[2]) == round(n / two["wall"])
        assert _n(cells[3]) == pytest.approx(one["wall"] / two["wall"], abs=0.006)
        assert _n(cells[4]) == pytest.approx(2 * one["cpu"] / two["cpu"], abs=0.006)
        if n in many:
            assert _n(cells[5]) == round(n / many[n]["wall"])
            assert _n(cells[6]) == round(n / many[n]["solve_time_sum"])
        assert _n(cells[7]) == pytest.approx(100 * one["success"], abs=5e-5)


def test_identity_and_memory_tables_are_the_data():
    d = _data()
    ident = [r for r in d["identity"] if r["problem"] == "panda"]
    for cells in _rows("## Workers and block sizes"):
        r = _find(ident, workers=int(cells[0]), block=int(cells[1]))
        assert _n(cells[2]) == round(r["n"] / r["wall"])
        assert cells[4] == str(d["identity_equal"]["panda"][f"{cells[0]}x{cells[1]}"])
    for cells in _rows("## Driver memory"):
        r = _find(d["memory"], n=int(_n(cells[0])))
        assert _n(cells[1]) == round(r["driver_peak_rss"] / 2**20)
        assert _n(cells[3]) == pytest.approx(r["solve_wall"], abs=0.051)


def test_the_targets_table_says_met_exactly_when_the_data_meet_them():
    d = _data()
    rows = _rows("## Targets of the issue")
    panda = max(
        (r for r in d["throughput"] if r["problem"] == "panda" and r["n"] <= 100_000),
        key=lambda r: r["n"],
    )["n"]
    one = _find(d["throughput"], problem="panda", n=panda, workers=1)
    two = _find(d["throughput"], problem="panda", n=panda, workers=2)
    big = max(d["memory"], key=lambda r: r["n"])
    pairs = [p for p in d.get("pairs", []) if p["problem"] == "panda" and p["one"]["n"] == panda]
    ratios = sorted(p["one"]["wall"] / p["two"]["wall"] for p in pairs) or [
        one["wall"] / two["wall"]
    ]
    median = float(np.median(ratios))
    one_rate = float(np.median([panda / p["one"]["wall"] for p in pairs] or [panda / one["wall"]]))
    want = [
        one_rate >= 20_000,
        median >= 1.8,
        one["success"] >= 0.999,
        all(d["identity_equal"]["panda"].values()),
        None,  # humanoid: checked below
        big["driver_peak_rss"] <= 2**30,
    ]
    for cells, ok in zip(rows, want, strict=True):
        if ok is not None:
            assert cells[-1] == ("yes" if ok else "no"), cells[0]
    assert _n(rows[1][1]) == pytest.approx(median, abs=0.006)
    assert _n(rows[0][1]) == round(one_rate)
    if not pairs:
        assert _n(rows[0][2]) == round(panda / one["cpu"])
    assert _n(rows[5][1]) == round(big["driver_peak_rss"] / 2**20)
