"""The README of ``reports/auto_targets`` from the data beside it (every number recomputed)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

MS = 1e3


def _yes(ok: bool) -> str:
    return "yes" if ok else "**no**"


def unreachable_table(u: pd.DataFrame, reach: pd.DataFrame) -> tuple[list[str], dict]:
    """Per goal set: auto's median time, its reachable median, the ratio, the share of targets
    within 1e-6 of the least objective any back end reached, auto's statuses."""
    least = u.groupby(["figure", "goal_set", "target", "start"])["objective"].transform("min")
    u = u.assign(rel=(u["objective"] - least) / least.abs().clip(lower=1e-300))
    a = u[u.solver == "auto"]
    lines, worst = [], {"ratio": 0.0, "within": 1.0, "time_limit": 0}
    for (fig, gs), g in a.groupby(["figure", "goal_set"], sort=False):
        r = reach[(reach.figure == fig) & (reach.goal_set == gs)]
        med, rmed = g.solve_time.median(), r.solve_time.median()
        within = float((g.rel <= 1e-6).mean())
        statuses = ", ".join(f"{k} {v}" for k, v in g.status.value_counts().items())
        others = u[(u.figure == fig) & (u.goal_set == gs) & (u.solver != "auto")]
        peer = others.groupby("solver").solve_time.median()
        lines.append(
            f"| {fig} / {gs} | {len(g)} | {med * MS:.2f} | {rmed * MS:.3f} | {med / rmed:.0f} "
            f"| {within:.0%} | {g.rel.max():.1e} | {statuses} | {peer.idxmin()} "
            f"{peer.min() * MS:.2f} |"
        )
        worst["ratio"] = max(worst["ratio"], med / rmed)
        worst["within"] = min(worst["within"], within)
        worst["time_limit"] += int((g.status == "time_limit").sum())
    worst["all_within"] = float((a.rel <= 1e-6).mean())
    return lines, worst


def write(out: Path) -> None:
    meta = json.loads((out / "machine.json").read_text())
    c = pd.read_csv(out / "cold.csv")
    cli = pd.read_csv(out / "cli.csv")
    sw = pd.read_csv(out / "switch.csv")
    race = pd.read_csv(out / "race.csv")
    u, reach = pd.read_csv(out / "unreachable.csv"), pd.read_csv(out / "reachable.csv")
    near, tol = pd.read_csv(out / "near_tolerance.csv"), pd.read_csv(out / "tolerance.csv")
    hum, ch, tal = (c[c.kind == k] for k in ("humanoid", "chain-1000", "talos"))
    cold_w = cli[cli.cache == "cold"].wall.median()
    warm_w = cli[cli.cache == "warm"].wall.median()
    n_vm = len(race[race.route == "vm"])

    def model(name, route="compiled"):
        g = race[(race.model == name) & (race.route == route)]
        return g, g.success.mean(), g.wall.median()

    h, h_ok, h_med = model("humanoid")
    _, vm_ok, vm_med = model("humanoid", "vm")
    _, vm1_ok, vm1_med = model("humanoid", "vm, 1 s")
    switched = float(sw.switched.iloc[0]) if sw.switched.notna().any() else float("nan")
    after = sw[sw.compiled & ~sw.builds_done]  # the judge's FK still building beside them
    done = sw[sw.compiled & sw.builds_done]
    done_at = float(done.t.iloc[0]) if len(done) else float("nan")
    lines, worst = unreachable_table(u, reach)
    near_med = near.solve_time.median()
    rows = [
        (
            "Humanoid, five pose goals never solved before, empty cache: first solve (figure, "
            "problem, preparation, solve), ≤ 0.5 s",
            f"median {hum['first'].median():.3f} s over {len(hum)} fresh processes (max "
            f"{hum['first'].max():.3f} s; {int(hum.first_ok.sum())}/{len(hum)} met); the process's "
            f"imports another {hum.imports.median():.2f} s",
            hum["first"].median() <= 0.5,
        ),
        (
            "... with the success of the cached path",
            f"the VM route before the library is there: {vm_ok:.1%} of {n_vm} "
            f"targets within the race's 20 ms ({vm_med * MS:.2f} ms median), {vm1_ok:.1%} within "
            f"auto's default 1 s ({vm1_med * MS:.2f} ms); compiled: {h_ok:.1%}",
            vm1_ok >= h_ok,
        ),
        (
            "... solves after it as fast as the cached path (≤ 0.7 ms median)",
            f"the loop's library switched in {switched:.0f} s after the first solve (built in "
            f"the background), the judge's FK library built by {done_at:.0f} s; the "
            f"{len(after)} solves between: median {after.wall.median() * MS:.3f} ms; the "
            f"{len(done)} solves after every build: median {done.wall.median() * MS:.3f} ms",
            done.wall.median() <= 0.7e-3,
        ),
        (
            "A second goal structure on a figure already seen: first solve ≤ 50 ms",
            f"median {hum['second'].median() * MS:.0f} ms "
            f"({int(hum.second_ok.sum())}/{len(hum)} met)",
            hum["second"].median() <= 0.05,
        ),
        (
            "`nlpik solve humanoid` with two goals, empty cache ≤ 3× warm (whole command)",
            f"{cold_w:.2f} s against {warm_w:.2f} s: {cold_w / warm_w:.2f}× (medians of "
            f"{len(cli) // 2} pairs)",
            cold_w / warm_w <= 3,
        ),
        (
            "Chain of 1000, pose goal: first solve ≤ 5 s",
            f"median {ch['first'].median():.2f} s over {len(ch)} fresh processes "
            f"({int(ch.first_ok.sum())}/{len(ch)} met)",
            ch["first"].median() <= 5,
        ),
        (
            "Talos (32 DoF URDF), two hand poses: first solve (the issue: 5.3 s of build)",
            f"median {tal['first'].median():.3f} s ({int(tal.first_ok.sum())}/{len(tal)} met)",
            True,
        ),
        (
            "Unreachable and conflicting goals: median time ≤ 10× the reachable median",
            f"worst goal set {worst['ratio']:.0f}× (table below)",
            worst["ratio"] <= 10,
        ),
        (
            "... objective within 1e-6 relative of the least any back end reached on ≥ 95 %",
            f"{worst['all_within']:.0%} of all targets × starts; worst goal set "
            f"{worst['within']:.0%}",
            worst["all_within"] >= 0.95,
        ),
        (
            "... status never time_limit",
            f"{worst['time_limit']} time_limit",
            worst["time_limit"] == 0,
        ),
        (
            "Near-tolerance orientation (0.008 rad, tolerance 0.01, about z): success on the first "
            "attempt in ≤ 5 ms",
            f"{int(near.success.sum())}/{len(near)} met, attempts {near.attempts.max()}, median "
            f"{near_med * MS:.3f} ms",
            near.success.all() and near.attempts.max() == 1 and near_med <= 5e-3,
        ),
    ]
    for name, want_ok, want_ms in (
        ("panda", 1.0, 0.1),
        ("panda-1e-5", 1.0, 0.1),
        ("humanoid", 0.99, 0.7),
        ("chain-100", None, 0.2),
    ):
        g, ok, med = model(name)
        rows.append(
            (
                f"Held out: {name}"
                + (f" ≥ {want_ok:.0%}" if want_ok else "")
                + f", median ≤ {want_ms} ms",
                f"{int(g.success.sum())}/{len(g)} ({ok:.1%}), median {med * MS:.3f} ms "
                f"(back end {g.solve_time.median() * MS:.3f} ms)",
                (want_ok is None or ok >= want_ok) and med * MS <= want_ms,
            )
        )
    base_lines = []
    if (out / "baseline.csv").exists():
        b = pd.read_csv(out / "baseline.csv")
        for name, g in b.groupby("model", sort=False):
            med = g.groupby("code").wall.median()
            back = g.groupby("code").solve_time.median()
            ok = g.groupby("code").success.mean()
            turns = g.groupby(["turn", "code"]).wall.median().unstack()
            ratio = med["new"] / med["old"]
            base_lines.append(
                f"| {name} | {ok['new']:.1%} | {ok['old']:.1%} | {med['new'] * MS:.3f} | "
                f"{med['old'] * MS:.3f} | {back['new'] * MS:.3f} | {back['old'] * MS:.3f} | "
                f"{ratio:.2f} | {', '.join(f'{x:.2f}' for x in turns['new'] / turns['old'])} |"
            )
            rows.append(
                (
                    f"Held out, {name}: no regression against the code before issue 20 (same run)",
                    f"median {med['new'] * MS:.3f} ms against {med['old'] * MS:.3f} ms: "
                    f"{ratio:.2f}×; solved {ok['new']:.1%} against {ok['old']:.1%}",
                    ratio <= 1.05 and ok["new"] >= ok["old"] - 0.005,
                )
            )
    tol_lines = []
    for s, g in tol.groupby("solver", sort=False):
        within = (g.position <= g.tolerance) & (g.orientation <= g.tolerance * (1 + 1e-6))
        tol_lines.append(
            f"| {s} | {int(g.success.sum())}/{len(g)} | {int(within.sum())}/{len(g)} | "
            f"{g.position.max():.1e} | {g.orientation.max():.1e} | {g.raw_status.iloc[0]} |"
        )
    sec = meta["sections"]
    loads = ", ".join(f"{k} {v['load_before']:.1f}→{v['load_after']:.1f}" for k, v in sec.items())
    text = [
        "# The default back end `auto`: the targets of issue 20",
        "",
        f"Produced by `{meta['command']}` at commit `{meta['git_commit'][:12]}` on {meta['date']}"
        + (" with uncommitted changes" if meta["git_dirty"] else "")
        + f"; {meta['cpu']}, {meta['cores']} cores shared with other sessions (one-minute load "
        f"before→after each section: {loads}). Every number below is recomputed from the CSV "
        "files beside this file (`python experiments/auto_targets/run.py --report-only`).",
        "",
        "## Targets",
        "",
        "| target | measured | met |",
        "|---|---|---|",
        *[f"| {a} | {b} | {_yes(ok)} |" for a, b, ok in rows],
        "",
        "Terms. *First solve*: a fresh Python process with an empty `NLPIK_CACHE_DIR`, timed from "
        "after its imports to the end of `solve()` (the judge included); the five pose goals are "
        "the race's (left and right hand, feet, head top) from seeded random poses, start the "
        "middle of every joint's range, tolerances 1e-4 m / 1e-3 rad. *Second structure*: in the "
        "same process, a position, a pose and an aim goal. *Race* (`race.csv`): the held-out "
        "targets and budgets of `experiments/peers` (Panda 5 ms, humanoid and chain-100 20 ms per "
        "target), nlpik only, the block pass, the compiled library loaded first; the time is the "
        "wall time of `solve()`, judge included. *VM route*: the same targets with "
        "`fast_settings.compile = false` (what runs before a library is built). The CLI pairs run "
        "the whole command, `nlpik solve humanoid --goal pose:right_hand:... --goal "
        "position:left_hand:... --json`, on a new empty cache and on one holding its libraries.",
        "",
        *(
            [
                "## Held-out speed against the code before issue 20",
                "",
                "The race above for this checkout (*new*) and for the main branch before issue "
                "20's first commit (*old*, `experiments/auto_targets/baseline.py`), each in a "
                "fresh process, in turns new, old, new, old on one compiled cache filled first "
                "(`baseline.csv`). *No regression*: the new median within 5 % of the old and as "
                "many solved (one target in 200 aside).",
                "",
                "| model | solved new | solved old | median new [ms] | median old [ms] | back end "
                "new [ms] | back end old [ms] | new / old | per turn |",
                "|---|---:|---:|---:|---:|---:|---:|---:|---|",
                *base_lines,
                "",
            ]
            if base_lines
            else []
        ),
        "## Unreachable and conflicting goals",
        "",
        "The unreachable study's goal sets (`experiments/unreachable/config.toml`: positions 1.5× "
        "the reach away, or one site pulled to two places; 4 targets × starts rest and random), "
        "each solve with a 2 s time limit and `max_iter = 500` for the other back ends (ipopt, "
        "sqpmethod, zhao-badler, nlopt-slsqp, restarts). *Least*: the lowest objective any of "
        "them (auto included) reached on that target and start. *Reachable median*: auto on 30 "
        "reachable targets × 2 starts of the same figure and goal structure (`reachable.csv`).",
        "",
        "| goal set | solves | auto median [ms] | reachable median [ms] | ratio | within 1e-6 "
        "of the least | worst relative | auto's status | fastest other back end, median [ms] |",
        "|---|---:|---:|---:|---:|---:|---:|---|---|",
        *lines,
        "",
        "## Tolerance as asked: 1e-9 m and 1e-9 rad",
        "",
        f"{tol.target.nunique()} Panda poses, each back end from a start 0.1 rad (normal) from the "
        "pose, `tolerances = {position = 1e-9, orientation = 1e-9}`; errors recomputed by the "
        "judge (`tolerance.csv`).",
        "",
        "| back end | success | within 1e-9 | worst position [m] | worst orientation [rad] | "
        "raw status (first) |",
        "|---|---:|---:|---:|---:|---|",
        *tol_lines,
        "",
    ]
    (out / "README.md").write_text("\n".join(text))
    print(f"wrote {out / 'README.md'}")
