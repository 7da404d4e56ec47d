"""The million-case study's own script at a small size: a sweep run, SIGKILLed half-way, resumed
and reported by separate nlpik processes, checked case by case (experiments/million/run.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

STUDY = Path(__file__).resolve().parents[2] / "experiments" / "million"


@pytest.mark.slow
def test_a_killed_sweep_resumes_with_every_case_once_and_reports(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(STUDY))
    sys.modules.pop("run", None)
    import run  # experiments/million/run.py

    out = tmp_path / "summary"
    assert run.main(["--targets", "40", "--out", str(out), "--runs", str(tmp_path)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["cases"] == 800 and s["killed_session"]["killed"]
    assert 0 < s["killed_session"]["cases_stored"] < 800
    c = s["check"]
    assert c["rows"] == 800 and c["in_order"] and c["most_copies_in_parts"] == 1
    assert c["missing_from_parts"] == 0 and c["resolved_max_joint_difference"] == 0.0
    assert "NOT met" not in (out / "README.md").read_text()
