"""README.md of the million-case study from its summary.json (every number below comes from it;
``tests/test_committed_reports.py`` holds the README to the JSON)."""

from __future__ import annotations

import textwrap
from pathlib import Path

#: The targets the study checks against.
MAX_DRIVER_MIB = 2048.0
MAX_REPORT_S = 120.0


def write_readme(out: Path, s: dict) -> str:
    """Write ``out/README.md`` from summary ``s``; returns the text."""
    k, r, rep, c = s["killed_session"], s["resumed_session"], s["report"], s["check"]
    n = s["cases"]
    peak = max(k["peak_mib"], r["peak_mib"])
    met_mem = "met" if peak <= MAX_DRIVER_MIB else "NOT met"
    ok = (
        c["rows"] == n
        and c["in_order"]
        and c["most_copies_in_parts"] == 1
        and c["missing_from_parts"] == 0
        and set(c["statuses"]) <= {"success", "local_minimum", "max_iter"}
    )
    load = "; ".join(
        f"{what} {', '.join(f'{x:.2f}' for x in s[key])}"
        for what, key in (
            ("before the run", "load_before"),
            ("before the resume", "load_before_resume"),
            ("before the report", "load_before_report"),
        )
        if key in s
    )
    head = textwrap.fill(
        f"Command: `{s['command']}` (`make study-million`). Run of {s['finished']}, git "
        f"{str(s['git_commit'])[:10]}{' (dirty)' if s['git_dirty'] else ''}; "
        f"{s['machine']['cpu']}, {s['machine']['nproc']} cores shared with other sessions (load "
        f"average {load}); the three nlpik processes {s['wall_s']:.0f} s in all.",
        100,
        break_on_hyphens=False,
    )
    text = f"""# A million cases: run, SIGKILL, resume, report

{head}

The sweep (`experiments/million/config.toml`): chain-3 with one position goal, {n // 20} targets ×
10 starts × `auto` with and without restarts = {n} cases, no per-iteration history, serial (the
driver is the process that solves and stores). Each step is its own `nlpik` process; its peak
resident memory is read from `/proc/PID/status` (VmHWM) while it runs. The {n}-row tables stay in
`runs/million/` ({s["results_mib"]:.0f} MiB of results.parquet, {s["cases_mib"]:.1f} MiB of
cases.parquet); `summary.json` beside this file holds every number below.

| step | wall [s] | peak memory [MiB] | cases |
|:---|---:|---:|---:|
| `nlpik run`, SIGKILLed | {k["wall_s"]:.1f} | {k["peak_mib"]:.0f} | {k["cases_stored"]} stored |
| `nlpik run --resume` | {r["wall_s"]:.1f} | {r["peak_mib"]:.0f} | {r["cases_run"]} run |
| `nlpik report` | {rep["wall_s"]:.1f} | {rep["peak_mib"]:.0f} | {n} reported |

- Driver peak memory {peak:.0f} MiB (target ≤ {MAX_DRIVER_MIB:.0f} MiB: {met_mem});
  the resumed session's own record in run.json: {r["driver_max_rss_mib"]:.0f} MiB.
- `nlpik report` on the {n} rows: {rep["wall_s"]:.1f} s (target ≤ {MAX_REPORT_S:.0f} s:
  {"met" if rep["wall_s"] <= MAX_REPORT_S else "NOT met"}).
- Resume after SIGKILL: {c["rows"]} rows in results.parquet, in expansion order:
  {c["in_order"]}; across the parts every case is stored {c["most_copies_in_parts"]} time(s) at
  most and {c["missing_from_parts"]} are missing; statuses {c["statuses"]}; {c["resolved_sample"]}
  cases solved again (half from around the kill) give joints within
  {c["resolved_max_joint_difference"]:.1e} of the stored ones — nothing was lost
  ({"met" if ok else "NOT met"}).

How memory stays bounded: results go to the store in parts of 500 rows (or every 5 s); the case
list is cases.parquet (settings dictionary-encoded); `finalize` reads the parts' case indices
(8 bytes a row) and writes results.parquet a row group at a time from the parts that hold it; the
end-of-run summary and the report read only the columns they use and parse each distinct
settings string once.
"""
    (out / "README.md").write_text(text)
    return text
