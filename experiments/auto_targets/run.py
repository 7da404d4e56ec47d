"""The default back end's targets (issue 20), measured: no compile wait, stop when done, the
tolerance asked for, and the held-out speed.

Run from the repository root:

    python experiments/auto_targets/run.py              # every section (about 15 minutes)
    python experiments/auto_targets/run.py --report-only  # the README again from the data

Each section writes its rows to ``reports/auto_targets/*.csv`` and its load and times to
``machine.json``; ``report.py`` writes the README from those files alone.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = ROOT / "reports" / "auto_targets"
sys.path.insert(0, str(HERE))

import baseline  # noqa: E402
import cold  # noqa: E402
import report  # noqa: E402
import warm  # noqa: E402

SECTIONS = (
    "cold", "cli", "switch", "race", "baseline", "unreachable", "near_tolerance", "tolerance",
)  # fmt: skip
#: The CLI command's two goals (a pose and a position), as the issue timed it.
CLI_GOALS = ["pose:right_hand:0.35,-0.25,1.25:1,0,0,0", "position:left_hand:0.3,0.3,1.2"]


def load() -> float:
    """The one-minute load average."""
    return os.getloadavg()[0]


def section(meta: dict, name: str, fn):
    """Run one section, recording the load before and after and its wall time."""
    before, t = load(), time.perf_counter()
    out = fn()
    meta["sections"][name] = {"load_before": before, "load_after": load(),
                              "seconds": time.perf_counter() - t}  # fmt: skip
    print(f"{name}: {meta['sections'][name]}", flush=True)
    return out


def cold_section(reps: int) -> pd.DataFrame:
    rows = []
    for i in range(reps):
        rows.append(cold.run_script("humanoid", 100 + i))
    for i in range(2):
        rows.append(cold.run_script("chain-1000", 200 + i))
    for i in range(reps):
        rows.append(cold.run_script("talos", 300 + i))
    return pd.DataFrame(rows).drop(columns=["first_msg"], errors="ignore")


def cli_section(pairs: int) -> pd.DataFrame:
    warm_dir = Path(tempfile.mkdtemp(prefix="nlpik-warm-"))
    cold.prebuild_cli(CLI_GOALS, warm_dir)
    rows = []
    for i in range(pairs):  # paired: cold, warm, one after the other
        for kind, folder in (
            ("cold", Path(tempfile.mkdtemp(prefix="nlpik-cold-"))),
            ("warm", warm_dir),
        ):
            wall, ok = cold.time_cli(CLI_GOALS, folder)
            rows.append({"pair": i, "cache": kind, "wall": wall, "success": ok})
    return pd.DataFrame(rows)


def switch_section() -> pd.DataFrame:
    doc = cold.run_script("switch", 400)
    rows = pd.DataFrame(doc["rows"], columns=["t", "wall", "success", "compiled", "builds_done"])
    rows["switched"] = doc["switched"]
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--targets", type=int, default=200, help="targets per race model")
    ap.add_argument(
        "--sections",
        default=",".join(SECTIONS),
        help=f"the sections to run again (the others' data is kept): {','.join(SECTIONS)}",
    )
    args = ap.parse_args()
    if args.report_only:
        report.write(OUT)
        return 0
    OUT.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT)
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "src"], capture_output=True, text=True, cwd=ROOT
    )
    old = OUT / "machine.json"
    meta = {
        "command": "python experiments/auto_targets/run.py",
        "git_commit": commit.stdout.strip(),
        "git_dirty": bool(dirty.stdout.strip()),
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "sections": json.loads(old.read_text())["sections"] if old.exists() else {},
    }
    want = set(args.sections.split(","))
    n = args.targets
    if "cold" in want:
        section(meta, "cold", lambda: cold_section(5)).to_csv(OUT / "cold.csv", index=False)
    if "cli" in want:
        section(meta, "cli", lambda: cli_section(5)).to_csv(OUT / "cli.csv", index=False)
    if "switch" in want:
        section(meta, "switch", switch_section).to_csv(OUT / "switch.csv", index=False)

    def races():
        rows = []
        for name in warm.RACE:  # warm: the libraries built first (foreground), then timed
            warm.race(name, 1, {"fast_settings": {"compile": "wait"}})
            rows += [{**r, "route": "compiled"} for r in warm.race(name, n)]
        vm = {"fast_settings": {"compile": False}}
        rows += [{**r, "route": "vm"} for r in warm.race("humanoid", n, vm)]
        rows += [{**r, "route": "vm, 1 s"} for r in warm.race("humanoid", n, vm, budget=1.0)]
        return pd.DataFrame(rows)

    if "race" in want:
        section(meta, "race", races).to_csv(OUT / "race.csv", index=False)

    if "baseline" in want:
        base = section(meta, "baseline", lambda: pd.DataFrame(baseline.turns(ROOT, n)))
        base.to_csv(OUT / "baseline.csv", index=False)

    def unreachable():
        rows, reach = warm.unreachable()
        pd.DataFrame(reach).to_csv(OUT / "reachable.csv", index=False)
        return pd.DataFrame(rows)

    if "unreachable" in want:
        section(meta, "unreachable", unreachable).to_csv(OUT / "unreachable.csv", index=False)
    if "near_tolerance" in want:
        near = section(meta, "near_tolerance", lambda: pd.DataFrame(warm.near_tolerance()))
        near.to_csv(OUT / "near_tolerance.csv", index=False)
    if "tolerance" in want:
        tol = section(meta, "tolerance", lambda: pd.DataFrame(warm.tolerance()))
        tol.to_csv(OUT / "tolerance.csv", index=False)
    (OUT / "machine.json").write_text(json.dumps(meta, indent=2) + "\n")
    report.write(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
