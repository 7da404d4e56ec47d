"""write_report on synthetic run directories: files written, images embedded and referenced,
tables in the stated order with the numbers of the data, skipped plots explained."""

from __future__ import annotations

import base64
import re

import pandas as pd
import pytest
from report_fixtures import write_run_dir

from nlpik.reports import ReportError, load_run, write_report


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One full report (two figures, three solvers, history) shared by the checks below; to save
    time, convergence is drawn for one figure only."""
    base = tmp_path_factory.mktemp("report")
    run = write_run_dir(base / "run", dofs=(7, 14), n_targets=6)
    out = write_report(run, base / "out", max_convergence_figures=1)
    return run, out, (out / "README.md").read_text(), (out / "report.html").read_text()


def test_writes_readme_html_and_every_referenced_image(report):
    _, out, md, _ = report
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    plots = {"success.png", "times.png", "profile.png", "scaling.png", "convergence-chain-7.png"}
    figures = {"figure-chain-7.png", "figure-chain-14.png"}  # rendered figures: PNG only
    assert plots | figures == set(refs)
    assert "Convergence is drawn for 1 of 2 figures" in md
    for ref in refs:
        assert (out / ref).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for ref in plots:
        assert (out / ref).with_suffix(".svg").read_text().lstrip().startswith("<?xml")
    svg_refs = re.findall(r"\[SVG\]\(([^)]+)\)", md)
    assert sorted(svg_refs) == sorted(r.replace(".png", ".svg") for r in plots)


def test_svg_false_writes_and_links_no_svg(report):
    run, out, _, _ = report
    slim = write_report(
        run, out.parent / "slim", formats=("md",), max_convergence_figures=1, svg=False
    )
    md = (slim / "README.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert refs and all((slim / r).exists() for r in refs)
    assert not list(slim.glob("*.svg")) and "[SVG]" not in md


def test_html_embeds_the_same_pngs_as_data_uris(report):
    _, out, md, html = report
    assert "data:image/png;base64," in html
    blobs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(blobs) == 5 + 2  # plots + rendered figures
    on_disk = {(out / name).read_bytes() for name in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)}
    assert {base64.b64decode(b) for b in blobs} == on_disk
    assert 'src="' not in html.replace('src="data:', "")  # nothing loaded from outside


def test_setup_tables_come_before_the_results(report):
    _, _, md, html = report
    order = [
        md.index(h)
        for h in (
            "### Versions",
            "### Machine",
            "### Solver settings",
            "### Tolerances",
            "## Results",
            "## Plots",
        )
    ]
    assert order == sorted(order)
    assert "| `casadi` | 3.8.2 |" in md and "Synthetic CPU @ 3 GHz" in md
    assert html.index("Versions") < html.index("Machine") < html.index("Results")


def test_solver_settings_show_what_differs_and_fold_the_rest(report):
    _, _, md, html = report
    section = md[md.index("### Solver settings") : md.index("### Tolerances")]
    # the run's time limit (0.5 s, not the default) is shared by all; dls's damping is swept
    assert "Every solver label ran with `time_limit=0.5`." in section
    assert "| solver | back end | settings |" in section
    assert "| dls[damping=0.1] | `dls` | `damping=0.1` |" in section
    assert "| ipopt | `ipopt` | – (defaults) |" in section
    assert "| zhao-badler | `zhao-badler` | – (defaults) |" in section
    # every resolved setting, folded away in both formats
    assert (
        "<details>" in section
        and "| dls[damping=0.1] | `damping=0.1`, `max_iter=200`, `time_limit=0.5`, `tol=1e-10` |"
        in section
    )
    assert html.count("<details><summary>Resolved settings of each solver label") == 1
    assert "<code>max_iter=200</code>, <code>time_limit=0.5</code>, <code>tol=1e-10</code>" in html


def test_tolerances_merge_defaults_experiment_and_goal_set(report):
    _, _, md, _ = report
    # defaults aim 0.01, distance 0.001; experiment position 2e-3; goal set 'reach' orientation 0.05
    assert "| reach | 0.002 | 0.05 | 0.01 | 0.001 | 0.001 | 0.001 | 0.001 | 1e-06 |" in md
    assert "position [m]" in md and "orientation [rad]" in md


def test_status_counts_and_success_rates_are_those_of_the_data(report):
    run, _, md, _ = report
    res = pd.read_parquet(run / "results.parquet")
    for label, g in res.groupby("solver_label"):
        counts = g.status.value_counts()
        row = next(
            line
            for line in md.splitlines()
            if line.startswith(f"| {label} |") and line.endswith(f"| {len(g)} |")
        )
        cells = [c.strip() for c in row.strip("|").split("|")]
        header = next(line for line in md.splitlines() if line.startswith("| solver | success | "))
        names = [c.strip() for c in header.strip("|").split("|")]
        for name, cell in zip(names[1:-1], cells[1:-1], strict=True):
            assert int(cell) == counts.get(name, 0), (label, name)
        if counts.get("error", 0):
            assert f"| {label} | error | {counts['error']} | RuntimeError: boom |" in md
        rate = f"{100 * g.success.mean():.1f}"
        assert any(line.startswith(f"| {label} | {len(g)} | {rate} |") for line in md.splitlines())


def test_report_states_shift_failure_policy_and_errors_of_failures(report):
    _, _, md, _ = report
    assert "the study's shift of" in md and "of the 10th percentile of the successful" in md
    assert "every failed solve counts at one penalty, the study's time limit (0.5 s)" in md
    assert "### Errors of the failures" in md and "err_position [m]" in md


def test_single_dof_run_without_history_skips_scaling_and_convergence_with_notes(tmp_path):
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=4, history=False)
    out = write_report(run, tmp_path / "out", formats=("md",))
    md = (out / "README.md").read_text()
    assert not (out / "report.html").exists()
    assert "No scaling with degrees of freedom plot: the run has a single DoF (7)" in md
    assert "No convergence plot: the run recorded no per-iteration history" in md
    assert not (out / "scaling.png").exists() and (out / "success.png").exists()


def test_unfinished_run_is_read_from_parts_and_says_so(tmp_path):
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=4, history=False, complete=False)
    data = load_run(run)
    assert not data.complete and len(data.results) == 6  # half of 4 targets x 3 solvers
    assert any("not complete" in n for n in data.notes)


def test_missing_or_empty_run_directory_is_a_report_error(tmp_path):
    with pytest.raises(ReportError, match="does not exist"):
        load_run(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match="no results.parquet"):
        load_run(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    pd.DataFrame({"case_id": ["x"], "figure": ["f"]}).to_parquet(bad / "results.parquet")
    with pytest.raises(ReportError, match="missing column"):
        load_run(bad)
    with pytest.raises(ReportError, match="unknown report format"):
        write_report(bad, tmp_path / "o", formats=("pdf",))


def test_rewriting_a_report_removes_plots_it_no_longer_draws(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "convergence-chain-99.png").write_bytes(b"old")
    (out / "notes.png").write_bytes(b"mine")  # not named like a report plot: kept
    run = write_run_dir(tmp_path / "run", dofs=(7,), n_targets=3, history=False)
    write_report(run, out, formats=("md",))
    assert not (out / "convergence-chain-99.png").exists()
    assert (out / "notes.png").read_bytes() == b"mine" and (out / "times.png").exists()
