"""Solver comparison on highly articulated figures: run both configs of this study and write
their reports.

Run from the repository root (``make study-comparison`` does this):

    python experiments/comparison/run.py                # both runs, then both reports
    python experiments/comparison/run.py --report-only  # only the reports, from runs/ as they are

``config.toml`` (the 9D pose tasks, every back end that takes pose goals) runs into
``runs/comparison`` with its report in ``reports/comparison/``; ``position.toml`` (the same tasks
with position goals only, where ccd and fabrik can take part) into ``runs/comparison-position``
with its report in ``reports/comparison/position/``.  Two runs rather than one because a config
cannot restrict a back end to some goal sets: ccd and fabrik would refuse every pose goal set
(an ``error`` row each, counted as failures in every table and plot).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.reports import write_report

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: (config, run directory, report directory), relative to the repository root
RUNS = (
    ("experiments/comparison/config.toml", "runs/comparison", "reports/comparison"),
    (
        "experiments/comparison/position.toml",
        "runs/comparison-position",
        "reports/comparison/position",
    ),
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--report-only", action="store_true", help="write the reports from the existing runs"
    )
    args = ap.parse_args(argv)
    for config, out, report in RUNS:
        if not args.report_only:
            t0 = time.perf_counter()
            res = run_experiment(load_config(ROOT / config), ROOT / out)
            print(
                f"{config}: {res.n_run} cases in {time.perf_counter() - t0:.0f} s -> {out}",
                flush=True,
            )
        # every figure gets its convergence plot (the default draws four of the six)
        # PNG only: small to commit
        write_report(ROOT / out, ROOT / report, max_convergence_figures=6, svg=False)
        print(f"report: {report}/README.md", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
