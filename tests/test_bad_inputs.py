"""The malformed-input corpus (tests/data/bad/cases.toml): every file is refused by the command
that reads it with exit code 2 and one line, without a traceback, naming the file, the place and
the cause."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from nlpik.cli import main

BAD = Path(__file__).resolve().parent / "data" / "bad"
CASES = tomllib.loads((BAD / "cases.toml").read_text())["case"]


def test_the_corpus_is_large_and_every_file_is_a_case():
    files = {c["file"] for c in CASES} | {c["names"] for c in CASES if "names" in c}
    on_disk = {p.name for p in BAD.iterdir() if p.name != "cases.toml"}
    assert len(CASES) >= 30
    assert on_disk == files | {"targets_bad_goal.toml", "targets_mismatch.toml"}


@pytest.mark.parametrize("case", CASES, ids=[c["file"] for c in CASES])
def test_a_malformed_input_gets_one_line_naming_file_place_and_cause(case, capsys, monkeypatch):
    monkeypatch.chdir(BAD)
    argv = [a.replace("{file}", case["file"]) for a in case["command"]]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"nlpik {argv[0]}: error: ")
    assert case.get("names", case["file"]) in lines[0]
    for fragment in case["expect"]:
        assert fragment in lines[0], (fragment, lines[0])
