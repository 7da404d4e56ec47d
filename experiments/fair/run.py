"""A fair comparison: UR5 and Talos (example-robot-data), six back ends each with one start and
with restarts, at the default tolerances and at 1e-9; the report states every row's terms.

Run from the repository root (``make study-fair``):

    python experiments/fair/run.py                # the run (a few minutes) and its report
    python experiments/fair/run.py --report-only  # the report from runs/fair as it is
    python experiments/fair/run.py --resume       # go on with an interrupted run

The URDFs are example-robot-data's (a test dependency: ``pip install -e '.[test]'``); this script
finds them and gives their paths to ``experiments/fair/config.toml`` as ``--set`` overrides, so
``run.json`` records them.  The run goes to ``runs/fair``, its report to ``reports/fair``, with
``equal_terms.md`` (summary.py) beside it.
"""

from __future__ import annotations

import argparse
import sys
import sysconfig
from pathlib import Path

from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.reports import write_report

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
ROBOTS = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"
FILES = ("ur_description/urdf/ur5_robot.urdf", "talos_data/robots/talos_reduced.urdf")


def overrides() -> list[str]:
    """``figures[i].file=...`` for the two URDFs; exits with one line if they are missing."""
    paths = [ROBOTS / f for f in FILES]
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        raise SystemExit(
            f"experiments/fair: example-robot-data is not installed (no {missing[0]}); "
            "pip install -e '.[test]'"
        )
    return [f'figures[{i}].file="{p}"' for i, p in enumerate(paths)]


def main(argv: list[str] | None = None) -> int:
    """Run the comparison (unless --report-only) and write its report."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--report-only", action="store_true", help="only the report, from runs/fair")
    ap.add_argument("--resume", action="store_true", help="go on with runs/fair where it stopped")
    args = ap.parse_args(argv)
    out = ROOT / "runs" / "fair"
    if not args.report_only:
        res = run_experiment(
            load_config(HERE / "config.toml", overrides()), out, resume=args.resume
        )
        print(f"{res.n_run} cases in {res.wall_time:.0f} s -> {out}", flush=True)
    write_report(out, ROOT / "reports" / "fair", svg=False)
    print("report: reports/fair/README.md", flush=True)
    sys.path.insert(0, str(HERE))
    from summary import main as summary  # experiments/fair/summary.py: equal_terms.md

    summary()
    return 0


if __name__ == "__main__":
    sys.exit(main())
