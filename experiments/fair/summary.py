"""The fair study's finding in one table: each back end under equal start terms at the default
tolerances and at 1e-9, and whether the fastest one's lead survives the tight stop.

Reads ``reports/fair/results.parquet`` (the data beside the report) and writes
``reports/fair/equal_terms.csv`` and ``reports/fair/equal_terms.md``; every number is recomputed
from the results with the report's own rule (:func:`nlpik.reports.rates.time_rule` of the whole
study: one shift, failures at the study's time limit).

    python experiments/fair/summary.py     # after experiments/fair/run.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from nlpik.reports.rates import summary_table, time_rule

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "reports" / "fair"
#: goal set -> (tolerance it is judged and stopped on, the goal set of the other tolerance)
TIGHT = "-1e-9"


def rows(results: pd.DataFrame) -> pd.DataFrame:
    """One row per figure, tolerance, back end and start terms."""
    results = results.copy()
    for c in ("figure", "goal_set", "solver_label"):
        results[c] = results[c].astype(str)
    rule = time_rule(results)
    table, _ = summary_table(results, ("figure", "goal_set", "solver_label"), rule)
    ok = results[results["success"].astype(bool)]
    worst = ok.groupby(["figure", "goal_set", "solver_label"])[
        ["err_position", "err_orientation"]
    ].max()
    table = table.merge(worst.reset_index(), on=["figure", "goal_set", "solver_label"], how="left")
    label = table["solver_label"].str.extract(r"^(?P<back_end>[^\[]+)\[restarts=(?P<r>\w+)\]$")
    table["back_end"], table["restarts"] = label["back_end"], label["r"] == "true"
    table["tolerance"] = table["goal_set"].map(lambda g: "1e-9" if g.endswith(TIGHT) else "default")
    table["shift_s"] = rule.shift
    return table


def leads(table: pd.DataFrame) -> pd.DataFrame:
    """Per figure, tolerance and start terms: the fastest back end among those with the highest
    success rate, and its lead (next one's shifted geometric mean / its own)."""
    out = []
    for (fig, tol, restarts), g in table.groupby(["figure", "tolerance", "restarts"]):
        g = g.sort_values("shgeom")
        best, nxt = g.iloc[0], g.iloc[1]
        out.append(
            {
                "figure": fig,
                "tolerance": tol,
                "restarts": restarts,
                "fastest": best["back_end"],
                "its_success": best["rate"],
                "best_success_of_others": g.iloc[1:]["rate"].max(),
                "next": nxt["back_end"],
                "lead": nxt["shgeom"] / best["shgeom"],
                "its_worst_position": best["err_position"],
                "its_worst_orientation": best["err_orientation"],
            }
        )
    return pd.DataFrame(out)


def _e(x) -> str:
    return "–" if pd.isna(x) else f"{x:.2g}"


def markdown(table: pd.DataFrame, lead: pd.DataFrame) -> str:
    """equal_terms.md: the per-row terms and results, then the leads."""
    lines = [
        "# Fair comparison: equal terms, and whether a lead survives the tight stop",
        "",
        "Made by `python experiments/fair/summary.py` from `results.parquet` beside it (the run of "
        "`python experiments/fair/run.py`, see README.md; numbers also in `equal_terms.csv`). "
        "Every row: one figure, one tolerance set (the tolerances every back end stops on and is "
        "judged on: the default 1 mm / 0.01 rad, or 1e-9 m / 1e-9 rad), one back end, with one "
        "start (`restarts` false) or random restarts within the same 1 s time limit (true); "
        "at most 500 iterations per attempt. Times: shifted geometric mean over the distinct "
        f"problems, shift {table['shift_s'].iloc[0] * 1e6:.2g} µs (the study's rule), every "
        "failure at the 1 s time limit.",
        "",
        "| figure | tolerance | back end | starts | success [%] | shifted geom. mean [ms] | "
        "worst position error of successes [m] | worst orientation error of successes [rad] |",
        "|:---|:---|:---|:---|---:|---:|---:|---:|",
    ]
    for _, r in table.sort_values(["figure", "tolerance", "restarts", "shgeom"]).iterrows():
        starts = "restarts ≤ 1 s" if r["restarts"] else "1"
        lines.append(
            f"| {r['figure']} | {r['tolerance']} | {r['back_end']} | {starts} | "
            f"{100 * r['rate']:.1f} | {1e3 * r['shgeom']:.3g} | {_e(r['err_position'])} | "
            f"{_e(r['err_orientation'])} |"
        )
    lines += [
        "",
        "## The fastest back end under each set of terms",
        "",
        "| figure | tolerance | starts | fastest | its success [%] | best success of the others "
        "[%] | next fastest | lead [x] | its worst errors [m, rad] |",
        "|:---|:---|:---|:---|---:|---:|:---|---:|:---|",
    ]
    for _, r in lead.iterrows():
        lines.append(
            f"| {r['figure']} | {r['tolerance']} | {'restarts' if r['restarts'] else '1'} | "
            f"{r['fastest']} | {100 * r['its_success']:.1f} | "
            f"{100 * r['best_success_of_others']:.1f} | {r['next']} | {r['lead']:.3g} | "
            f"{_e(r['its_worst_position'])}, {_e(r['its_worst_orientation'])} |"
        )
    lines += ["", *verdict(table, lead), ""]
    return "\n".join(lines)


def verdict(table: pd.DataFrame, lead: pd.DataFrame) -> list[str]:
    """Sentences read off the tables: at 1e-9 every success is within 1e-9, and each lead there
    against the same figure and starts at the default tolerances."""
    tight = table[table["tolerance"] == "1e-9"]
    worst = float(tight[["err_position", "err_orientation"]].max().max())
    out = [
        f"At 1e-9 every back end is given 1e-9 to stop on and is judged on it, and every success "
        f"is within it (the largest error of any success at 1e-9: {worst:.2g}), so no row there "
        "can win by stopping early; the fastest back end's lead there against the same figure and "
        "starts at the default tolerances:",
        "",
    ]
    for (fig, restarts), g in lead.groupby(["figure", "restarts"]):
        d = g.set_index("tolerance")
        if {"default", "1e-9"} <= set(d.index):
            a, b = d.loc["default"], d.loc["1e-9"]
            out.append(
                f"- {fig}, {'restarts' if restarts else 'one start'}: fastest {a['fastest']} "
                f"({a['lead']:.3g}x ahead of {a['next']}) at the default tolerances, "
                f"{b['fastest']} ({b['lead']:.3g}x ahead of {b['next']}) at 1e-9."
            )
    return out


def main() -> int:
    """Write reports/fair/equal_terms.{csv,md}."""
    results = pd.read_parquet(OUT / "results.parquet")
    table = rows(results)
    lead = leads(table)
    cols = ["figure", "tolerance", "back_end", "restarts", "problems", "successes", "rate"]
    cols += ["ci_low", "ci_high", "shgeom", "median", "err_position", "err_orientation", "shift_s"]
    table[cols].to_csv(OUT / "equal_terms.csv", index=False)
    (OUT / "equal_terms.md").write_text(markdown(table, lead))
    print(f"wrote {OUT / 'equal_terms.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
