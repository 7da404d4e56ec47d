"""The README's Python examples run as written (they are the first thing a user copies)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(after_heading: str) -> str:
    text = README.read_text()
    section = text.split(after_heading, 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_build_once_solve_many_example_runs_and_reuses_the_problem(capsys):
    code = _block("### Build once, solve many")
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102 - the README's own example
    problem, results = scope["problem"], scope["results"]
    assert len(results) == 20 and scope["result"].q.shape == (problem.dof,)
    # every solve went to the one problem: its back end was prepared once, then reused
    assert sum(r.setup_time > 1e-3 for r in results) <= 1
    solved = int(re.search(r"(\d+) of 20 solved", capsys.readouterr().out).group(1))
    assert solved == sum(r.success for r in results) >= 15


def test_many_targets_at_once_example_runs_on_the_solve_many_problem(capsys):
    scope: dict = {}
    exec(compile(_block("### Build once, solve many"), "README.md", "exec"), scope)  # noqa: S102
    exec(compile(_block("### Many targets at once"), "README.md", "exec"), scope)  # noqa: S102
    res = scope["res"]
    assert len(res) == 500 and res.q.shape == (500, scope["problem"].dof)
    assert res.success_rate >= 0.99
    assert f"{res.success_rate:.1%} solved" in capsys.readouterr().out
