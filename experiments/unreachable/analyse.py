"""Unreachable and conflicting goals: how close each back end gets to the best achievable objective.

Run from the repository root after the run (``experiments/unreachable/run.py`` calls it):

    python experiments/unreachable/analyse.py [--run runs/unreachable] [--out reports/unreachable]

Reads ``RUN/results.parquet`` with pandas and writes, into OUT:

- ``objective-vs-best.png``: per back end (rows) and problem set (figure × goal set, columns) the
  median over targets and starts of the final objective relative to the best final objective any
  back end reached on the same target, f / f_best − 1 (left, log colour scale), and the median
  solve time (right);
- ``analysis.md``: the same as tables, with the share of solves within 1 % of the best, the
  median time and iterations, the statuses, and per problem set the best objective against an
  independent lower bound computed from the goals alone.

The lower bound: a "beyond" position goal on site s with target t is at least
w (|t − b_s| − r_s)² away, where b_s is the first moving joint of the chain to s and r_s the
chain's reach from there (``nlpik.goals.reach``: every pose keeps s within r_s of
b_s); a "conflict" pair of position goals (a, w_a), (b, w_b) on one site costs at least
w_a w_b / (w_a + w_b) |a − b|² (the minimum over every point x of w_a|x − a|² + w_b|x − b|²).
The bound sums over goals; it is exact for a chain whose straight (beyond) or midpoint (conflict)
pose is within its limits, and loose for the humanoid, whose goals share the spine.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
#: f / f_best − 1 below this counts as "at the best" (drawn at it on the log scale)
FLOOR = 1e-9


def lower_bounds(run_dir: Path) -> pd.DataFrame:
    """(figure, goal_set, target) -> lower bound on the objective, from the run's config."""
    from nlpik.experiments.cases import expand
    from nlpik.experiments.config import load_config
    from nlpik.experiments.worker import target_goals
    from nlpik.figure.io import load_figure
    from nlpik.goals import reach

    meta = json.loads((run_dir / "run.json").read_text())
    config = load_config(meta["config_path"], meta.get("overrides", ()), text=meta["config_given"])
    rows, seen = [], set()
    for case in expand(config):
        key = (case.problem.figure.label, case.problem.goal_set.name, case.target)
        if key in seen:
            continue
        seen.add(key)
        spec = case.problem
        figure = load_figure(spec.figure.source, **spec.figure.params)
        soft, hard = target_goals(spec, figure, case.target)
        if hard or any(g.kind != "position" for g in soft):
            raise SystemExit(f"{key}: the lower bound is for soft position goals only")
        if spec.goal_set.generator == "beyond":
            lb = 0.0
            for g in soft:
                base, r = reach(figure, g.site)
                lb += (
                    g.weight * max(0.0, float(np.linalg.norm(np.asarray(g.target) - base)) - r) ** 2
                )
        elif spec.goal_set.generator == "conflict":
            lb = sum(
                a.weight
                * b.weight
                / (a.weight + b.weight)
                * float(np.sum((np.subtract(a.target, b.target)) ** 2))
                for a, b in zip(soft[0::2], soft[1::2], strict=True)
            )
        else:
            raise SystemExit(
                f"{key}: generator {spec.goal_set.generator!r} is neither 'beyond' nor 'conflict'"
            )
        rows.append({"figure": key[0], "goal_set": key[1], "target": key[2], "lower_bound": lb})
    return pd.DataFrame(rows)


def relative(res: pd.DataFrame) -> pd.DataFrame:
    """Each solve with f_best (the least final objective over back ends and starts on its target)
    and rel = f / f_best − 1; solves without a finite objective (errors) get NaN."""
    keys = ["figure", "goal_set", "target"]
    ok = res["objective"].notna() & np.isfinite(res["objective"]) & (res["status"] != "error")
    best = res[ok].groupby(keys)["objective"].min().rename("f_best")
    out = res.join(best, on=keys)
    out["rel"] = np.where(ok, out["objective"] / out["f_best"] - 1.0, np.nan)
    # the largest position error over the goals, against the least any back end reached on the
    # target [m]
    e_best = res[ok].groupby(keys)["err_position"].min().rename("e_best")
    out = out.join(e_best, on=keys)
    out["d_err"] = np.where(ok, out["err_position"] - out["e_best"], np.nan)
    out["problem"] = out["figure"] + " / " + out["goal_set"]
    return out


def plot(rel: pd.DataFrame, path: Path) -> None:
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    from nlpik.reports.plots.base import figure_order

    figs = figure_order(rel)
    problems = sorted(rel["problem"].unique(), key=lambda p: (figs.index(p.split(" / ")[0]), p))
    labels = sorted(rel["solver_label"].unique())
    med = rel.pivot_table(
        index="solver_label", columns="problem", values="rel", aggfunc="median"
    ).reindex(index=labels, columns=problems)
    tim = rel.pivot_table(
        index="solver_label", columns="problem", values="solve_time", aggfunc="median"
    ).reindex(index=labels, columns=problems)
    fig = Figure(
        figsize=(4.0 + 2.2 * len(problems), 1.4 + 0.26 * len(labels)), layout="constrained"
    )
    axes = fig.subplots(1, 2, sharey=True)
    panels = [
        (
            axes[0],
            np.maximum(med.to_numpy(float), FLOOR),
            "f / f_best − 1 (median) [-]",
            "viridis",
            LogNorm(FLOOR, max(10.0, np.nanmax(med.to_numpy(float)))),
            lambda v: "best" if v <= FLOOR else f"{v:.1g}",
        ),
        (
            axes[1],
            tim.to_numpy(float),
            "solve time (median) [s]",
            "magma_r",
            LogNorm(
                max(1e-4, np.nanmin(tim.to_numpy(float))), max(2.0, np.nanmax(tim.to_numpy(float)))
            ),
            lambda v: f"{v:.2g}",
        ),
    ]
    for ax, data, title, cmap, norm, text in panels:
        im = ax.imshow(data, cmap=cmap, norm=norm, aspect="auto")
        for i in range(data.shape[0]):
            for j in range(data.shape[1]):
                if np.isfinite(data[i, j]):
                    shade = norm(data[i, j])
                    dark = shade < 0.5 if cmap == "viridis" else shade > 0.5
                    ax.text(
                        j,
                        i,
                        text(data[i, j]),
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="white" if dark else "black",
                    )
        ax.set_xticks(range(len(problems)), problems, rotation=30, ha="right", fontsize=7)
        ax.set_yticks(range(len(labels)), labels, fontsize=7)
        ax.set_xlabel("figure / goal set")
        fig.colorbar(im, ax=ax, label=title, shrink=0.7)
    axes[0].set_ylabel("solver")
    axes[0].set_title("final objective relative to the best over back ends", fontsize=9)
    axes[1].set_title("time to stop", fontsize=9)
    fig.savefig(path, dpi=110)


def tables(rel: pd.DataFrame, lb: pd.DataFrame, meta: dict) -> str:
    g = rel.groupby("solver_label")
    per = pd.DataFrame(
        {
            "solves": g.size(),
            "median_rel": g["rel"].median(),
            "q3_rel": g["rel"].quantile(0.75),
            "within_1pct": g["rel"].apply(lambda s: float((s <= 0.01).mean())),
            "median_d_err": g["d_err"].median(),
            "q3_d_err": g["d_err"].quantile(0.75),
            "median_time": g["solve_time"].median(),
            "max_time": g["solve_time"].max(),
            "median_iter": g["iterations"].median(),
        }
    )
    status = rel.pivot_table(
        index="solver_label", columns="status", values="case_id", aggfunc="count", fill_value=0
    )
    per = per.join(status).sort_values(["median_rel", "median_time"])
    cols = list(status.columns)
    load = meta.get("machine", {}).get("loadavg")
    out = [
        "# Unreachable and conflicting goals — objective against the best, time to stop",
        "",
        (
            "Written by `experiments/unreachable/analyse.py` from `results.parquet` and "
            f"`run.json` beside it (the data of the report in README.md: {len(rel)} solves, "
            f"produced by `{meta.get('command')}` at commit `{str(meta.get('git_commit'))[:12]}`; "
            f"load average at the start {load} on a {meta.get('machine', {}).get('nproc')}-core "
            "machine shared with other sessions)."
        ),
        "",
        (
            "f_best is the least final objective any back end reached on the same target (over "
            "both starts); rel = f / f_best − 1 (0: the best; 1: twice the best); Δerr_position "
            "is the largest position error over the goals minus the least any back end reached on "
            "the same target. A success is impossible by construction, so every solve ends in a "
            "failure status; `max_iter` and `time_limit` are back ends that did not detect that "
            "they had stopped making progress."
        ),
        "",
        "## Per back end, over all problem sets",
        "",
        "| solver | solves | median rel | 3rd quartile rel | within 1 % of best | median "
        "Δerr_position [mm] | 3rd quartile Δerr_position [mm] | median time [s] | max time [s] | "
        "median iterations | " + " | ".join(cols) + " |",
        "|---|" + "---:|" * (9 + len(cols)),
    ]
    for lab, r in per.iterrows():
        out.append(
            f"| {lab} | {int(r.solves)} | {r.median_rel:.3g} | {r.q3_rel:.3g} | "
            f"{100 * r.within_1pct:.0f} % | {1e3 * r.median_d_err:.3g} | {1e3 * r.q3_d_err:.3g} | "
            f"{r.median_time:.3g} | {r.max_time:.3g} | {r.median_iter:.0f} | "
            + " | ".join(str(int(r[c])) for c in cols)
            + " |"
        )
    med = rel.pivot_table(index="solver_label", columns="problem", values="rel", aggfunc="median")
    problems = list(med.columns)
    out += [
        "",
        "## Median rel per problem set",
        "",
        "| solver | " + " | ".join(problems) + " |",
        "|---|" + "---:|" * len(problems),
    ]
    for lab in per.index:
        out.append(f"| {lab} | " + " | ".join(f"{med.loc[lab, p]:.2g}" for p in problems) + " |")
    best = (
        rel.groupby(["figure", "goal_set", "target"])["f_best"]
        .first()
        .reset_index()
        .merge(lb, on=["figure", "goal_set", "target"])
    )
    best["ratio"] = best["f_best"] / best["lower_bound"]
    winners = rel[rel["rel"] <= FLOOR].groupby(["figure", "goal_set"])["solver_label"].nunique()
    out += [
        "",
        "## Best objective against the independent lower bound",
        "",
        (
            "Per figure × goal set over its targets: the best objective reached and the lower "
            "bound from the goals alone (see the script's docstring); a ratio of 1 means the best "
            "back ends found the global optimum."
        ),
        "",
        (
            "| figure | goal set | targets | median lower bound | median f_best | f_best / bound "
            "(min–max) | back ends at the best on some target |"
        ),
        "|---|---|---:|---:|---:|---|---:|",
    ]
    for (f, gs), b in best.groupby(["figure", "goal_set"], sort=False):
        out.append(
            f"| {f} | {gs} | {len(b)} | {b.lower_bound.median():.4g} | {b.f_best.median():.4g} | "
            f"{b.ratio.min():.6g}–{b.ratio.max():.6g} | {winners.get((f, gs), 0)} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--run",
        default=str(ROOT / "reports/unreachable"),
        help="run directory, or a report directory with its data (default: the committed report)",
    )
    ap.add_argument("--out", default=str(ROOT / "reports/unreachable"), help="output directory")
    args = ap.parse_args(argv)
    run, out = Path(args.run), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = pd.read_parquet(run / "results.parquet")
    meta = json.loads((run / "run.json").read_text())
    rel = relative(res)
    plot(rel, out / "objective-vs-best.png")
    (out / "analysis.md").write_text(tables(rel, lower_bounds(run), meta), encoding="utf-8")
    print(f"wrote {out / 'objective-vs-best.png'} and {out / 'analysis.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
