"""A robot-arm protocol like TRAC-IK's: the Panda, random reachable 6D poses, tolerance 1e-5,
5 ms per pose — random restarts against single-shot back ends, with a 50 ms reference.

Run from the repository root (``make study-arm_protocol``):

    # config.toml (200 poses x 14 solvers), reports
    python experiments/arm_protocol/run.py
    # the reports again, from their committed data
    python experiments/arm_protocol/run.py --report-only

1. ``config.toml`` runs through the experiment runner into ``runs/arm_protocol`` (serial, no
   history; not committed), with the CPU time this process got during the run (its share of
   one core says how much the other sessions on the machine took);
2. a few timings of the pieces a solve is made of, measured in the same session on the same
   problem: the buffered CasADi calls (residual + Jacobian, f + gradient), one numpy damped
   least-squares step, one IPOPT call that stops at once, and the per-iteration time of each
   back end from the run itself (solve time over iterations of the single-shot solves);
3. ``nlpik.reports.write_report`` writes the standard report into
   ``reports/arm_protocol/benchmark/``, and this script writes ``reports/arm_protocol/README.md``:
   success rate (Wilson 95 % interval), time median / p90 / mean over all poses (failures at their
   measured time), the attempts the restarts made, where the time goes, and a plot of the fraction
   of poses solved within a time t.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUN_DIR = ROOT / "runs" / "arm_protocol"
REPORT_DIR = ROOT / "reports" / "arm_protocol"
BUDGET = 0.005


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _per_call(fn, n: int = 2000) -> float:
    """Median over 5 rounds of the mean time [s] of one call of fn()."""
    fn()
    rounds = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        rounds.append((time.perf_counter() - t) / n)
    return float(np.median(rounds))


def micro_timings() -> dict:
    """Costs of the pieces of a solve on the Panda's TCP pose problem [s]."""
    from nlpik.figure import builtin_figure
    from nlpik.goals import random_reachable_goals
    from nlpik.problem import build_problem
    from nlpik.solvers import solve
    from nlpik.solvers.dls import damped_step

    fig = builtin_figure("panda")
    goals, _ = random_reachable_goals(fig, ["pose:panda_hand_tcp"], 6000)
    pr = build_problem(fig, goals, tolerances={"position": 1e-5, "orientation": 1e-5})
    x, p = fig.rest.copy(), pr.p0
    res, grad = pr.fast("residual_fn"), pr.fast("grad_fn")
    r, J = (a.copy() for a in res(x, p))
    r = r.ravel()
    out = {
        "residual_jacobian_buffered": _per_call(lambda: res(x, p)),
        "f_grad_buffered": _per_call(lambda: grad(x, p)),
        "residual_jacobian_dm": _per_call(lambda: pr.residual_fn(x, p), 300),
        "damped_step_numpy": _per_call(lambda: damped_step(J, r, 0.1)),
        "clip_numpy": _per_call(lambda: np.clip(x, pr.lbx, pr.ubx)),
        "assess": _per_call(lambda: pr.assess(x, p), 500),
    }
    solve(pr, "fastpath", {"history": False})  # the compiled artefact: built or loaded here
    out["fastpath_attempt"] = float(
        np.median(
            [
                solve(
                    pr, "fastpath", {"history": False, "restarts": False, "attempt_iter": 10}
                ).solve_time
                for _ in range(200)
            ]
        )
    )
    st = {"max_iter": 0, "history": False}
    solve(pr, "ipopt", st)
    out["ipopt_zero_iterations"] = float(
        np.median([solve(pr, "ipopt", st).solve_time for _ in range(50)])
    )
    return out


def load(run_dir: Path) -> tuple[pd.DataFrame, dict]:
    df = pd.read_parquet(run_dir / "results.parquet")
    meta = json.loads((run_dir / "run.json").read_text())
    att = df["message"].fillna("").str.extract(r"(\d+) attempts")[0]
    df["attempts"] = pd.to_numeric(att, errors="coerce")
    return df, meta


def group_of(label: str) -> str:
    if "-50ms" in label:
        return "restarts, 50 ms (reference)"
    return "restarts, 5 ms" if label.startswith("restarts") else "single shot from rest, 5 ms"


def summary(df: pd.DataFrame) -> pd.DataFrame:
    from nlpik.reports.stats import wilson_interval

    rows = []
    for label, g in df.groupby("solver_label", sort=False):
        ok = g.success.to_numpy(bool)
        t = g.solve_time.to_numpy(float)
        lo, hi = wilson_interval(int(ok.sum()), len(g))
        single = not label.startswith("restarts")
        its = g.iterations.to_numpy(float)
        rows.append(
            {
                "solver": label,
                "group": group_of(label),
                "n": len(g),
                "solved": int(ok.sum()),
                "ci_low": lo,
                "ci_high": hi,
                "t_median": float(np.median(t)),
                "t_p90": float(np.quantile(t, 0.9)),
                "t_mean": float(t.mean()),
                "t_max": float(t.max()),
                "t_median_solved": float(np.median(t[ok])) if ok.any() else np.nan,
                # over the budget by more than 10 %: deadlines are checked between iterations, so a
                # small overshoot (one iteration) is expected; more means a slow iteration or a
                # preempted process
                "over_budget": int(
                    (t > 1.1 * float(json.loads(g.settings.iloc[0])["time_limit"])).sum()
                ),
                "attempts_median": float(g.attempts.median()) if not single else np.nan,
                "attempts_max": float(g.attempts.max()) if not single else np.nan,
                "iterations_median": float(np.median(its)),
                "us_per_iteration": float(np.median(t[its > 0] / its[its > 0]) * 1e6)
                if (its > 0).any()
                else np.nan,
                "statuses": g.status.value_counts().to_dict(),
            }
        )
    return pd.DataFrame(rows)


def _ms(x) -> str:
    return "–" if x is None or np.isnan(x) else f"{1e3 * x:.3g}"


def table_md(s: pd.DataFrame) -> str:
    lines = [
        (
            "| back end | group | solved | 95 % CI [%] | median [ms] | p90 [ms] | mean [ms] | max "
            "[ms] | median of the solved [ms] | over budget | restarts: median / max attempts | "
            "median iterations | µs per iteration |"
        ),
        "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in s.itertuples():
        att = (
            "–"
            if np.isnan(r.attempts_median)
            else f"{r.attempts_median:.0f} / {r.attempts_max:.0f}"
        )
        lines.append(
            f"| {r.solver} | {r.group} | {r.solved}/{r.n} | [{100 * r.ci_low:.1f}, "
            f"{100 * r.ci_high:.1f}] | {_ms(r.t_median)} | {_ms(r.t_p90)} | {_ms(r.t_mean)} | "
            f"{_ms(r.t_max)} | {_ms(r.t_median_solved)} | {r.over_budget} | {att} | "
            f"{r.iterations_median:.0f} | {r.us_per_iteration:.0f} |"
        )
    return "\n".join(lines)


def micro_md(m: dict) -> str:
    names = {
        "residual_jacobian_buffered": "residual r (9) and Jacobian J (9×7), buffered CasADi call",
        "f_grad_buffered": "f and ∇f, buffered CasADi call",
        "residual_jacobian_dm": "residual and Jacobian through a DM call (the slow path)",
        "damped_step_numpy": "one damped least-squares step in numpy (JJᵀ + λ²I solve)",
        "clip_numpy": "np.clip of q into the limits",
        "assess": "judging a point (FK, errors, violations: Problem.assess)",
        "ipopt_zero_iterations": (
            "one IPOPT call with max_iter = 0 (set-up of a solve, through solve())"
        ),
        "fastpath_attempt": (
            "one fastpath attempt from rest, at most 10 compiled iterations (back end time)"
        ),
    }
    lines = ["| piece | time [µs] |", "|---|---:|"]
    lines += [f"| {names[k]} | {1e6 * v:.1f} |" for k, v in m.items()]
    return "\n".join(lines)


def plot_cdf(df: pd.DataFrame, out: Path, dpi: int = 90) -> str:
    """Fraction of poses solved within t, per back end (log t), with the 5 ms budget marked."""
    from matplotlib.figure import Figure

    from nlpik.reports.plots.base import solver_colors

    labels = list(dict.fromkeys(df.solver_label))
    # one colour per (inner) back end in every panel; dashed: the 30-iteration restart variants
    inner = {lab: re.sub(r"^restarts-|-50ms$|-it30$", "", lab) for lab in labels}
    colors = solver_colors(sorted(set(inner.values())))
    fig = Figure(figsize=(11, 4.6), layout="constrained")
    axes = fig.subplots(1, 3, sharey=True)
    for ax, grp in zip(axes, GROUPS, strict=True):
        for lab in labels:
            if group_of(lab) != grp:
                continue
            g = df[df.solver_label == lab]
            t = np.sort(g.solve_time[g.success].to_numpy(float))
            y = np.arange(1, len(t) + 1) / len(g)
            ax.step(
                np.r_[1e-5, t * 1e3],
                np.r_[0, y],
                where="post",
                color=colors[inner[lab]],
                ls="--" if lab.endswith("-it30") else "-",
                label=lab.replace("-50ms", ""),
            )
        ax.axvline(BUDGET * 1e3, color="0.3", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlim(0.05, 200)
        ax.set_title(grp, fontsize=10)
        ax.set_xlabel("time t [ms]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("fraction of the 200 poses solved within t")
    axes[0].set_ylim(0, 1.02)
    fig.suptitle(
        "Panda TCP 6D poses, tolerance 1e-5 m / 1e-5 rad: solved within t (dashed: 5 ms)",
        fontsize=11,
    )
    fig.savefig(out / "solved_within_t.png", dpi=dpi)
    return "solved_within_t.png"


GROUPS = ["restarts, 5 ms", "single shot from rest, 5 ms", "restarts, 50 ms (reference)"]


def ordered(s: pd.DataFrame, meta: dict) -> pd.DataFrame:
    """Rows by group, then in the config's order."""
    labels = [x["label"] for x in meta.get("config_resolved", {}).get("solvers", [])]
    key = s.solver.map(lambda v: labels.index(v) if v in labels else len(labels))
    return (
        s.assign(_g=s.group.map(GROUPS.index), _k=key)
        .sort_values(["_g", "_k"])
        .drop(columns=["_g", "_k"])
    )


STUDY_README = HERE / "README.md"
HEADLINE = (
    "<!-- headline: written by run.py from reports/arm_protocol/results.parquet -->",
    "<!-- /headline -->",
)
#: (column, label pattern) of the study README's table; {} is the inner (or single) back end.
HEADLINE_COLUMNS = (
    ("5 ms, restarts", "restarts-{}"),
    ("5 ms, single shot from rest", "{}"),
    ("50 ms, restarts", "restarts-{}-50ms"),
)
HEADLINE_BACKENDS = (
    "auto",
    "fastpath",
    "nlopt-lbfgs",
    "sqp-gauss-newton",
    "ipopt",
    "zhao-badler",
    "dls",
)


def headline_md(s: pd.DataFrame) -> str:
    """The study README's table: solved / median / p90 / mean per back end and protocol; the most
    solved of each column in bold."""
    by = s.set_index("solver")
    best = {
        c: max(
            (by.loc[p.format(b), "solved"] for b in HEADLINE_BACKENDS if p.format(b) in by.index),
            default=0,
        )
        for c, p in HEADLINE_COLUMNS
    }
    lines = [
        "| back end | " + " | ".join(c for c, _ in HEADLINE_COLUMNS) + " |",
        "|---|---|---|---|",
    ]
    for b in HEADLINE_BACKENDS:
        cells = []
        for c, p in HEADLINE_COLUMNS:
            if p.format(b) not in by.index:
                cells.append("–")
                continue
            r = by.loc[p.format(b)]
            solved = f"{r.solved}/{r.n}"
            solved = f"**{solved}**" if r.solved == best[c] else solved
            cells.append(f"{solved}, {_ms(r.t_median)} / {_ms(r.t_p90)} / {_ms(r.t_mean)}")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def update_study_readme(s: pd.DataFrame, meta: dict) -> None:
    """Rewrite the generated headline table of experiments/arm_protocol/README.md."""
    text = STUDY_README.read_text()
    start, end = text.index(HEADLINE[0]), text.index(HEADLINE[1])
    body = (
        f"\nRun of {meta['finished'][:10]}; solved, then time median / p90 / mean in ms (the data: "
        f"`reports/arm_protocol/results.parquet`):\n\n" + headline_md(s) + "\n"
    )
    STUDY_README.write_text(text[: start + len(HEADLINE[0])] + body + text[end:])


def write_readme(df: pd.DataFrame, meta: dict, micro: dict, session: dict, out: Path) -> None:
    s = ordered(summary(df), meta)
    img = plot_cdf(df, out)
    m, v = meta["machine"], meta["versions"]
    text = [
        "# Arm protocol (TRAC-IK style): Panda 6D poses, tolerance 1e-5, 5 ms per pose",
        "",
        (
            f"Produced by `{meta.get('command') or 'python experiments/arm_protocol/run.py'}` at "
            f"commit `{(meta.get('git_commit') or '')[:12]}`"
            f"{' with uncommitted changes' if meta.get('git_dirty') else ''} "
            "(`make study-arm_protocol`; config `experiments/arm_protocol/config.toml`). The data "
            "it was made from is beside this report: `results.parquet` (one row per solve, "
            "docs/results-schema.md), `run.json` (config, settings, seeds, versions, machine) and "
            "`session.json` (this session's CPU share and the timings of the pieces below); "
            "`--report-only` redraws the report from them."
        ),
        "",
        (
            f"Run of {meta['finished']}; {m['cpu']}, {m['nproc']} cores shared with other sessions "
            f"(load average {m.get('loadavg')} at the start, {session.get('load_after')} at the "
            f"end; this process got {100 * session.get('cpu_share', float('nan')):.0f} % of one "
            f"core over the run); python {v.get('python')}, casadi {v.get('casadi')}, nlopt "
            f"{v.get('nlopt')}; {meta['n_cases']} solves, serial, wall time "
            f"{meta['wall_time']:.0f} s. The standard report of the same run: "
            "[benchmark/README.md](benchmark/README.md)."
        ),
        "",
        (
            "Protocol: 200 poses of `panda_hand_tcp` (9D pose goal: position and two axes), each "
            "the FK of a seeded random joint vector within the limits (seeds 6000–6199), so every "
            "pose is reachable. Success: position error ≤ 1e-5 m and orientation error ≤ 1e-5 "
            "rad, recomputed from the returned joints. Every solve starts from the Panda's rest "
            "pose; `restarts` then draws seeded random joint vectors (seed 0) until an attempt "
            "succeeds or the budget is spent. Times are the back end's wall-clock time for the "
            "pose (restarts: all attempts and their success checks), setup excluded (each back "
            "end is prepared once), failures included at their measured time. The inner back ends "
            "get tol = 1e-14 on f = |r|² so that they aim below the 1e-5 tolerance (IPOPT keeps "
            "its default tol)."
        ),
        "",
        "## Results",
        "",
        table_md(s),
        "",
        (
            "'over budget': solves that took more than 1.1 × their budget (a back end checks its "
            "deadline between iterations, so one iteration's overshoot is expected; IPOPT also "
            "spends ~0.7 ms per call before its first iteration; a preempted process can lose "
            "several ms at once on a loaded machine)."
        ),
        "",
        f"![solved within t]({img})",
        "",
        "## Where the time goes",
        "",
        "Measured in the same session on the same problem (median of 5 rounds):",
        "",
        micro_md(micro),
        "",
    ]
    (out / "README.md").write_text("\n".join(text) + "\n")
    # an earlier layout; its numbers are in results.parquet and session.json
    stale = out / "summary.json"
    if stale.exists():
        stale.unlink()
    update_study_readme(s, meta)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="TRAC-IK style arm protocol on the Panda")
    ap.add_argument(
        "--report-only", action="store_true", help="only rewrite the reports of runs/arm_protocol"
    )
    args = ap.parse_args(argv)
    from nlpik.experiments import load_config, run_experiment
    from nlpik.reports import load_run, write_report
    from nlpik.reports.provenance import write_data

    session_path = REPORT_DIR / "session.json"
    if not args.report_only:
        config = load_config(HERE / "config.toml")
        c0, t0 = _cpu(), time.perf_counter()
        out = run_experiment(config, RUN_DIR, progress=sys.stderr.isatty())
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        print(f"ran {RUN_DIR} in {wall:.0f} s ({100 * cpu / wall:.0f} % of one core)")
        micro = micro_timings()
        session = {
            "wall_s": wall,
            "cpu_s": cpu,
            "cpu_share": cpu / wall,
            "load_after": [round(x, 2) for x in os.getloadavg()],
            "micro_timings_s": micro,
            "n_done": out.n_done,
        }
        run = load_run(RUN_DIR)  # the data the reports are made from, committed beside them
        write_data(REPORT_DIR, run.results, None, run.meta)
        session_path.write_text(json.dumps(session, indent=1) + "\n")
    session = json.loads(session_path.read_text())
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
    write_readme(df, meta, session["micro_timings_s"], session, REPORT_DIR)
    print(table_md(ordered(summary(df), meta)))
    print(f"wrote {REPORT_DIR / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
