"""Scaling with DoF: run the three configs of this study, write their reports and a summary table.

Run from the repository root (``make study-scaling`` does this):

    python experiments/scaling/run.py                # the three runs, their reports, the summary
    python experiments/scaling/run.py --report-only  # reports and summary from runs/ as they are

``config.toml`` (9D tip pose + mid position, the back ends that scale, chains of 10-1000 joints)
runs into ``runs/scaling`` with its report in ``reports/scaling/``; ``exact_hessian.toml`` (IPOPT,
fatrop, SQP Gauss-Newton, 10-300 joints) into ``runs/scaling-exact-hessian`` ->
``reports/scaling/exact-hessian/``; ``position.toml`` (ccd, fabrik and others on position goals)
into ``runs/scaling-position`` -> ``reports/scaling/position/``.  Separate runs because a config
cannot keep one back end off one figure, and IPOPT's exact Hessian for chain-1000 takes minutes
to build.

``reports/scaling/summary.md`` gathers, per run, solver and DoF: the median solve time, median
time per iteration, median iterations, success count, the setup time (preparing the back end:
for IPOPT/fatrop building the derivative functions and the solver) and the problem build time,
and the fitted slopes k of median time = c * dof^k (the same fit as the reports' scaling plots).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments.config import load_config
from nlpik.experiments.runner import run_experiment
from nlpik.reports import load_run, write_report
from nlpik.reports.plots.scaling import scaling_slopes
from nlpik.reports.stats import fit_power_law

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
#: (config, run directory, report directory), relative to the repository root
#: setup slopes are left out (–) for back ends whose setup stays below this [s]: nothing to fit
SETUP_FLOOR = 1e-3
RUNS = (
    ("experiments/scaling/config.toml", "runs/scaling", "reports/scaling"),
    (
        "experiments/scaling/exact_hessian.toml",
        "runs/scaling-exact-hessian",
        "reports/scaling/exact-hessian",
    ),
    ("experiments/scaling/position.toml", "runs/scaling-position", "reports/scaling/position"),
)


def per_dof(res: pd.DataFrame) -> pd.DataFrame:
    """One row per (solver_label, dof): medians of the successful solves (as the fits use), solves,
    successes, setup and build [s]."""
    ok = res["success"].astype(bool)
    r = res.assign(
        per_iter=(res["solve_time"] / res["iterations"].where(res["iterations"] > 0)).where(ok),
        t_ok=res["solve_time"].where(ok),
    )
    g = r.groupby(["solver_label", "dof"])
    return pd.DataFrame(
        {
            "solves": g.size(),
            "successes": g["success"].sum(),
            "median_solve_s": g["t_ok"].median(),
            "median_per_iter_s": g["per_iter"].median(),
            "median_iterations": g["iterations"].median(),
            "setup_s": g[
                "setup_time"
            ].sum(),  # a back end is prepared once per problem: the sum is that once
            "build_s": r.groupby("dof")["build_time"]
            .sum()
            .reindex(g.size().index.get_level_values("dof"))
            .to_numpy(),
        }
    ).reset_index()


def summary(runs: list[tuple[str, pd.DataFrame, dict]]) -> str:
    lines = [
        "# Scaling with DoF — summary of the three runs",
        "",
        (
            "Written by `experiments/scaling/run.py` from `runs/scaling*/results.parquet`. Times "
            "are wall clock [s] on a machine shared with other sessions (load average at each "
            "run's start below). `setup` is preparing the back end for the figure (IPOPT/fatrop: "
            "building the CasADi derivative functions, with the exact Hessian, and the nlpsol; "
            "charged to the first solve of each problem), `build` is building the NLP of the "
            "figure × goal set (symbols and functions, once per problem); neither is in the solve "
            "times. Slopes k are least-squares fits of log(median) = k log(dof) + c over the DoF "
            "values, as in the reports' scaling plots; the medians are of the successful solves "
            "(failures are left out: their times say when a back end stopped, not how its cost "
            "grows); a setup slope is – where the setup stays below 1 ms."
        ),
        "",
    ]
    for name, res, meta in runs:
        load = meta.get("machine", {}).get("loadavg")
        lines += [
            f"## {name}",
            "",
            (
                f"{len(res)} solves, wall time {meta.get('wall_time', float('nan')):.0f} s, "
                f"load average at start {load}."
            ),
            "",
        ]
        t = per_dof(res)
        lines += [
            (
                "| solver | DoF | solves | successes | median solve [s] | median per iteration "
                "[s] | median iterations | setup [s] | build [s] |"
            ),
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in t.itertuples():
            lines.append(
                f"| {r.solver_label} | {r.dof} | {r.solves} | {int(r.successes)} | "
                f"{r.median_solve_s:.3g} | {r.median_per_iter_s:.3g} | {r.median_iterations:.0f} | "
                f"{r.setup_s:.3g} | {r.build_s:.3g} |"
            )
        # one family here (chains of one goal set): key the fits by solver label
        slopes = {lab: v for (lab, _), v in scaling_slopes(res).items()}
        per_it = {lab: v for (lab, _), v in scaling_slopes(res, per_iteration=True).items()}
        setup = {lab: g for lab, g in t[t.setup_s > 0].groupby("solver_label")}
        top = sorted(t["dof"].unique())[-2:]
        lines += [
            "",
            (
                "Slopes: the fit over every DoF value (as in the plot), and the local slope "
                f"between the two largest ({top[0]} and {top[1]} DoF), which shows the asymptotic "
                "cost better where a fixed per-solve or per-iteration overhead flattens the small "
                "sizes."
            ),
            "",
            (
                "| solver | time per solve | time per iteration | setup | per solve, "
                f"{top[0]}→{top[1]} | per iteration, {top[0]}→{top[1]} | setup, {top[0]}→{top[1]} |"
            ),
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        for lab in sorted(slopes):
            s = setup.get(lab)
            timed = s is not None and s["dof"].nunique() >= 2 and s["setup_s"].max() >= SETUP_FLOOR
            ks = fit_power_law(s["dof"], s["setup_s"])[0] if timed else float("nan")
            loc = t[(t.solver_label == lab) & t.dof.isin(top)].set_index("dof")
            local = [
                float(np.log(loc.loc[top[1], c] / loc.loc[top[0], c]) / np.log(top[1] / top[0]))
                if len(loc) == 2 and loc[c].gt(0).all()
                else float("nan")
                for c in ("median_solve_s", "median_per_iter_s", "setup_s")
            ]
            if not timed:
                local[2] = float("nan")
            cells = [slopes[lab][0], per_it.get(lab, (float("nan"),))[0], ks, *local]
            lines.append(
                f"| {lab} | " + " | ".join("–" if np.isnan(v) else f"{v:.2f}" for v in cells) + " |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--report-only", action="store_true", help="write the reports from the existing runs"
    )
    args = ap.parse_args(argv)
    done = []
    for config, out, report in RUNS:
        if not args.report_only:
            t0 = time.perf_counter()
            res = run_experiment(load_config(ROOT / config), ROOT / out)
            print(
                f"{config}: {res.n_run} cases in {time.perf_counter() - t0:.0f} s -> {out}",
                flush=True,
            )
        write_report(ROOT / out, ROOT / report)
        data = load_run(ROOT / out)
        done.append((data.name, data.results, data.meta))
        print(f"report: {report}/README.md", flush=True)
    (ROOT / "reports/scaling/summary.md").write_text(summary(done), encoding="utf-8")
    print("summary: reports/scaling/summary.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
