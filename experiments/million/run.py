"""A sweep of a million small cases: runs, is killed, resumes and reports with bounded memory.

Run from the repository root (``make study-million``):

    python experiments/million/run.py                    # 10^6 cases, about 12 minutes here
    python experiments/million/run.py --targets 500      # 10^4 cases (the test suite's size)
    python experiments/million/run.py --part 1           # the same in three shorter jobs:
    python experiments/million/run.py --part 2           # killed session, resumed one,
    python experiments/million/run.py --part 3           # report and check

Steps, each a separate ``nlpik`` process as a user would type it:

1. ``nlpik run experiments/million/config.toml --out runs/million`` (serial: the driver is the
   process that solves and stores), SIGKILLed once about ``--kill-at`` of the cases are stored;
2. the same command with ``--resume``;
3. ``nlpik report runs/million --out runs/million-report --no-svg``.

The peak resident memory of each process is read from ``/proc/PID/status`` (VmHWM) while it
runs, and the wall time of each.  Then the results are checked: every case exactly once (in
results.parquet and across the parts), in expansion order, none marked ``error`` or ``timeout``
(the kill cost no case), and a sample of cases — half of them from around where the run was
killed — solved again in this process gives the stored joints.  Writes
``reports/million/summary.json`` and ``reports/million/README.md`` (numbers from the JSON); the
10^6-row tables stay in runs/ (about 60 MB), not committed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from nlpik.experiments import metadata

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CONFIG = HERE / "config.toml"


def _peak_mib(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def timed(argv: list[str], stop=None) -> dict:
    """Run ``argv``; its wall time [s], peak memory [MiB], exit code; ``stop()`` true kills it."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
    peak, killed = 0.0, False
    while proc.poll() is None:
        peak = max(peak, _peak_mib(proc.pid))
        if stop is not None and stop():
            peak = max(peak, _peak_mib(proc.pid))
            proc.send_signal(signal.SIGKILL)
            killed = True
            break
        time.sleep(0.05)
    rc = proc.wait()
    err = proc.stderr.read().decode()
    if rc and not killed:
        raise SystemExit(f"{' '.join(argv)} failed ({rc}):\n{err}")
    return {"wall_s": time.perf_counter() - t0, "peak_mib": peak, "rc": rc, "killed": killed}


def stored(out: Path) -> int:
    """Rows in the results parts on disk (chunks of 500 rows)."""
    parts = list((out / "parts").glob("results-*.parquet")) if (out / "parts").is_dir() else []
    return sum(pq.ParquetFile(p).metadata.num_rows for p in parts if p.stat().st_size)


def check(out: Path, n: int, killed_at: int, sample: int = 200, seed: int = 0) -> dict:
    """Every case once, in order, none lost to the kill; a sample solved again agrees."""
    from nlpik.experiments.cases import expand
    from nlpik.experiments.config import load_config
    from nlpik.experiments.worker import run_case

    res = pq.read_table(out / "results.parquet", columns=["case_index", "status", "q"])
    idx = res.column("case_index").to_numpy()
    in_parts = np.concatenate(
        [
            pq.read_table(p, columns=["case_index"]).column(0).to_numpy()
            for p in (out / "parts").glob("results-*.parquet")
        ]
    )
    names, counts = np.unique(res.column("status").to_numpy(False), return_counts=True)
    statuses = dict(zip(names, counts, strict=True))
    rng = np.random.default_rng(seed)
    near = np.clip(killed_at + rng.integers(-sample, sample, sample // 2), 0, n - 1)
    picks = np.unique(np.concatenate([near, rng.integers(0, n, sample - sample // 2)]))
    cases = expand(load_config(CONFIG, _sets(n)))
    q = res.column("q")
    worst = 0.0
    for i in picks:
        again = run_case(cases[int(i)]).row["q"]
        worst = max(worst, float(np.max(np.abs(np.asarray(again) - np.asarray(q[int(i)].as_py())))))
    return {
        "rows": int(res.num_rows),
        "in_order": bool(np.array_equal(idx, np.arange(n))),
        "most_copies_in_parts": int(np.bincount(in_parts, minlength=n).max()),
        "missing_from_parts": int((np.bincount(in_parts, minlength=n) == 0).sum()),
        "statuses": {str(k): int(v) for k, v in statuses.items()},
        "resolved_sample": int(len(picks)),
        "resolved_max_joint_difference": worst,
    }


def _sets(n_cases: int) -> list[str]:
    return [f"goal_sets[0].targets={n_cases // 20}"]


def main(argv=None) -> int:
    """Run, kill, resume, report, check; write reports/million.  ``--part`` splits it into three
    shorter jobs (1: the killed session, 2: the resumed one, 3: report and check), each reading
    what the one before left in ``runs/million-study.json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=50_000, help="targets (x 20 cases each)")
    ap.add_argument("--kill-at", type=float, default=0.5, help="fraction stored before SIGKILL")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "million")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("--part", type=int, choices=(1, 2, 3), help="only this part (default: all)")
    args = ap.parse_args(argv)
    n = args.targets * 20
    run_dir, rep_dir = args.runs / "million", args.runs / "million-report"
    state_file = args.runs / "million-study.json"
    nlpik = [sys.executable, "-m", "nlpik"]
    base = [*nlpik, "run", str(CONFIG), "--out", str(run_dir), "--quiet", "--set", *_sets(n)]
    parts = (1, 2, 3) if args.part is None else (args.part,)
    if 1 in parts:
        for d in (run_dir, rep_dir):
            shutil.rmtree(d, ignore_errors=True)
        commit, dirty = metadata.git_commit(ROOT)
        state = {"cases": n, "load_before": os.getloadavg(), "git_commit": commit}
        state["git_dirty"] = dirty
        state["killed_session"] = timed(base, stop=lambda: stored(run_dir) >= args.kill_at * n)
        state["killed_session"]["cases_stored"] = stored(run_dir)
    else:
        state = json.loads(state_file.read_text())
        if state["cases"] != n:
            raise SystemExit(f"{state_file}: a study of {state['cases']} cases, not {n}")
    if 2 in parts:
        state["load_before_resume"] = os.getloadavg()
        second = timed([*base, "--resume"])
        meta = json.loads((run_dir / "run.json").read_text())
        state["resumed_session"] = {
            **second,
            "cases_run": n - state["killed_session"]["cases_stored"],
            "driver_max_rss_mib": meta.get("driver_max_rss_mib"),
        }
    if 3 not in parts:
        args.runs.mkdir(parents=True, exist_ok=True)
        state_file.write_text(json.dumps(state, indent=1, default=str) + "\n")
        print(f"part {args.part} done: {state_file}")
        return 0
    state["load_before_report"] = os.getloadavg()
    report = timed([*nlpik, "report", str(run_dir), "--out", str(rep_dir), "--no-svg"])
    result = check(run_dir, n, state["killed_session"]["cases_stored"])
    wall = sum(state[k]["wall_s"] for k in ("killed_session", "resumed_session")) + report["wall_s"]
    summary = {
        **state,
        "report": report,
        "check": result,
        "results_mib": (run_dir / "results.parquet").stat().st_size / 2**20,
        "cases_mib": (run_dir / "cases.parquet").stat().st_size / 2**20,
        "wall_s": wall,
        "load_after": os.getloadavg(),
        "command": "python experiments/million/run.py"
        + (f" --targets {args.targets}" if args.targets != 50_000 else "")
        + ("" if args.part is None else " --part 1, then --part 2, then --part 3"),
        "finished": metadata.now(),
        "machine": metadata.machine(),
        "versions": metadata.versions(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
    from report import write_readme  # experiments/million/report.py

    write_readme(args.out, summary)
    print(f"wrote {args.out / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    sys.exit(main())
