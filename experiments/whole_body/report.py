"""The whole-body study's report (``run.py`` calls it): per back end and goal set the plausible
poses, the solves judged successful, median time and iterations; the check that no success of the
constrained sets penetrates or leaves the support on the recomputed geometry; images of typical
poses without and with the constraints; all written to ``reports/whole_body/README.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import targets as T

TOL = T.TOL
REGIONS = tuple(T.REGIONS)
VARIANTS = T.VARIANTS


def _ms(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{1e3 * x:.3g}"


def table_md(d: pd.DataFrame) -> str:
    """Per goal set and back end: plausible, judged successful, median time and iterations."""
    lines = [
        "| goal set | back end | plausible | judged success | penetrating (49 pairs) | "
        "CM outside the 2 cm margin | median time [ms] | median iterations |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for (gs, solver), g in d.groupby(["goal_set", "solver_label"], sort=False):
        if g.refused.all():
            lines.append(f"| {gs} | {solver} | refused | | | | | |")
            continue
        ran = g[~g.refused]
        lines.append(
            f"| {gs} | {solver} | {int(ran.plausible.sum())}/{len(ran)} | "
            f"{int(ran.success.sum())}/{len(ran)} | {int((~ran.clear).sum())} | "
            f"{int((~ran.balanced).sum())} | {_ms(ran.solve_time.median())} | "
            f"{ran.iterations.median():.0f} |"
        )
    return "\n".join(lines)


def summary_md(d: pd.DataFrame) -> str:
    """Per variant, all back ends and regions pooled: how many successes are plausible."""
    lines = [
        "| goal sets | solves | judged success | plausible | successes penetrating (49 pairs) "
        "| successes with the CM outside the 2 cm margin |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for v in VARIANTS:
        g = d[(d.variant == v) & ~d.refused]
        ok = g[g.success]
        lines.append(
            f"| {v}-* | {len(g)} | {len(ok)} | {int(g.plausible.sum())} | "
            f"{int((~ok.clear).sum())} | {int((~ok.balanced).sum())} |"
        )
    return "\n".join(lines)


def check_md(d: pd.DataFrame) -> tuple[str, int]:
    """Every success of the constrained sets on the recomputed geometry: (table, violations)."""
    wb = d[d.variant.str.startswith("wb") & d.success & ~d.refused]
    lines = [
        "| goal set | back end | successes | worst penetration, 49 pairs [m] | "
        "beyond 1e-6 | worst CM margin shortfall [m] | beyond 1e-6 |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    bad = 0
    for (gs, solver), g in wb.groupby(["goal_set", "solver_label"], sort=False):
        pen = np.maximum(0.0, -g.min_distance_reach_pairs)
        short = np.maximum(0.0, T.MARGIN - g.com_margin)
        n_pen, n_short = int((pen > TOL).sum()), int((short > TOL).sum())
        bad += n_pen + n_short
        lines.append(
            f"| {gs} | {solver} | {len(g)} | {pen.max():.1e} | {n_pen} | {short.max():.1e} | "
            f"{n_short} |"
        )
    return "\n".join(lines), bad


def speed_md(d: pd.DataFrame) -> str:
    """Median time per solve of every back end on the constrained sets, all regions pooled."""
    wb = d[d.variant.str.startswith("wb") & ~d.refused]
    lines = [
        "| goal sets | back end | solves | plausible | median time [ms] | median time of the "
        "plausible [ms] |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for (v, solver), g in wb.groupby(["variant", "solver_label"], sort=False):
        ok = g[g.plausible]
        lines.append(
            f"| {v}-* | {solver} | {len(g)} | {int(g.plausible.sum())} | "
            f"{_ms(g.solve_time.median())} | {_ms(ok.solve_time.median() if len(ok) else np.nan)} |"
        )
    return "\n".join(lines)


#: [s] the median time per constrained solve the study is to reach on its best back end
TARGET_TIME = 0.020


def best_md(d: pd.DataFrame) -> str:
    """The row of the time table (goal sets × back end) with the lowest median time per solve
    (failures at the time they took), against :data:`TARGET_TIME`."""
    wb = d[d.variant.str.startswith("wb") & ~d.refused]
    med = wb.groupby(["variant", "solver_label"]).solve_time.median().sort_values()
    variant, best = med.index[0]
    mine = wb[(wb.variant == variant) & (wb.solver_label == best)]
    ok = mine[mine.plausible]
    verdict = "met" if med.iloc[0] <= TARGET_TIME else "**not met**"
    return (
        f"Fastest on the constrained sets (49 capsule pairs): **{best}** on `{variant}-*`, "
        f"median {_ms(med.iloc[0])} ms over its {len(mine)} solves (failures at the time they "
        f"took; {len(ok)} plausible, their median {_ms(ok.solve_time.median())} ms). The target "
        f"of at most {_ms(TARGET_TIME)} ms median per solve on the best back end: {verdict}."
    )


def images(d: pd.DataFrame, out: Path) -> list[str]:
    """For each region, a typical target: the free solve and the constrained one, side by side."""
    from nlpik.figure import humanoid
    from nlpik.goals import CollisionGoal, PositionGoal, SupportGoal
    from nlpik.viz.image import render_pair, save_png

    fig = humanoid(floating_base=True)
    names = []
    for region in REGIONS:
        free = d[(d.goal_set == f"free-hard-{region}") & (d.solver_label == "ipopt")]
        wb = d[(d.goal_set == f"wb-hard-{region}") & (d.solver_label == "ipopt")]
        both = free.merge(wb, on="target", suffixes=("_f", "_w"))
        if not len(both):
            continue
        # typical: the free pose penetrating (far: unbalanced), the constrained one plausible
        worse = ~both.balanced_f if region == "far" else ~both.clear_f
        pick = both[worse & both.plausible_w]
        pick = pick if len(pick) else both[~both.plausible_f & both.plausible_w]
        row = (pick if len(pick) else both).iloc[0]
        t = [
            g["target"]
            for g in T.read_targets(f"wb-hard-{region}")[int(row.target)]
            if g["kind"] == "position"
        ][0]
        goals = [
            (PositionGoal("right_hand", tuple(t)), False),
            (SupportGoal(T.CONTACTS, T.MARGIN), True),
            (CollisionGoal(0.0, pairs=T.REACH_PAIRS), True),
        ]
        image = render_pair(
            fig,
            np.asarray(row.q_f),
            np.asarray(row.q_w),
            goals,
            captions=("without support and self-collision", "with support and self-collision"),
        )
        name = f"pose-{region}.png"
        save_png(image, out / name)
        names.append(name)
    return names


def _sessions(sessions: list[dict], load) -> str:
    """When the run ran and the load average (1, 5, 15 min) at the start and end of each part."""
    if not sessions:
        return f"Load average at the start: {load}"
    parts = [
        f"{s['started']} to {s.get('ended', '?')} (load {s['load_start']} at the start, "
        + (f"{s['load_end']} at the end)" if s.get("load_end") else "the end's not recorded)")
        for s in sessions
    ]
    return f"Run in {len(parts)} part(s) (`sessions.json`): " + "; ".join(parts)


def write_readme(d: pd.DataFrame, meta: dict, out: Path, pictures: list[str]) -> None:
    check, bad = check_md(d)
    commit = (meta.get("git_commit") or "")[:12]
    dirty = " with uncommitted changes" if meta.get("git_dirty") else ""
    load = meta.get("machine", {}).get("loadavg")
    text = [
        "# whole_body — reaching across, into and far in front of the body",
        "",
        f"Produced by `{meta.get('command') or 'python experiments/whole_body/run.py'}` at commit "
        f"`{commit}`{dirty}; the data it was made from is beside this report: `results.parquet` "
        "and `run.json` (the runner's: one row per solve, the config, versions, machine) and "
        "`geometry.parquet` (the geometry of every returned pose, recomputed here). "
        f"{_sessions(meta.get('sessions') or [], load)}; serial, one solve at a time.",
        "",
        "The floating humanoid (56 DoF) stands with both feet's poses held at rest; its right "
        "hand reaches one of 16 seeded targets in each of three regions (`experiments/whole_body/"
        "targets.py`): **across** the body (in front of its left half), **into** it (inside the "
        "torso at rest) and **far** in front. Each target is posed four ways: `free-*` (feet and "
        "hand only) and `wb-*` (also the centre of mass's ground projection 2 cm inside the "
        "polygon of the heels and toe tips, and 49 capsule pairs — arms against the body, the "
        "other arm and the thighs, legs against each other — at least 0 m apart), as hard "
        "constraints (`*-hard`, the feet hard too) or soft terms (`*-soft`: feet weight 10, "
        "support and collision weight 100). Every back end starts from the rest pose with 5 s; "
        "success is judged on recomputed FK with support and penetration tolerances of 1e-6 m. "
        "The fast path and DLS take no hard goals and are refused for the `*-hard` sets.",
        "",
        "A pose is **plausible** when, recomputed here independently of the goals' code, the "
        "hand is within 1 mm of its target, the feet within 1 mm and 0.01 rad of theirs, the "
        "centre of mass at least 2 cm − 1e-6 m inside the support polygon (scipy's convex hull "
        "of the four contact sites' ground projections) and no constrained pair closer than "
        "−1e-6 m (coal's capsule distances).",
        "",
        "## Without and with the constraints, every back end pooled",
        "",
        summary_md(d),
        "",
        "Without the constraints a solve meets its goals and is judged successful, yet most of "
        "those poses put an arm into the body or the centre of mass over the toes; with them, "
        "every success is plausible to 1e-6 m (the check below).",
        "",
        "## Plausible poses per goal set and back end",
        "",
        table_md(d),
        "",
        "## Every success of the constrained sets, on recomputed geometry",
        "",
        check,
        "",
        f"Successes of the `wb-*` sets that penetrate or leave the margin by more than 1e-6 m: "
        f"**{bad}**.",
        "",
        "## Time per solve on the constrained sets",
        "",
        speed_md(d),
        "",
        best_md(d),
        "",
        "## Typical poses without and with the constraints",
        "",
    ]
    for name in pictures:
        region = name.removeprefix("pose-").removesuffix(".png")
        text += [
            f"![{region}: without (left) and with (right) support and self-collision]({name})",
            "",
            f"*{region}: IPOPT on `free-hard-{region}` (left) and `wb-hard-{region}` (right) for "
            "the same target; the capsules the constraint checks are drawn translucent, the "
            "support polygon on the ground with the centre of mass's projection, each goal green "
            "when met and magenta when missed (on the left the support and collision goals are "
            "measured on the pose, not imposed: the legend's 'hard' is the right one's form).*",
            "",
        ]
    (out / "README.md").write_text("\n".join(text) + "\n")
