"""reports/peers: the summary table, the targets table and the plot, from results.csv alone."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

#: The issue's targets: (model, protocol, runner, rate ≥, median ≤ [ms]).
TARGETS = [
    ("panda-1e-5", "restarts", "nlpik-auto", 0.999, 0.1, "Panda, restarts within 5 ms, tol 1e-5"),
    ("panda", "one-start", "nlpik-fastpath-1start", 0.90, 0.5, "Panda, one start, no restarts"),
    ("humanoid", "restarts", "nlpik-auto", 0.95, 3.0, "humanoid (50 DoF), five pose goals, 20 ms"),
    ("chain-100", "restarts", "nlpik-auto", 1.0, 0.2, "chain of 100, pose goal (auto)"),
    ("chain-100", "one-start", "nlpik-fastpath-1start", 1.0, 0.2, "chain of 100, one start"),
    ("chain-1000", "restarts", "nlpik-auto", 0.0, 2.0, "chain of 1000, pose goal (auto)"),
]


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Solve rate, median and p90 time (failures included) and median iterations per group (model,
    protocol, library and order: ``block`` or ``interleaved``)."""
    if "order" not in df:  # a run from before the block pass: everything interleaved
        df = df.assign(order="interleaved")
    g = df.groupby(["model", "protocol", "runner", "order"], sort=False)
    out = g.agg(
        n=("success", "size"),
        solved=("success", "sum"),
        median_ms=("time", "median"),
        p90_ms=("time", lambda t: np.percentile(t, 90)),
        iterations=("iterations", "median"),
        attempts=("attempts", "median"),
        setup_s=("setup_time", "first"),
    ).reset_index()
    out["rate"] = out["solved"] / out["n"]
    out["median_ms"] *= 1e3
    out["p90_ms"] *= 1e3
    if "backend_time" in df:
        out["backend_median_ms"] = g["backend_time"].median().values * 1e3
    return out


def plot(df: pd.DataFrame, path: Path) -> None:
    """Fraction of targets solved within a time t, per model (columns) and protocol (rows)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(df["model"]))
    protocols = ["one-start", "restarts"]
    runners = list(dict.fromkeys(df["runner"]))
    colours = {r: plt.cm.tab10(i % 10) for i, r in enumerate(runners)}
    fig, axes = plt.subplots(
        2, len(models), figsize=(3.4 * len(models), 6.4), sharey=True, squeeze=False
    )
    t = np.geomspace(1e-5, 1.0, 400)
    for j, m in enumerate(models):
        for i, pr in enumerate(protocols):
            ax = axes[i, j]
            sub = df[(df.model == m) & (df.protocol == pr)]
            for r in runners:
                s = sub[sub.runner == r]
                if s.empty:
                    continue
                times = np.sort(s.loc[s.success, "time"].to_numpy())
                frac = np.searchsorted(times, t, side="right") / len(s)
                ax.step(
                    t * 1e3,
                    frac,
                    where="post",
                    color=colours[r],
                    lw=2.2 if r.startswith("nlpik") else 1.2,
                    label=r,
                )
            ax.set_xscale("log")
            ax.set_xlim(1e-2, 1e3)
            ax.grid(alpha=0.3)
            ax.set_title(f"{m} · {pr}", fontsize=9)
            if i == 1:
                ax.set_xlabel("time budget t [ms]")
            if j == 0:
                ax.set_ylabel("solved within t")
    handles = [plt.Line2D([], [], color=colours[r], lw=2) for r in runners]
    fig.legend(
        handles, runners, loc="lower center", ncol=min(len(runners), 5), fontsize=8, frameon=False
    )
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: (model, figure, goal frames, seed) of the figures the race names (models.models' specs).
FIGURES = (
    ("panda", "panda", ("panda_hand_tcp",), 20001),
    (
        "humanoid",
        "humanoid",
        ("left_hand", "right_hand", "left_foot", "right_foot", "head_top"),
        20002,
    ),
    ("chain-100", "chain-100", ("tip",), 20003),
    ("chain-1000", "chain-1000", ("tip",), 20004),
)


def render_figures(out: Path) -> list[str]:
    """Each model's figure at rest and at its first target's pose (the FK of the seeded joint
    vector that made the target, so a solved pose), with the pose goals, as PNGs beside the
    report; Markdown lines that show them, or a note where this machine cannot render."""
    from nlpik.figure import builtin_figure
    from nlpik.goals import PoseGoal
    from nlpik.kinematics import kinematics
    from nlpik.viz import render_pair, rendering_problem, save_png

    why = rendering_problem()
    if why:
        return [f"(The figures are not rendered here: {why}.)", ""]
    lines = ["## The figures", ""]
    for model, spec, frames, seed in FIGURES:
        fig = builtin_figure(spec)
        q = fig.random_q(np.random.default_rng(seed))  # as models.Model draws its first target
        goals = [PoseGoal.from_matrix(f, kinematics(fig).pose(q, f)) for f in frames]
        img = render_pair(
            fig,
            fig.rest,
            q,
            goals,
            captions=(f"{model}: rest pose", "target 0's pose"),
        )
        save_png(img, out / f"figure-{model}.png")
        lines += [f"![{model} at rest and at its first target](figure-{model}.png)", ""]
    return lines


def write_report(out: Path) -> None:
    """README.md and solved_within_t.png of ``out`` from its results.csv and machine.json."""
    df = pd.read_csv(out / "results.csv")
    if "order" not in df:
        df = df.assign(order="interleaved")
    info = json.loads((out / "machine.json").read_text())
    s = summary(df)
    s.to_csv(out / "summary.csv", index=False)
    # the headline order: in a block where the run has one, else interleaved
    head = "block" if (df.order == "block").any() else "interleaved"
    plot(df[df.order == head], out / "solved_within_t.png")
    inter = s[s.order == "interleaved"].set_index(["model", "protocol", "runner"])
    s = s[s.order == head]
    lines = [
        "# The race: nlpik against the peer IK libraries",
        "",
        "Produced by `python experiments/peers/run.py` at commit "
        f"`{info['commit'][:12]}`{' (work tree modified)' if info.get('dirty') else ''} "
        f"on {info['date']}; {info['cpu']}, {info['nproc']} cores "
        f"(load average {info['load_before']:.2f} before, {info['load_after']:.2f} after the "
        f"run, {info['run_seconds'] / 60:.0f} minutes of perf_counter time). "
        "Every number below is computed from `results.csv` beside this file (one row per model × "
        "protocol × library × target); `python experiments/peers/report.py` is not needed — "
        "`run.py --report-only` redraws it.",
        "",
        "Versions: "
        + ", ".join(
            f"{k} {info[k]}"
            for k in (
                "casadi",
                "pin",
                "pin-pink",
                "mink",
                "mujoco",
                "ikpy",
                "drake",
                "daqp",
                "numpy",
                "python",
            )
        ),
        "",
        "Protocol (`experiments/peers/models.py`, `experiments/peers/README.md`): per model 200 "
        "random reachable 6D targets (50 for chain-1000) from held-out seeds, the same fixed "
        "start for everyone (the middle of every joint's range), success by **pinocchio's** FK "
        "(MuJoCo's for chain-1000) of the returned joints against every goal frame (position "
        "≤ 1e-4 m and rotation ≤ 1e-3 rad; `panda-1e-5`: 1e-5 m and 1e-5 rad) with every joint "
        "within its limits. Times are wall clock from the call to the library's last answer, "
        "failures included (nlpik's include `solve()`'s own judge on recomputed FK; the back "
        "end's median is nlpik's `result.solve_time`, the back end alone, or drake's SNOPT "
        "`Solve` alone).",
        "",
        "Each library ran every target twice: **interleaved** (every library on target k before "
        "any on target k + 1, so that a change of load hits all alike — and each call finds the "
        "caches full of the other libraries' code) and **in a block** (one library on all the "
        "targets in a row, as an application solving one query after another calls it, and as "
        "TRAC-IK's published figures are timed). The tables and the plot are the block pass"
        + (" (the column *interleaved* gives that pass's median)" if head == "block" else "")
        + "; a library's successes are the same in both passes unless its restarts are random "
        "or bounded by the clock.",
        "",
        "![fraction solved within a time budget](solved_within_t.png)",
        "",
        "## Targets",
        "",
        "| target | measured | met |",
        "|---|---|---|",
    ]
    for model, protocol, runner, rate, med, text in TARGETS:
        row = s[(s.model == model) & (s.protocol == protocol) & (s.runner == runner)]
        if row.empty:
            lines.append(f"| {text}: ≥ {rate:.1%}, median ≤ {med} ms | not run | – |")
            continue
        r = row.iloc[0]
        ok = r.rate >= rate and r.median_ms <= med
        other = ""
        if head == "block" and (model, protocol, runner) in inter.index:
            other = f"; interleaved {inter.loc[(model, protocol, runner), 'median_ms']:.3f} ms"
        lines.append(
            f"| {text}: ≥ {rate:.1%}, median ≤ {med} ms | {int(r.solved)}/{int(r.n)} "
            f"({r.rate:.1%}), median {r.median_ms:.3f} ms (back end {r.backend_median_ms:.3f} ms"
            f"{other}) | {'yes' if ok else '**no**'} |"
        )
    # pairwise per target: from the interleaved pass, where the two calls of a pair are adjacent
    ip = df[
        (df.order == "interleaved")
        & (df.protocol == "one-start")
        & df.runner.isin(["nlpik-ipopt", "casadi-ipopt"])
    ]
    if not ip.empty:
        lines += [
            "",
            "IPOPT through nlpik against IPOPT called directly on the same NLP (one start, same "
            "options, pairwise per target in the interleaved pass, where the two calls of a pair "
            "run one after the other; median of the ratio of wall times):",
            "",
        ]
        for m, g in ip.groupby("model", sort=False):
            a = g[g.runner == "nlpik-ipopt"].set_index("target")["time"]
            b = g[g.runner == "casadi-ipopt"].set_index("target")["time"]
            ratio = (a / b).dropna()
            lines.append(
                f"- {m}: nlpik / direct = {ratio.median():.3f} (median over {ratio.size} targets; "
                f"medians {a.median() * 1e3:.2f} ms and {b.median() * 1e3:.2f} ms)"
            )
    lines += [
        "",
        "## Every library, every model",
        "",
        "| model | protocol | library | solved | median [ms] | p90 [ms] | back end median [ms] "
        "| interleaved: solved, median [ms] | iterations | attempts | setup [s] |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in s.itertuples():
        name = f"**{r.runner}**" if r.runner.startswith("nlpik") else r.runner
        back = "–" if np.isnan(r.backend_median_ms) else f"{r.backend_median_ms:.3f}"
        key = (r.model, r.protocol, r.runner)
        other = "–"
        if head == "block" and key in inter.index:
            o = inter.loc[key]
            other = f"{int(o.solved)}/{int(o.n)}, {o.median_ms:.3f}"
        lines.append(
            f"| {r.model} | {r.protocol} | {name} | {int(r.solved)}/{int(r.n)} ({r.rate:.1%}) | "
            f"{r.median_ms:.3f} | {r.p90_ms:.3f} | {back} | {other} | {r.iterations:.0f} | "
            f"{r.attempts:.0f} | {r.setup_s:.2f} |"
        )
    lines += render_figures(out)
    (out / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    write_report(Path(__file__).resolve().parents[2] / "reports" / "peers")
