"""``make quickstart`` writes outside the committed reference report and prints its numbers beside
the reference's; the comparison matches rows by solver and figure."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from nlpik.reports.reference import comparison, print_comparison

ROOT = Path(__file__).resolve().parents[2]


def test_make_quickstart_writes_only_under_runs_and_compares_with_the_reference():
    text = (ROOT / "Makefile").read_text()
    recipe = re.search(r"^quickstart:.*\n((?:\t.*\n)+)", text, re.M).group(1)
    for flag in ("--out", "--report"):
        where = re.search(rf"{flag} (\S+)", recipe).group(1)
        assert where.startswith("runs/"), f"{flag} {where} is not under the ignored runs/"
    assert "--compare reports/quickstart" in recipe
    assert "runs/" in (ROOT / ".gitignore").read_text().split()
    assert (ROOT / "reports/quickstart/results.parquet").exists()


def test_the_reference_against_itself_agrees_row_by_row(capsys):
    ref = ROOT / "reports/quickstart"
    table = comparison(ref, ref)
    assert len(table) > 0
    assert (table["success_rate_run"] == table["success_rate_ref"]).all()
    assert table["time_ratio"].to_numpy() == pytest.approx(1.0)
    print_comparison(ref, ref)
    out = capsys.readouterr().out
    assert "1.00x" in out and "against the reference" in out
