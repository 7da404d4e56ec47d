"""The motion study's report: plots and README.md from the CSVs in reports/motion/.

Every number in the README is computed here from those CSVs (``python experiments/motion/run.py
--report-only`` redraws it).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

COLORS = {"warm": "tab:blue", "cold": "tab:orange"}


def _log_axes(ax):
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="major", alpha=0.3)


def plot_arclength(df: pd.DataFrame, out: Path) -> str:
    """Relative length error against |Q'| evaluations, one panel per path."""
    paths = list(dict.fromkeys(df.path))
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, len(paths), sharey=True)
    for ax, name in zip(axes, paths, strict=False):
        sub = df[df.path == name]
        for order, g in sub[sub.method.str.startswith("fixed")].groupby("order"):
            ax.plot(
                g.evaluations,
                np.maximum(g.rel_error, 1e-17),
                "o-",
                ms=3,
                label=f"{order}-point rule, 1…64 parts",
            )
        a = sub[sub.method.str.startswith("adaptive")]
        ax.plot(
            a.evaluations,
            np.maximum(a.rel_error, 1e-17),
            "s--",
            color="black",
            ms=5,
            label="adaptive 5-point (tol 1e-4…1e-12)",
        )
        for r in a.itertuples():
            ax.annotate(
                f"{r.tol:.0e}",
                (r.evaluations, max(r.rel_error, 1e-17)),
                fontsize=6,
                xytext=(3, 3),
                textcoords="offset points",
            )
        _log_axes(ax)
        ax.axhline(1e-9, color="0.5", lw=0.8, ls=":")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("|Q'(u)| evaluations")
    axes[0].set_ylabel("relative error of the length (1e-17 = exact)")
    axes[-1].legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "Arc length by Gauss–Legendre quadrature: accuracy against cost (dotted: 1e-9)", fontsize=11
    )
    fig.savefig(out / "arclength.png", dpi=100)
    return "arclength.png"


def plot_speed(df: pd.DataFrame, out: Path) -> str:
    """Speed along the path over time: arc-length against naive timing."""
    vels = list(dict.fromkeys(df.velocity))
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    axes = fig.subplots(1, len(vels), sharey=True)
    style = {
        "arc length (the seed's steps)": ("tab:blue", "-"),
        "naive u = sigma(t/T)": ("tab:orange", "-"),
    }
    for ax, v in zip(axes, vels, strict=False):
        sub = df[df.velocity == v]
        for timing, g in sub.groupby("timing", sort=False):
            c, ls = style[timing]
            ax.plot(g.t, g.speed, ls, color=c, label=timing)
        g = sub[sub.timing == sub.timing.iloc[0]]
        ax.plot(
            g.t,
            g.intended,
            "--",
            color="black",
            lw=1,
            label="velocity curve V (mean over each frame)",
        )
        ax.set_title(f"velocity curve: {v}", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("speed along the path [m/s]")
    axes[0].legend(fontsize=8)
    fig.suptitle(
        "A point along a Catmull–Rom path with unequal segments, 4 s, 120 frames", fontsize=11
    )
    fig.savefig(out / "speed.png", dpi=100)
    return "speed.png"


def plot_orientation(df: pd.DataFrame, out: Path) -> str:
    """Det and angular speed of the four orientation inbetweens."""
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    colors = {
        "matrix lerp (comparison)": "tab:red",
        "Euler lerp ZYX (comparison)": "tab:orange",
        "slerp": "tab:blue",
        "squad": "tab:green",
    }
    for name, g in df.groupby("method", sort=False):
        a1.plot(g.t, g.det, color=colors[name], label=name)
        a2.plot(g.t, g.angular_speed, color=colors[name], label=name)
    a1.set_ylabel("det of the interpolated matrix (volume scale)")
    a2.set_ylabel("angular speed [rad/s]")
    for ax in (a1, a2):
        ax.set_xlabel("time [s] (keys at 0, 1, 2 s)")
        ax.grid(True, alpha=0.3)
        ax.axvline(1.0, color="0.6", lw=0.8, ls=":")
    a1.legend(fontsize=8)
    fig.suptitle("A body turned through three key orientations", fontsize=11)
    fig.savefig(out / "orientation.png", dpi=100)
    return "orientation.png"


UNEVEN_COLORS = {
    "squad in time": "tab:green",
    "squad in its key parameter (before)": "tab:purple",
    "slerp": "tab:blue",
    "RotationSpline (scipy, reference)": "black",
}


def plot_uneven(df: pd.DataFrame, out: Path) -> str:
    """Angular speed through keys at uneven times, per method, the keys marked."""
    fig = Figure(figsize=(11, 3.8), layout="constrained")
    ax = fig.subplots()
    curve = df[df.side == "curve"]
    for name, g in curve.groupby("method", sort=False):
        ref = name.startswith("RotationSpline")
        ax.plot(
            g.t,
            g.angular_speed,
            color=UNEVEN_COLORS[name],
            label=name,
            lw=1.0 if ref else 1.8,
            ls="--" if ref else "-",
        )
    keys = sorted(df[df.side != "curve"].t.unique())
    for tk in keys:
        ax.axvline(tk, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel(f"time [s] (keys at {', '.join(f'{k:g}' for k in keys)} s)")
    ax.set_ylabel("angular speed |ω| [rad/s]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("The same three key orientations at uneven times", fontsize=11)
    fig.savefig(out / "orientation_uneven.png", dpi=100)
    return "orientation_uneven.png"


def uneven_table(df: pd.DataFrame) -> str:
    """|ω| either side of the middle key, their ratio, and the largest difference from scipy's
    RotationSpline at the keys, per method."""
    keys = df[df.side != "curve"]
    ref = keys[keys.method.str.startswith("RotationSpline")].set_index(["t", "side"])
    mid = sorted(keys.t.unique())[1]
    rows = [
        r"| method | \|ω\| before the 1 s key [rad/s] | after [rad/s] | after / before "
        r"| largest \|ω − ω_RotationSpline\| / \|ω_RotationSpline\| at the keys |",
        "|:---|---:|---:|---:|---:|",
    ]
    for name, g in keys.groupby("method", sort=False):
        g = g.set_index(["t", "side"])
        w = g[["wx", "wy", "wz"]].to_numpy()
        r = ref.loc[g.index, ["wx", "wy", "wz"]].to_numpy()
        dev = np.max(np.linalg.norm(w - r, axis=1) / np.linalg.norm(r, axis=1))
        b, a = g.loc[(mid, "before"), "angular_speed"], g.loc[(mid, "after"), "angular_speed"]
        rows.append(f"| {name} | {b:.3f} | {a:.3f} | {a / b:.3f} | {100 * dev:.1f} % |")
    return "\n".join(rows)


def plot_ik(df: pd.DataFrame, out: Path) -> str:
    """Per-frame jump, iterations and solve time, warm against cold, one column per back end."""
    solvers = list(dict.fromkeys(df.solver))
    fig = Figure(figsize=(2.6 * len(solvers), 7.0), layout="constrained")
    axes = fig.subplots(3, len(solvers), sharex=True, sharey="row", squeeze=False)
    fig.set_size_inches(2.4 * len(solvers), 7.0)
    metrics = [
        ("jump", "joint jump to previous frame [rad]", 1.0, 1e-5),
        ("iterations", "iterations", 1.0, 0.5),
        ("solve_time", "solve time [ms]", 1e3, 1e-2),
    ]
    for j, solver in enumerate(solvers):
        for i, (col, label, scale, floor) in enumerate(metrics):
            ax = axes[i, j]
            for mode in ("cold", "warm"):
                g = df[(df.solver == solver) & (df["mode"] == mode) & (df.frame >= 1)]
                y = np.maximum(g[col].to_numpy(float) * scale, floor)
                ax.plot(g.t, y, color=COLORS[mode], lw=1.1, label=mode)
                bad = ~g.ok.to_numpy(bool)
                if bad.any():
                    ax.plot(g.t[bad], y[bad], "x", color=COLORS[mode], ms=5)
            ax.set_yscale("log")
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == 0:
                ax.set_title(solver, fontsize=10)
            if i == 2:
                ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        "reach clip (hand along a figure-eight, feet planted, eyes on the hand): warm starts from "
        "the previous frame vs cold starts from the start pose; × = frame not solved",
        fontsize=10,
    )
    fig.savefig(out / "ik_warm_cold.png", dpi=100)
    return "ik_warm_cold.png"


def render_clip(name: str, config: Path, out: Path, tiles: int = 8) -> list[str]:
    """A shipped clip from its frames CSV, rendered with pyvista as ``nlpik animate`` renders it
    (its config's view, size and trails): ``clip_NAME.png``, a contact sheet of ``tiles``
    frames spread evenly over the clip, and ``clip_NAME.mp4``, every frame.  The README lines
    that show them, or a note where this machine cannot render or encode."""
    from nlpik.motion.clip import Clip
    from nlpik.motion.config import load_motion_config
    from nlpik.motion.video import write_clip_sheet, write_clip_video
    from nlpik.viz import rendering_problem

    cfg = load_motion_config(config)
    table = pd.read_csv(out / f"clip_{name}.csv")
    clip = Clip(
        cfg.name,
        cfg.figure,
        table["time"].to_numpy(),
        table[list(cfg.figure.dof_names)].to_numpy(),
        {k: table[k].to_numpy() for k in ("ok", "status") if k in table},
    )
    v = cfg.video
    head = (
        f"**{cfg.name}** ({config.relative_to(out.parents[1])}: {cfg.description}; "
        f"{clip.n_frames} frames, {clip.duration:g} s):"
    )
    why = rendering_problem()
    if why:
        return [head, "", f"(Not rendered here: {why}.)", ""]
    view = {"elev": v.elev, "azim": v.azim, "trail": v.trail}
    write_clip_sheet(clip, out / f"clip_{name}.png", tiles, **view)
    lines = [head, "", f"![{cfg.name}: {tiles} frames of the clip](clip_{name}.png)", ""]
    try:
        write_clip_video(clip, out / f"clip_{name}.mp4", size=v.size, **view)
    except Exception as exc:  # noqa: BLE001 - e.g. no imageio-ffmpeg: the sheet still stands
        return [*lines, f"(The video is not written here: {exc}.)", ""]
    w, h = v.size
    return [
        *lines,
        f"The video: [clip_{name}.mp4](clip_{name}.mp4) ({w}×{h}, {clip.fps:g} fps).",
        "",
    ]


def _tables(arc, speed, orient, ik) -> dict[str, str]:
    out = {}
    rows = [
        "| path | rule | parts per piece | evaluations | relative error |",
        "|---|---|---:|---:|---:|",
    ]
    for r in arc[arc.method != "inverse u(s), default table"].itertuples():
        if r.method.startswith("fixed") and (
            r.subdivisions not in (1, 4, 16) or r.order not in (2, 5, 8)
        ):
            continue
        parts = (
            r.subdivisions
            if r.method.startswith("fixed")
            else f"{r.subdivisions} intervals (tol {r.tol:.0e})"
        )
        rows.append(f"| {r.path} | {r.method} | {parts} | {r.evaluations} | {r.rel_error:.2e} |")
    out["arc"] = "\n".join(rows)
    first = {}
    for (path, order), g in arc[arc.method.str.startswith("fixed")].groupby(["path", "order"]):
        ok = g[g.rel_error <= 1e-9]
        first[(path, order)] = int(ok.evaluations.min()) if len(ok) else None
    rows = [
        "| path | " + " | ".join(f"{n} points" for n in (2, 3, 4, 5, 8)) + " |",
        "|---|" + "---:|" * 5,
    ]
    for path in dict.fromkeys(arc.path):
        rows.append(
            f"| {path} | "
            + " | ".join(str(first.get((path, n)) or "> 64 parts") for n in (2, 3, 4, 5, 8))
            + " |"
        )
    out["arc_cost"] = "\n".join(rows)
    rows = [
        "| velocity curve | timing | speed / intended: min | max | max relative deviation |",
        "|---|---|---:|---:|---:|",
    ]
    for (v, timing), g in speed.groupby(["velocity", "timing"], sort=False):
        ratio = g.speed / g.intended
        keep = g.intended > 0.05 * g.mean_speed  # at standstill the ratio means nothing
        rows.append(
            f"| {v} | {timing} | {ratio[keep].min():.6f} | {ratio[keep].max():.6f} | "
            f"{np.max(np.abs(g.speed - g.intended)) / g.mean_speed.iloc[0]:.2e} |"
        )
    out["speed"] = "\n".join(rows)
    rows = [
        "| method | det min | det max | angular speed min [rad/s] | max [rad/s] | max/min in 0–1 s "
        "| jump at t = 1 s [rad/s] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, g in orient.groupby("method", sort=False):
        first_seg = g[(g.t > 0.02) & (g.t < 0.98)].angular_speed
        before = g[g.t < 1].angular_speed.iloc[-1]
        after = g[g.t > 1].angular_speed.iloc[0]
        rows.append(
            f"| {name} | {g.det.min():.4f} | {g.det.max():.4f} | {g.angular_speed.min():.3f} | "
            f"{g.angular_speed.max():.3f} | {first_seg.max() / first_seg.min():.3f} | "
            f"{abs(after - before):.3f} |"
        )
    out["orient"] = "\n".join(rows)
    rows = [
        "| back end | start | solved | median iterations | median time [ms] | p90 time [ms] "
        "| max jump [rad] | "
        "jumps > 0.05 rad | max position error [m] |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for (solver, mode), g in ik.groupby(["solver", "mode"], sort=False):
        rows.append(
            f"| {solver} | {mode} | {int(g.ok.sum())}/{len(g)} | {g.iterations.median():.0f} | "
            f"{1e3 * g.solve_time.median():.2f} | {1e3 * g.solve_time.quantile(0.9):.2f} | "
            f"{g.jump.max():.3f} | "
            f"{int((g.jump > 0.05).sum())} | {g.error_position.max():.1e} |"
        )
    out["ik"] = "\n".join(rows)
    return out


def write_report(out: Path, meta: dict) -> None:
    """Plots and README.md in ``out`` from its CSVs; ``meta`` from run.py's meta.json."""
    root = out.parents[1]
    arc, speed = pd.read_csv(out / "arclength.csv"), pd.read_csv(out / "speed.csv")
    orient, ik = pd.read_csv(out / "orientation.csv"), pd.read_csv(out / "ik_frames.csv")
    uneven = pd.read_csv(out / "orientation_uneven.csv")
    images = {
        "uneven": plot_uneven(uneven, out),
        "arc": plot_arclength(arc, out),
        "speed": plot_speed(speed, out),
        "orient": plot_orientation(orient, out),
        "ik": plot_ik(ik, out),
    }
    clips = "\n".join(
        line
        for n in ("keyframes", "reach", "snake")
        for line in render_clip(n, root / "configs" / f"motion_{n}.toml", out)
    )
    t = _tables(arc, speed, orient, ik)
    inv = arc[arc.method == "inverse u(s), default table"].rel_error.iloc[0]
    m = meta
    v = m["versions"]
    header = textwrap.fill(
        f"Command: `{m['command']}` (`make study-motion`; `--report-only` redraws from the CSVs "
        f"here). Run of {m['finished']}, git {str(m['git_commit'])[:10]}"
        f"{' (dirty)' if m['git_dirty'] else ''}; {m['machine']['cpu']}, {m['machine']['nproc']} "
        f"cores **shared with other sessions** (load average {m['load_before']:.2f} before, "
        f"{m['load_after']:.2f} after), serial; python {v.get('python')}, numpy {v.get('numpy')}, "
        f"scipy {v.get('scipy')}, casadi {v.get('casadi')}; wall time {m['wall_time']:.0f} s. "
        "Times are of a shared machine: read the medians and the ratios.",
        100,
        break_on_hyphens=False,
    )
    text = f"""# Motion: arc length, timing along a path, orientation inbetweening, IK-driven clips

{header}

Raw data beside this file: `arclength.csv`, `speed.csv`, `orientation.csv`,
`orientation_uneven.csv`, `ik_frames.csv`, and the
frames of the three shipped clips (`clip_keyframes.csv`, `clip_reach.csv`, `clip_snake.csv`); every
number below is computed from them by `experiments/motion/report.py`.

## The shipped clips

Each clip rendered from its frames here as `nlpik animate keyframes|reach|snake -o OUT.mp4`
renders it (pyvista, off screen; one camera framing every frame, the config's view and trails in
grey): a contact sheet of eight frames spread evenly over the clip, first and last included, and
the video of every frame.

{clips}

## 1. Arc length: accuracy against cost

![arc length]({images["arc"]})

The length of the parabola Q(u) = (u, u², 0) (closed form √5/2 + asinh(2)/4) and of a centripetal
Catmull–Rom path through six points (five cubic pieces; reference: scipy `quad` at 1e-13) by one
n-point Gauss–Legendre rule on m equal parts of each piece, and by the adaptive table (5 points,
halving an interval until its rule and its halves agree within its share of tol × length).

|Q'| evaluations needed for a relative error ≤ 1e-9 with a fixed rule:

{t["arc_cost"]}

Some of the rows (all of them in `arclength.csv`):

{t["arc"]}

The adaptive table pays for its own error estimate (every accepted interval costs three rules: the
whole and its two halves), so a well-chosen fixed rule reaches the same error with fewer
evaluations;
what the table gives is an accuracy it can state for any path without knowing its shape in advance,
and the (u, s) nodes that u(s) brackets its Newton steps with.

The inverse u(s) on the default table (tol 1e-12) of the Catmull–Rom path: max |s(u(s)) − s| over
10 001 distances = {inv:.1e} of the length (the issue asks for 1e-9).

## 2. Speed along the path: the seed's arc-length timing against naive u-timing

![speed]({images["speed"]})

{t["speed"]}

With arc-length timing the point covers, in every frame, the distance the velocity curve asks for,
to
the accuracy of the arc-length table, under either curve; the naive timing u = σ(t/T) gives each of
the five pieces the same time, so the
speed jumps at every through-point by the ratio of the pieces' lengths. (The ratios leave out frames
where the intended speed is below 5 % of the mean: the sine ease starts and ends at rest.)

## 3. Orientation: matrix lerp and Euler lerp against slerp and squad

![orientation]({images["orient"]})

{t["orient"]}

Linearly interpolated matrices are not rotations: the body shrinks (det < 1) between keys.
Euler-angle
lerp keeps det = 1 but turns unevenly. Slerp turns at constant angular velocity within a segment and
jumps at the key; squad is C¹ (no jump at t = 1 s). Matrix and Euler lerp are there as labelled
comparisons only (`matrix_lerp`, `euler_lerp` in `nlpik.motion.orientation`).

### Keys at uneven times

![orientation, uneven keys]({images["uneven"]})

{uneven_table(uneven)}

The same three orientations keyed at 0, 1 and 4 s (`orientation_uneven.csv`; angular velocity in
the world frame by one-sided differences of 1e-6 s at the keys). Squad in its key parameter — the
keys taken as evenly spaced and stretched to their times, as nlpik did before — keeps its tangent
per unit of key parameter, so its angular speed drops at the 1 s key by the ratio of the two
intervals (1 s and 3 s). Squad in time scales each key's inner control points by the intervals
either side (`nlpik.spatial.squad`), so the angular velocity is the same either side of the key;
scipy's `RotationSpline` (a C² cubic in rotation vectors, computed independently) is the reference
it is compared with. Slerp jumps at the key whatever the spacing.

## 4. IK-driven clip: warm against cold starts

![ik]({images["ik"]})

{t["ik"]}

The shipped `reach` clip (configs/motion_reach.toml: 56-DoF floating humanoid, 121 frames at 30 fps,
right hand along a 0.36 × 0.24 m figure-eight with sine ease-in/out, both feet held as 9D poses, the
eyes aimed at the hand). Warm: each frame starts from the previous frame's solution; cold: every
frame
from the start pose (`ik.warm = false`). "ipopt warm_start" also sets IPOPT's `warm_start` option
(barrier
started at μ = 1e-8): with the default barrier (μ = 0.1) IPOPT moves away from the previous frame's
pose
before converging, so its warm frames still jump and its cold frames land on a different posture of
the
redundant figure in most frames. Solve times exclude building the problem and preparing the back end
(once per clip). A jump is max |θₖ − θₖ₋₁| over the joints between consecutive frames.
"""
    (out / "README.md").write_text(text)
