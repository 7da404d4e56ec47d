"""``nlpik report`` through ``nlpik.cli.main``: exit codes, one-line errors, default output."""

from __future__ import annotations

import pytest
from report_fixtures import write_run_dir

from nlpik.cli import main


def one_error_line(capsys, argv) -> str:
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1, err
    return err[0]


def test_missing_run_dir_exits_3_with_one_line(capsys, tmp_path):
    assert main(["report", str(tmp_path / "nope")]) == 3  # a directory that cannot be read
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("nlpik report: error:") and "nope" in err[0]


def test_a_file_or_a_directory_without_results_exits_2(capsys, tmp_path):
    f = tmp_path / "x.txt"
    f.write_text("hi")
    assert "not a directory" in one_error_line(capsys, ["report", str(f)])
    assert "no results.parquet" in one_error_line(capsys, ["report", str(tmp_path)])


def test_unknown_format_exits_2_naming_the_valid_ones(capsys, tmp_path):
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=2, history=False)
    line = one_error_line(capsys, ["report", str(run), "--format", "md,pdf"])
    assert "pdf" in line and "valid: md, html" in line
    assert not (tmp_path / "reports").exists()


def test_report_writes_into_reports_run_name_by_default(capsys, tmp_path, monkeypatch):
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=3, history=False, name="tiny-run")
    monkeypatch.chdir(tmp_path)
    assert main(["report", str(run), "--format", "md", "--dpi", "60"]) == 0
    out = capsys.readouterr().out
    assert "wrote reports/tiny-run/README.md" in out
    md = (tmp_path / "reports" / "tiny-run" / "README.md").read_text()
    assert md.startswith("# tiny-run — nlpik benchmark report")
    assert not (tmp_path / "reports" / "tiny-run" / "report.html").exists()


@pytest.mark.parametrize(
    "flag,value", [("--dpi", "0"), ("--shift-ms", "-1"), ("--shift-ms", "0"), ("--penalty", "0")]
)
def test_bad_numbers_exit_2(capsys, tmp_path, flag, value):
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=2, history=False)
    assert flag in one_error_line(capsys, ["report", str(run), flag, value])
