"""Joint limits and linear constraints: measured violations per back end.

Run from the repository root (``make study-constraints``):

    # targets, the sweep, the reports
    python experiments/constraints/run.py
    # the reports again, from their committed data
    python experiments/constraints/run.py --report-only

1. ``targets.py`` (re)writes the target files (seeded, so the same files every time);
2. ``config.toml`` runs through the experiment runner into ``runs/constraints`` (the results
   schema of ``docs/results-schema.md``; not committed);
3. ``nlpik.reports.write_report`` writes the standard benchmark report into
   ``reports/constraints/benchmark/``, and this script writes ``reports/constraints/README.md``
   with what the study is about: per back end and goal set the solves it refused, the largest and
   median joint-limit, linear-row and hard-goal violations of the solves it ran, success and time
   — and a plot of the violations.

A solve counts as *refused* when the back end does not take the goal set (status ``refused``,
found before the run; older runs: status ``error`` with the refusal message); other errors are
failures.  The data of both reports (``results.parquet``, ``run.json``) is written to
``reports/constraints/`` so that their numbers can be checked against it.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments.problems import problem_keys

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUN_DIR = ROOT / "runs" / "constraints"
REPORT_DIR = ROOT / "reports" / "constraints"
sys.path.insert(0, str(HERE))

#: A back end's refusal of constraints it does not take (SolverError raised in prepare).
REFUSAL = re.compile(r"^solver '[^']+'( \([A-Z_]+\))? (handles|takes|needs)")
#: Goal sets by what constrains them, in report order.
KIND = {
    "hum-near-limits": "limits",
    "hum-beyond": "limits (beyond reach)",
    "spine-linear": "limits + linear",
    "feet-hard": "limits + hard",
    "chain-near-limits": "limits",
    "chain-beyond": "limits (beyond reach)",
    "chain-linear": "limits + linear",
    "mid-hard": "limits + hard",
}
VIOLATIONS = {
    "viol_bounds": "joint limits [rad]",
    "viol_linear": "linear rows [rad]",
    "viol_hard": "hard goals [m]",
}
FLOOR = 1e-18  # violations below this (exact zeros) are drawn on the floor of the log axis
ORDER = list(KIND)  # goal sets in config order


def load(run_dir: Path) -> tuple[pd.DataFrame, dict]:
    df = pd.read_parquet(run_dir / "results.parquet")
    meta = json.loads((run_dir / "run.json").read_text())
    first = df["message"].fillna("").str.split("\n").str[0]
    df["refused"] = (df["status"] == "refused") | (
        (df["status"] == "error") & first.str.match(REFUSAL)
    )
    df["first_message"] = first
    return df, meta


def _e(x) -> str:
    if x is None or (isinstance(x, float) and np.isnan(x)):
        return "–"
    return "0" if x == 0 else f"{x:.1e}"


def _ms(x) -> str:
    return "–" if np.isnan(x) else f"{1e3 * x:.3g}"


def per_set(df: pd.DataFrame) -> pd.DataFrame:
    """One row per (figure, goal set, solver): counts, violation max/median, time of the solves
    run."""
    keys = problem_keys(df)  # a problem: every case key but the solver (start seeds included)
    best = df[~df.refused].groupby(keys)["objective"].min()
    df = df.join(best.rename("best_objective"), on=keys)
    df["at_best"] = df["objective"] <= df["best_objective"] * (1 + 1e-3) + 1e-12
    rows = []
    df = df.assign(_o=df.goal_set.map(ORDER.index)).sort_values(
        ["_o", "solver_label"], kind="stable"
    )
    for (fig, gs, solver), g in df.groupby(["figure", "goal_set", "solver_label"], sort=False):
        ran = g[~g.refused]
        r = {
            "figure": fig,
            "goal_set": gs,
            "kind": KIND.get(gs, ""),
            "solver": solver,
            "n": len(g),
            "refused": int(g.refused.sum()),
            "ran": len(ran),
            "solved": int(ran.success.sum()),
            "errors": int((ran.status == "error").sum()),
            "at_best": int(ran.at_best.sum()),
            "median_time": float(ran.solve_time.median()) if len(ran) else np.nan,
            "refusal": g[g.refused].first_message.iloc[0] if g.refused.any() else "",
        }
        for c in VIOLATIONS:
            v = ran[c].dropna()
            r[f"{c}_max"] = float(v.max()) if len(v) else np.nan
            r[f"{c}_median"] = float(v.median()) if len(v) else np.nan
        rows.append(r)
    return pd.DataFrame(rows)


def per_solver(df: pd.DataFrame) -> pd.DataFrame:
    """One row per solver over everything it ran: violations of each kind where that kind exists."""
    rows = []
    for solver, g in df.groupby("solver_label", sort=False):
        ran = g[~g.refused]
        lin = ran[ran.goal_set.map(KIND).str.contains("linear")]
        hard = ran[ran.goal_set.map(KIND).str.contains("hard")]
        reachable = ran[~ran.goal_set.map(KIND).str.contains("beyond")]
        refused_sets = sorted(set(g[g.refused].goal_set))
        rows.append(
            {
                "solver": solver,
                "n": len(g),
                "refused": int(g.refused.sum()),
                "refused_sets": refused_sets,
                "ran": len(ran),
                "reachable_ran": len(reachable),
                "solved": int(reachable.success.sum()),
                "errors": int((ran.status == "error").sum()),
                "bounds_max": ran.viol_bounds.max(),
                "bounds_median": ran.viol_bounds.median(),
                "bounds_above": int((ran.viol_bounds > 1e-6).sum()),
                "linear_max": lin.viol_linear.max() if len(lin) else np.nan,
                "linear_median": lin.viol_linear.median() if len(lin) else np.nan,
                "hard_max": hard.viol_hard.max() if len(hard) else np.nan,
                "hard_median": hard.viol_hard.median() if len(hard) else np.nan,
                "median_time": ran.solve_time.median() if len(ran) else np.nan,
            }
        )
    return pd.DataFrame(rows)


def success_matrix_md(ps: pd.DataFrame) -> str:
    sets = sorted(
        dict.fromkeys(zip(ps.figure, ps.goal_set, strict=True)), key=lambda fs: ORDER.index(fs[1])
    )
    solvers = list(dict.fromkeys(ps.solver))
    head = (
        "| back end | " + " | ".join(f"{f} {gs}<br>({KIND.get(gs, '')})" for f, gs in sets) + " |"
    )
    lines = [head, "|---|" + "---:|" * len(sets)]
    idx = ps.set_index(["figure", "goal_set", "solver"])
    for s in solvers:
        cells = []
        for f, gs in sets:
            r = idx.loc[(f, gs, s)]
            if r.refused == r.n:
                cells.append("refused")
            elif "beyond" in r.kind:
                cells.append(
                    f"({r.at_best}/{r.ran} best)" + (f", {r.errors} err" if r.errors else "")
                )
            else:
                cells.append(
                    f"{r.solved}/{r.ran}"
                    + (f", {r.errors} err" if r.errors else "")
                    + (f" ({r.refused} refused)" if r.refused else "")
                )
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def per_solver_md(pv: pd.DataFrame) -> str:
    lines = [
        (
            "| back end | refused | solved (reachable sets) | errors | max viol_bounds | median "
            "viol_bounds | solves with viol_bounds > 1e-6 | max viol_linear | median viol_linear "
            "| max viol_hard | median viol_hard | median time [ms] |"
        ),
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in pv.itertuples():
        ref = f"{r.refused}/{r.n}" + (f" ({', '.join(r.refused_sets)})" if r.refused else "")
        lines.append(
            f"| {r.solver} | {ref} | {r.solved}/{r.reachable_ran} | {r.errors} | "
            f"{_e(r.bounds_max)} | {_e(r.bounds_median)} | {r.bounds_above} | {_e(r.linear_max)} | "
            f"{_e(r.linear_median)} | {_e(r.hard_max)} | {_e(r.hard_median)} | "
            f"{_ms(r.median_time)} |"
        )
    return "\n".join(lines)


def per_set_md(ps: pd.DataFrame) -> str:
    lines = [
        (
            "| figure | goal set | back end | solved | refused | errors | viol_bounds max / "
            "median | viol_linear max / median | viol_hard max / median | median time [ms] |"
        ),
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in ps.itertuples():
        if r.refused == r.n:
            lines.append(
                f"| {r.figure} | {r.goal_set} | {r.solver} | – | {r.refused}/{r.n} | – | – | – | – "
                "| – |"
            )
            continue
        solved = f"({r.at_best} at best f)" if "beyond" in r.kind else f"{r.solved}/{r.ran}"
        lines.append(
            f"| {r.figure} | {r.goal_set} | {r.solver} | {solved} | {r.refused}/{r.n} | {r.errors} "
            f"| {_e(r.viol_bounds_max)} / {_e(r.viol_bounds_median)} | {_e(r.viol_linear_max)} / "
            f"{_e(r.viol_linear_median)} | {_e(r.viol_hard_max)} / {_e(r.viol_hard_median)} | "
            f"{_ms(r.median_time)} |"
        )
    return "\n".join(lines)


def refusals_md(df: pd.DataFrame) -> str:
    """One row per back end and kind of constraint refused, with one of its messages."""
    ref = df[df.refused].copy()
    ref["what"] = ref.goal_set.map(KIND).str.replace("limits + ", "")
    g = ref.groupby(["solver_label", "what"], sort=False).agg(
        count=("first_message", "size"),
        sets=("goal_set", lambda s: ", ".join(dict.fromkeys(s))),
        message=("first_message", "first"),
    )
    lines = [
        "| back end | refused | goal sets | solves | one of its messages (first line, as stored) |",
        "|---|---|---|---:|---|",
    ]
    for (s, what), r in g.iterrows():
        msg = r.message if len(r.message) <= 300 else r.message[:297] + "..."
        lines.append(f"| {s} | {what} | {r.sets} | {r['count']} | {msg.replace('|', '/')} |")
    return "\n".join(lines)


def other_errors_md(df: pd.DataFrame) -> str:
    err = df[(df.status == "error") & ~df.refused].copy()
    if not len(err):
        return "None."

    def shown(m: str) -> str:
        lines = [ln.strip() for ln in m.split("\n") if ln.strip()]
        if m.split("\n")[0].strip():
            return lines[0]
        return (
            f"(no message; the stored traceback ends in `{lines[-1]}`)" if lines else "(no message)"
        )

    err["shown"] = err.message.fillna("").map(shown)
    g = err.groupby(["solver_label", "goal_set", "raw_status"], sort=False).agg(
        count=("shown", "size"), message=("shown", "first")
    )
    lines = [
        "| back end | goal set | raw status | solves | message (first non-empty line) |",
        "|---|---|---|---:|---|",
    ]
    for (s, gs, raw), r in g.iterrows():
        msg = r.message if len(r.message) <= 200 else r.message[:197] + "..."
        lines.append(f"| {s} | {gs} | {raw} | {r['count']} | {msg.replace('|', '/')} |")
    return "\n".join(lines)


def plot_violations(df: pd.DataFrame, out: Path, dpi: int = 90) -> str:
    """Strip plot: each solve's violation of each kind (where that kind exists), per back end;
    refused marked."""
    from matplotlib.figure import Figure

    solvers = list(dict.fromkeys(df.solver_label))
    kinds = [("viol_bounds", None), ("viol_linear", "linear"), ("viol_hard", "hard")]
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    rng = np.random.default_rng(0)
    figures = list(dict.fromkeys(df.figure))
    markers = {f: m for f, m in zip(figures, "o^sD", strict=False)}  # four markers to spare
    for ax, (col, need) in zip(axes, kinds, strict=True):
        sub = df if need is None else df[df.goal_set.map(KIND).str.contains(need)]
        for i, s in enumerate(solvers):
            g = sub[sub.solver_label == s]
            ran = g[~g.refused]
            if len(g) and not len(ran):
                ax.text(
                    i,
                    1e-9,
                    "refused",
                    ha="center",
                    va="center",
                    rotation=90,
                    fontsize=8,
                    color="0.45",
                )
                continue
            if g.refused.any():
                ax.text(
                    i,
                    0.3,
                    f"{int(g.refused.sum())} refused",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="0.45",
                )
            for f in figures:
                r = ran[ran.figure == f]
                y = np.maximum(r[col].to_numpy(float), FLOOR)
                x = i + rng.uniform(-0.28, 0.28, len(y))
                ok = r.success.to_numpy(bool)
                ax.scatter(
                    x[ok],
                    y[ok],
                    s=12,
                    marker=markers[f],
                    color="tab:green",
                    alpha=0.6,
                    linewidths=0,
                )
                ax.scatter(
                    x[~ok],
                    y[~ok],
                    s=12,
                    marker=markers[f],
                    color="tab:red",
                    alpha=0.6,
                    linewidths=0,
                )
        ax.set_yscale("log")
        ax.set_ylim(FLOOR / 3, 10)
        ax.axhline(1e-6, color="0.3", lw=0.8, ls="--")
        ax.set_ylabel(VIOLATIONS[col])
        where = "every goal set" if need is None else f"goal sets with {need} constraints"
        ax.set_title(f"{col}: {where}", fontsize=10, loc="left")
        ax.grid(True, axis="y", alpha=0.3)
    axes[-1].set_xticks(range(len(solvers)), solvers, rotation=30, ha="right")
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], ls="", marker="o", color="tab:green", label="solved"),
        Line2D([], [], ls="", marker="o", color="tab:red", label="not solved"),
    ]
    handles += [Line2D([], [], ls="", marker=markers[f], color="0.4", label=f) for f in figures]
    axes[0].legend(handles=handles, loc="center right", fontsize=8, ncol=2)
    fig.suptitle(
        "Largest violation per solve (0 drawn at 1e-18; dashed: the 1e-6 success threshold)",
        fontsize=11,
    )
    fig.savefig(out / "violations.png", dpi=dpi)
    return "violations.png"


def write_readme(df: pd.DataFrame, meta: dict, out: Path) -> None:
    ps, pv = per_set(df), per_solver(df)
    img = plot_violations(df, out)
    m, v = meta["machine"], meta["versions"]
    text = [
        "# Joint limits, linear constraints and hard goals: measured violations per back end",
        "",
        (
            f"Produced by `{meta.get('command') or 'python experiments/constraints/run.py'}` at "
            f"commit `{(meta.get('git_commit') or '')[:12]}`"
            f"{' with uncommitted changes' if meta.get('git_dirty') else ''} "
            "(`make study-constraints`). The data it was made from is beside this report: "
            "`results.parquet` (one row per solve, docs/results-schema.md) and `run.json` "
            "(config, settings, seeds, versions, machine); `--report-only` redraws the report "
            "from them."
        ),
        "",
        (
            f"Run of {meta['finished']}; {m['cpu']}, {m['nproc']} cores shared with other sessions "
            f"(load average {m.get('loadavg')} at the start); python {v.get('python')}, casadi "
            f"{v.get('casadi')}, nlopt {v.get('nlopt')}; {meta['n_cases']} solves, serial, wall "
            f"time {meta['wall_time']:.0f} s. The standard report of the same run: "
            "[benchmark/README.md](benchmark/README.md)."
        ),
        "",
        (
            "Violations are recomputed from the returned joints (`viol_bounds`: largest excess "
            "over a joint limit; `viol_linear`: over a linear row's bounds; `viol_hard`: over a "
            "hard goal's band), as stored in `results.parquet`. Success needs every goal within "
            "tolerance and every violation ≤ 1e-6. Beyond-reach sets have no exact solution: "
            "there the cell counts the solves whose objective is within 0.1 % of the best any "
            "back end found for that target and start."
        ),
        "",
        "## Success per goal set",
        "",
        (
            "Solved / solves run (6 targets × 2 starts = 12 per cell); *refused*: the back end "
            "raised its 'does not handle these constraints' error for every solve of the set."
        ),
        "",
        success_matrix_md(ps),
        "",
        "## Violations per back end (all solves it ran)",
        "",
        (
            "viol_linear over the goal sets with linear rows, viol_hard over those with hard "
            "goals; 'solved' counts the reachable sets only."
        ),
        "",
        per_solver_md(pv),
        "",
        f"![violations]({img})",
        "",
        "Each dot is one solve (green solved, red not); circles humanoid, triangles chain-30.",
        "",
        "## Refusals",
        "",
        refusals_md(df),
        "",
        "## Other errors",
        "",
        other_errors_md(df),
        "",
        "## Per goal set and back end",
        "",
        per_set_md(ps),
        "",
    ]
    (out / "README.md").write_text("\n".join(text) + "\n")
    stale = out / "summary.json"  # an earlier layout; its numbers are in results.parquet
    if stale.exists():
        stale.unlink()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="joint limits and linear constraints study")
    ap.add_argument(
        "--report-only", action="store_true", help="only rewrite the reports of runs/constraints"
    )
    args = ap.parse_args(argv)
    from nlpik.experiments import load_config, run_experiment
    from nlpik.reports import load_run, write_report
    from nlpik.reports.provenance import history_subset, write_data

    if not args.report_only:
        import targets

        targets.main()
        config = load_config(HERE / "config.toml")
        t0 = time.perf_counter()
        run_experiment(config, RUN_DIR, progress=sys.stderr.isatty())
        print(f"ran {RUN_DIR} in {time.perf_counter() - t0:.0f} s")
        run = load_run(RUN_DIR)  # the data both reports are made from, committed beside them
        write_data(REPORT_DIR, run.results, history_subset(run.history)[0], run.meta)
    REPORT_DIR.mkdir(parents=True, exist_ok=True)
    write_report(
        REPORT_DIR,
        REPORT_DIR / "benchmark",
        formats=("md",),
        dpi=72,
        svg=False,  # small to commit
        data=REPORT_DIR,
    )
    df, meta = load(REPORT_DIR)
    write_readme(df, meta, REPORT_DIR)
    print(f"wrote {REPORT_DIR / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
