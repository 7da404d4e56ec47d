"""Direct manipulation: a goal dragged in small steps, each solve warm-started from the last.

Run from the repository root (``make study-direct_manipulation``):

    # both paths, 100 steps each
    python experiments/direct_manipulation/run.py
    # a quicker look
    python experiments/direct_manipulation/run.py --steps 20
    # the report again, from its committed data
    python experiments/direct_manipulation/run.py --report-only

Two paths, each built once (:func:`~nlpik.problem.build_problem`) and re-targeted per step with
:meth:`~nlpik.problem.Problem.pack`:

* **humanoid circle** — the right hand's 9D pose goal traced around a circle of 0.2 m radius in
  the frontal (y–z) plane in ``STEPS`` steps (12.6 mm each), its orientation held, while the left
  hand (pose), both feet (pose) and the eyes (aim) hold where a base pose puts them.  The base
  pose is IPOPT's solution for the right hand in front of the chest; the circle starts and ends
  at it.
* **chain-30 line** — the tip of a 30-link snake (position goal) moved 0.6 m along a straight line
  in ``STEPS`` steps (6 mm each) from where a seeded mid-range pose puts it.

Each back end solves every step twice: *warm* — from the previous step's solution (step 1 from
the base pose), with IPOPT's ``warm_start=True`` (barrier started at μ = 1e-8); and *cold* — from
the rest pose, IPOPT with its default barrier.  ``ipopt (q0 only)`` is IPOPT warm-started from the
previous solution with the default barrier, to separate the start point from the barrier setting.
A failed warm step is not repaired: the next step starts from whatever it returned, as an
interactive tool would.

Step 0 is the target at the base pose (warm: from the base pose itself; cold: from rest); the
statistics are over steps 1..N.  Per step: success (recomputed FK), iterations, solve time (setup
excluded: each back end is prepared once per problem, before the first step), and the joint jump
max|θ_k − θ_{k−1}| between consecutive solutions (a jump above ``JUMP`` rad is counted as a branch
change).  Writes ``reports/direct_manipulation/``: README.md with the table of medians and one PNG
per path, and the data they are made from — ``results.parquet`` (one row per step, back end and
start) and ``run.json`` (command, commit, versions, machine) — so every number can be checked
against it (``tests/test_committed_reports.py`` does).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from nlpik.experiments import metadata
from nlpik.figure import builtin_figure
from nlpik.goals import AimGoal, PoseGoal, PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem import build_problem
from nlpik.solvers import solve

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
REPORT_DIR = ROOT / "reports" / "direct_manipulation"

STEPS = 100
JUMP = 0.5  # [rad] a larger change of any joint between consecutive solutions counts as a jump
SMALL_JUMP = 0.1  # [rad] also counted: about twice the largest warm-started step on either path
TIME_LIMIT = 1.0  # [s] per solve
MAX_ITER = 500
#: (label, back end, warm settings, cold settings); None: that mode is not run.
SOLVERS = [
    ("ipopt", "ipopt", {"warm_start": True}, {"warm_start": False}),
    ("ipopt (q0 only)", "ipopt", {"warm_start": False}, None),
    ("zhao-badler", "zhao-badler", {}, {}),
    ("dls", "dls", {}, {}),
    ("sqp-gauss-newton", "sqp-gauss-newton", {}, {}),
    ("nlopt-lbfgs", "nlopt-lbfgs", {}, {}),
    ("auto", "auto", {}, {}),
    ("fastpath (one start)", "fastpath", {"restarts": False}, {"restarts": False}),
]


@dataclasses.dataclass
class Path_:
    """One manipulation path: a built problem, the goals of each step, the base pose it starts
    from."""

    name: str
    problem: object
    steps: list[np.ndarray]  # p of steps 0..N (step 0: the target at the base pose)
    targets: np.ndarray  # (N + 1, 3) dragged target of steps 0..N
    q_base: np.ndarray
    moved: str  # description of the dragged goal


def humanoid_circle(n: int) -> Path_:
    fig = builtin_figure("humanoid")
    kin = kinematics(fig)
    rest_P, rest_R = kin.sites(fig.rest)
    s = fig.site_index

    def pose_at(site, P, R):
        return PoseGoal(site, tuple(P[s[site]]), tuple(R[s[site]][:, 0]), tuple(R[s[site]][:, 1]))

    # base pose: right hand in front of the chest, palm orientation free; the rest held at rest
    hold = [
        pose_at("left_hand", rest_P, rest_R),
        pose_at("left_foot", rest_P, rest_R),
        pose_at("right_foot", rest_P, rest_R),
        AimGoal("eyes", (2.0, 0.0, 1.7)),
    ]
    reach = build_problem(fig, [PositionGoal("right_hand", (0.35, -0.25, 1.15))] + hold)
    res = solve(reach, "ipopt", {"max_iter": 500})
    if not res.success:
        raise RuntimeError(f"humanoid base pose not found: {res.status} {res.message}")
    q_base = res.q
    P, R = kin.sites(q_base)
    hand = pose_at("right_hand", P, R)
    goals = [hand] + hold
    problem = build_problem(fig, goals)
    r = 0.2
    centre = np.asarray(hand.target) - r * np.array([0.0, 1.0, 0.0])
    phi = 2 * np.pi * np.arange(0, n + 1) / n
    targets = centre + r * np.stack([np.zeros(n + 1), np.cos(phi), np.sin(phi)], axis=1)
    steps = [problem.pack([dataclasses.replace(hand, target=tuple(t))] + hold) for t in targets]
    return Path_(
        "humanoid circle",
        problem,
        steps,
        targets,
        q_base,
        "right hand pose (orientation held) around a 0.2 m circle in the y-z plane; "
        "left hand and feet poses and the eye aim held",
    )


def chain_line(n: int) -> Path_:
    fig = builtin_figure("chain-30")
    q_base = np.random.default_rng(7).uniform(-0.25, 0.25, fig.dof)
    P, _ = kinematics(fig).sites(q_base)
    start = P[fig.site_index["tip"]]
    direction = np.array([-0.5, 0.6, 0.6])
    direction /= np.linalg.norm(direction)
    targets = start + 0.6 * np.linspace(0, 1, n + 1)[:, None] * direction
    goal = PositionGoal("tip", tuple(start))
    problem = build_problem(fig, [goal])
    steps = [problem.pack([PositionGoal("tip", tuple(t))]) for t in targets]
    return Path_(
        "chain-30 line",
        problem,
        steps,
        targets,
        q_base,
        f"tip position 0.6 m along a line from {np.round(start, 3).tolist()} "
        f"towards {np.round(start + 0.6 * direction, 3).tolist()}",
    )


def run_path(path: Path_) -> pd.DataFrame:
    rows = []
    fig = path.problem.figure
    for label, backend, warm_st, cold_st in SOLVERS:
        for mode, st in (("warm", warm_st), ("cold", cold_st)):
            if st is None:
                continue
            settings = {**st, "max_iter": MAX_ITER, "time_limit": TIME_LIMIT, "history": False}
            # prepare the back end on this problem (compile, construct) outside the timed steps
            solve(path.problem, backend, settings, q0=path.q_base, p=path.steps[0])
            q_prev = path.q_base.copy()
            t_mode = time.perf_counter()
            for k, p in enumerate(path.steps):
                # step 0 holds the base target: warm from the base pose itself, cold from rest; the
                # jumps of step 1 are measured from this mode's own step-0 solution
                q0 = q_prev if mode == "warm" else fig.rest
                res = solve(path.problem, backend, settings, q0=q0, p=p)
                q = res.q if np.all(np.isfinite(res.q)) else q_prev
                rows.append(
                    {
                        "path": path.name,
                        "solver": label,
                        "backend": backend,
                        "mode": mode,
                        "step": k,
                        "success": bool(res.success),
                        "status": res.status.value,
                        "iterations": int(res.iterations),
                        "n_f": int(res.n_f),
                        "solve_time": float(res.solve_time),
                        "err_position": res.max_error("position"),
                        "err_orientation": res.max_error("orientation"),
                        "jump": float(np.max(np.abs(q - q_prev))),
                        "from_start": float(np.max(np.abs(q - q0))),
                        "q": [float(x) for x in q],
                    }
                )
                q_prev = q
            n = len(path.steps) - 1
            print(
                f"  {path.name:16s} {label:18s} {mode}: {time.perf_counter() - t_mode:6.1f} s, "
                f"{sum(r['success'] for r in rows[-n:])}/{n} solved",
                flush=True,
            )
    return pd.DataFrame(rows)


# ---- report ----------------------------------------------------------------------------------
def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Medians over steps 1..N (step 0, the base target, is the reference)."""
    ends = {}
    for key, g in df.groupby(["path", "solver", "mode"], sort=False):
        q = np.stack(g.sort_values("step").q.map(np.asarray).to_list())
        ends[key] = float(np.max(np.abs(q[-1] - q[0])))
    df = df[df.step >= 1]
    g = df.groupby(["path", "solver", "mode"], sort=False)
    out = g.agg(
        steps=("step", "size"),
        solved=("success", "sum"),
        med_iter=("iterations", "median"),
        med_time=("solve_time", "median"),
        p90_time=("solve_time", lambda s: s.quantile(0.9)),
        total_time=("solve_time", "sum"),
        med_jump=("jump", "median"),
        max_jump=("jump", "max"),
        jumps=("jump", lambda s: int((s > JUMP).sum())),
        small_jumps=("jump", lambda s: int((s > SMALL_JUMP).sum())),
    )
    out["end_gap"] = [ends[k] for k in out.index]
    return out.reset_index()


def _ms(x):
    return f"{1e3 * x:.3g}"


def table_md(s: pd.DataFrame) -> str:
    head = (
        "| path | solver | start | solved | median iterations | median time [ms] | p90 time [ms] "
        "| total [s] | median jump [rad] | max jump [rad] | jumps > 0.1 / 0.5 rad | max abs(θ_N − "
        "θ_0) [rad] |"
    )
    lines = [head, "|" + "---|" * 2 + "---|" + "---:|" * 9]
    for r in s.itertuples():
        lines.append(
            f"| {r.path} | {r.solver} | {r.mode} | {r.solved}/{r.steps} | {r.med_iter:g} | "
            f"{_ms(r.med_time)} | {_ms(r.p90_time)} | {r.total_time:.2f} | {r.med_jump:.3g} | "
            f"{r.max_jump:.3g} | {r.small_jumps} / {r.jumps} | {r.end_gap:.3g} |"
        )
    return "\n".join(lines)


def ratio_md(s: pd.DataFrame) -> str:
    lines = [
        "| path | solver | cold/warm median iterations | cold/warm median time | jumps > 0.1 rad "
        "warm / cold | jumps > 0.5 rad warm / cold |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for (path, solver), g in s.groupby(["path", "solver"], sort=False):
        m = g.set_index("mode")
        if not {"warm", "cold"} <= set(m.index):
            continue
        w, c = m.loc["warm"], m.loc["cold"]
        it = c.med_iter / w.med_iter if w.med_iter else float("inf")
        lines.append(
            f"| {path} | {solver} | {it:.3g} | {c.med_time / w.med_time:.3g} | {w.small_jumps} / "
            f"{c.small_jumps} | {w.jumps} / {c.jumps} |"
        )
    return "\n".join(lines)


STUDY_README = HERE / "README.md"
HEADLINE = (
    "<!-- headline: written by run.py from reports/direct_manipulation/results.parquet -->",
    "<!-- /headline -->",
)


def headline_md(s: pd.DataFrame) -> str:
    """The study README's table: medians over the steps, warm / cold, per path and back end."""
    lines = [
        "| path | back end | iterations | time [ms] | solved | max jump [rad] | jumps > 0.1 rad | "
        "jumps > 0.5 rad |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for (path, solver), g in s.groupby(["path", "solver"], sort=False):
        m = g.set_index("mode")
        if not {"warm", "cold"} <= set(m.index):
            continue
        w, c = m.loc["warm"], m.loc["cold"]
        lines.append(
            f"| {path} | {solver} | {w.med_iter:g} / {c.med_iter:g} | {_ms(w.med_time)} / "
            f"{_ms(c.med_time)} | {w.solved} / {c.solved} | {w.max_jump:.2g} / {c.max_jump:.2g} | "
            f"{w.small_jumps} / {c.small_jumps} | {w.jumps} / {c.jumps} |"
        )
    return "\n".join(lines)


def update_study_readme(s: pd.DataFrame, meta: dict) -> None:
    """Rewrite the generated headline table of experiments/direct_manipulation/README.md."""
    text = STUDY_README.read_text()
    start, end = text.index(HEADLINE[0]), text.index(HEADLINE[1])
    body = (
        f"\nMedians over the {meta['steps']} steps, warm / cold (run of {meta['finished'][:10]}, "
        f"{meta['wall_time']:.0f} s; the data: `reports/direct_manipulation/results.parquet`):\n\n"
        + headline_md(s)
        + "\n"
    )
    STUDY_README.write_text(text[: start + len(HEADLINE[0])] + body + text[end:])


def plot_path(df: pd.DataFrame, path: str, out: Path, dpi: int = 90) -> str:
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    sub = df[(df.path == path) & (df.step >= 1)]
    solvers = list(dict.fromkeys(sub.solver))
    fig = Figure(figsize=(3.0 * len(solvers), 7.2), layout="constrained")
    axes = fig.subplots(3, len(solvers), sharex=True, sharey="row", squeeze=False)
    metrics = [
        ("iterations", "iterations", 1.0),
        ("solve_time", "solve time [ms]", 1e3),
        ("jump", "max |Δθ| to previous step [rad]", 1.0),
    ]
    style = {
        "warm": {"color": "tab:blue", "lw": 1.2},
        "cold": {"color": "tab:orange", "lw": 1.0, "alpha": 0.85},
    }
    for j, solver in enumerate(solvers):
        for i, (col, ylabel, scale) in enumerate(metrics):
            ax = axes[i, j]
            for mode in ("cold", "warm"):
                m = sub[(sub.solver == solver) & (sub["mode"] == mode)]
                if not len(m):
                    continue
                y = m[col].to_numpy(float) * scale
                ax.plot(
                    m.step,
                    np.maximum(y, 1e-6 if col == "jump" else 0.5 if col == "iterations" else 1e-3),
                    label=mode,
                    **style[mode],
                )
                fail = ~m.success.to_numpy()
                if fail.any():
                    ax.plot(
                        m.step[fail],
                        np.maximum(
                            y[fail], 1e-6 if col == "jump" else 0.5 if col == "iterations" else 1e-3
                        ),
                        "x",
                        color=style[mode]["color"],
                        ms=4,
                    )
            ax.set_yscale("log")
            ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(NullFormatter())
            if col == "jump":
                ax.axhline(JUMP, color="0.4", lw=0.8, ls="--")
                ax.axhline(SMALL_JUMP, color="0.6", lw=0.8, ls=":")
            if j == 0:
                ax.set_ylabel(ylabel)
            if i == 0:
                ax.set_title(solver, fontsize=10)
            if i == 2:
                ax.set_xlabel("step")
            ax.grid(True, which="major", alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(
        f"{path}: warm (previous solution) vs cold (rest pose) starts; × = step not solved",
        fontsize=11,
    )
    name = path.replace(" ", "_").replace("-", "")
    fig.savefig(out / f"{name}.png", dpi=dpi)
    return f"{name}.png"


def render_figures(paths: list[Path_], out: Path) -> list[str]:
    """Markdown lines showing each path's figure at rest and at its base pose (step 0) with the
    goals of step 0 (nlpik.viz, off screen); a note where this machine cannot render."""
    from nlpik.viz import render_pair, save_png
    from nlpik.viz.backend import rendering_problem

    why = rendering_problem()
    if why:
        return [f"(The figures are not rendered here: {why}.)", ""]
    lines = []
    for p in paths:
        fig = p.problem.figure
        goals = p.problem.goals_at(p.steps[0])
        img = render_pair(
            fig,
            fig.rest,
            p.q_base,
            goals,
            captions=("rest pose", "base pose: step 0 solved"),
        )
        name = f"figure-{p.name.replace(' ', '_')}.png"
        save_png(img, out / name)
        lines += [f"![{p.name}: rest and base pose]({name})", ""]
    return lines


def write_report(df: pd.DataFrame, paths: list[Path_], meta: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    s = summary(df)
    images = [plot_path(df, p.name, out) for p in paths]
    figures = render_figures(paths, out)
    dirty = " with uncommitted changes" if meta["git_dirty"] else ""
    lines = [
        "# Direct manipulation: warm-started steps against cold starts",
        "",
        (
            f"Produced by `{meta.get('command', 'python experiments/direct_manipulation/run.py')}` "
            f"at commit `{meta['git_commit'][:12]}`{dirty} (`make study-direct_manipulation`). The "
            "data it was made from is beside this report: `results.parquet` (one row per step, "
            "back end and start: success, iterations, solve time, joint jump, joints) and "
            "`run.json` (command, commit, versions, machine); `--report-only` redraws the report "
            "from them."
        ),
        "",
        (
            f"Run of {meta['finished']}, serial; {meta['machine']['cpu']}, "
            f"{meta['machine']['nproc']} cores, shared with other sessions (load average "
            f"{meta['load_before']:.2f} before, {meta['load_after']:.2f} after); python "
            f"{meta['versions'].get('python')}, casadi {meta['versions'].get('casadi')}, nlopt "
            f"{meta['versions'].get('nlopt')}; wall time {meta['wall_time']:.0f} s."
        ),
        "",
        "Paths:",
        "",
    ]
    lines += figures
    lines += [
        f"- **{p.name}** ({p.problem.dof} DoF, {len(p.steps) - 1} steps of "
        f"{1e3 * np.linalg.norm(p.targets[1] - p.targets[0]):.1f} mm): {p.moved}."
        for p in paths
    ]
    lines += [
        "",
        (
            f"Every solve: max_iter {MAX_ITER}, time limit {TIME_LIMIT:g} s, no history; success "
            "on recomputed FK (position 1e-3 m, orientation 1e-2 rad, aim 1e-2 rad). Warm: from "
            "the previous step's solution (IPOPT with `warm_start=True`); cold: from the rest "
            "pose. A jump is max|θ_k − θ_(k−1)| over the joints between consecutive solutions; "
            f"above {JUMP} rad (and, as a finer count, above {SMALL_JUMP} rad) it is counted. Step "
            "0 is the target at the base pose (warm: solved from the base pose itself; cold: from "
            "rest); the statistics are over steps 1..N, the jumps of step 1 measured from the "
            "same mode's step 0. The last column compares the final posture with step 0's: on the "
            "closed circle a nonzero gap means the figure did not come back to the posture it "
            "started from."
        ),
        "",
        "## Medians per path, back end and start",
        "",
        table_md(s),
        "",
        "## Cold over warm",
        "",
        ratio_md(s),
        "",
    ]
    for p, img in zip(paths, images, strict=True):
        lines += [
            f"## {p.name}",
            "",
            f"![{p.name}]({img})",
            "",
            (
                "Rows: iterations, solve time [ms], joint jump to the previous step [rad] "
                f"(dashed: {JUMP} rad, dotted: {SMALL_JUMP} rad), per step on log axes; blue warm, "
                "orange cold; × marks a step not solved."
            ),
            "",
        ]
    (out / "README.md").write_text("\n".join(lines) + "\n")
    df.to_parquet(out / "results.parquet", index=False, compression="zstd")
    (out / "run.json").write_text(json.dumps(meta, indent=1, default=float) + "\n")
    stale = out / "summary.json"  # an earlier layout; its numbers are in results.parquet
    if stale.exists():
        stale.unlink()
    update_study_readme(s, meta)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=STEPS)
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="only rewrite the report of runs/direct_manipulation",
    )
    args = ap.parse_args(argv)
    if args.report_only:
        df = pd.read_parquet(REPORT_DIR / "results.parquet")
        meta = json.loads((REPORT_DIR / "run.json").read_text())
        paths = [humanoid_circle(meta["steps"]), chain_line(meta["steps"])]
        write_report(df, paths, meta, REPORT_DIR)
        print(f"wrote {REPORT_DIR / 'README.md'}")
        return 0
    commit, dirty = metadata.git_commit()
    meta = {
        "command": metadata.command_line(),
        "started": metadata.now(),
        "git_commit": commit or "",
        "git_dirty": dirty,
        "versions": metadata.versions(),
        "machine": metadata.machine(),
        "load_before": os.getloadavg()[0],
        "steps": args.steps,
        "solvers": [s[0] for s in SOLVERS],
    }
    t0 = time.perf_counter()
    paths = [humanoid_circle(args.steps), chain_line(args.steps)]
    frames = []
    for p in paths:
        print(f"{p.name}: {p.problem.describe()}", flush=True)
        frames.append(run_path(p))
    df = pd.concat(frames, ignore_index=True)
    meta.update(
        {
            "finished": metadata.now(),
            "wall_time": time.perf_counter() - t0,
            "load_after": os.getloadavg()[0],
        }
    )
    write_report(df, paths, meta, REPORT_DIR)
    print(table_md(summary(df)))
    print(f"wrote {REPORT_DIR / 'README.md'} ({meta['wall_time']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
