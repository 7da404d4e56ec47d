"""Unreachable and conflicting goals: run the config, write the report, then the extra analysis.

Run from the repository root (``make study-unreachable`` does this):

    python experiments/unreachable/run.py                # run, report, analysis
    python experiments/unreachable/run.py --report-only  # report and analysis from runs/unreachable

The report writes its data (results.parquet, run.json, history.parquet) beside it, and the
analysis reads that committed copy, so both can be checked against and redrawn from it.

The run is ``nlpik run experiments/unreachable/config.toml --out runs/unreachable``; the report
``nlpik report runs/unreachable --out reports/unreachable --no-svg`` (PNG only, small to commit);
then ``analyse.py`` adds ``objective-vs-best.png`` and ``analysis.md`` (each back end's final
objective against the best over back ends on the same target, and the best against a lower bound
from the goals alone).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NLPIK = [sys.executable, "-m", "nlpik"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--report-only", action="store_true", help="report and analysis from the existing run"
    )
    args = ap.parse_args(argv)
    if not args.report_only:
        subprocess.run(
            [*NLPIK, "run", "experiments/unreachable/config.toml", "--out", "runs/unreachable"],
            cwd=ROOT,
            check=True,
        )
    subprocess.run(
        [*NLPIK, "report", "runs/unreachable", "--out", "reports/unreachable", "--no-svg"],
        cwd=ROOT,
        check=True,
    )
    subprocess.run([sys.executable, str(HERE / "analyse.py")], cwd=ROOT, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
