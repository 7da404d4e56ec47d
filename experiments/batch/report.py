"""The batch study's report: README.md and figures from results.json (the study's one run).

python experiments/batch/report.py [reports/batch]     # rewrite the report from the data
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TARGETS = {
    "panda_one": 20_000,
    "panda_ratio": 1.8,
    "success": 0.999,
    "humanoid_one": 1500,
    "memory": 2**30,
}


def _reasons(r: dict) -> str:
    failed = {k: v for k, v in r.get("reasons", {}).items() if k != "met"}
    return ", ".join(f"{v} {k}" for k, v in failed.items()) or "none"


def yes(ok: bool) -> str:
    return "yes" if ok else "no"


def _k(x: float) -> str:
    return f"{x:,.0f}"


def _row(rows, **match):
    got = [r for r in rows if all(r[k] == v for k, v in match.items())]
    return got[0] if got else None


def _median(xs: list[float]) -> float:
    xs = sorted(xs)
    k = len(xs) // 2
    return xs[k] if len(xs) % 2 else (xs[k - 1] + xs[k]) / 2


def two_workers(d: dict, n: int) -> dict:
    """The 2-worker figures of the Panda at ``n`` targets: the median of the alternated pairs'
    ratios where the study ran them (else the sweep's one pair)."""
    thr = d["throughput"]
    got = [p for p in d.get("pairs", []) if p["problem"] == "panda" and p["one"]["n"] == n]
    if not got:
        one, two = (
            _row(thr, problem="panda", n=n, workers=1),
            _row(thr, problem="panda", n=n, workers=2),
        )
        got = [{"one": one, "two": two, "ratio": one["wall"] / two["wall"]}]
    ratios = [p["ratio"] for p in got]
    cpu = [2 * p["one"]["cpu"] / p["two"]["cpu"] for p in got]
    loads = [p[w][k] for p in got for w in ("one", "two") for k in ("load_before", "load_after")]
    best = max(got, key=lambda p: p["ratio"])
    halves = [p["one"]["wall"] / max(p["twins"]["walls"]) for p in got if p.get("twins")]
    return {
        "halves": _median(halves) if halves else None,
        "pairs": len(got),
        "ratio": _median(ratios),
        "ratio_min": min(ratios),
        "ratio_max": max(ratios),
        "cpu_ratio": _median(cpu),
        "rate": _median([n / p["two"]["wall"] for p in got]),
        "one_rate": _median([n / p["one"]["wall"] for p in got]),
        "one_cpu_rate": _median([n / p["one"]["cpu"] for p in got]),
        "one_loads": [p["one"][k] for p in got for k in ("load_before", "load_after")],
        "load_min": min(loads),
        "load_max": max(loads),
        "best": best,
    }


def headline(d: dict) -> list[str]:
    thr, mem = d["throughput"], d["memory"]
    n = max(r["n"] for r in thr if r["problem"] == "panda" and r["n"] <= 100_000)
    one = _row(thr, problem="panda", n=n, workers=1)
    two = two_workers(d, n)
    hn = max(r["n"] for r in thr if r["problem"] == "humanoid")
    hum = _row(thr, problem="humanoid", n=hn, workers=1)
    big = max(mem, key=lambda r: r["n"])
    same = d["identity_equal"]["panda"]
    cpu_one = one["n"] / one["cpu"]
    pairs = f"median of {two['pairs']} alternated pairs" if two["pairs"] > 1 else "one pair"
    lines = [
        "| target | measured (wall) | per CPU-second of the batch's processes | load (1 min) "
        "before / after | met (wall) |",
        "|---|---:|---:|---|---|",
        f"| Panda 6D pose, {_k(n)} targets, 1 worker: ≥ 20,000 solves/s | "
        f"{_k(two['one_rate'])} ({pairs}; the sweep's run: {_k(one['solves_per_s'])}) | "
        f"{_k(two['one_cpu_rate'])} (the sweep's: {_k(cpu_one)}) | "
        f"{min(two['one_loads']):.2f} – {max(two['one_loads']):.2f} | "
        f"{yes(two['one_rate'] >= TARGETS['panda_one'])} |",
        f"| the same on 2 workers: ≥ 1.8× | {two['ratio']:.2f}× ({pairs}: "
        f"{two['ratio_min']:.2f}–{two['ratio_max']:.2f}×; {_k(two['rate'])}/s) | "
        f"{two['cpu_ratio']:.2f}× (2 × CPU of 1 worker / CPU of 2) | "
        f"{two['load_min']:.2f} – {two['load_max']:.2f} | "
        f"{yes(two['ratio'] >= TARGETS['panda_ratio'])} |",
        f"| success on recomputed FK: ≥ 99.9 % | {one['success']:.3%} ({one['failed']} of "
        f"{_k(n)} not met: {_reasons(one)}) | | | {yes(one['success'] >= TARGETS['success'])} |",
        f"| identical joints for 1 and 2 workers, blocks 64 and 4096 | "
        f"{', '.join(f'{k}: {v}' for k, v in same.items())} | | | {yes(all(same.values()))} |",
        f"| humanoid, five goals, 1 worker: ≥ 1500 solves/s | {_k(hum['solves_per_s'])} "
        f"({_k(hn)} targets) | {_k(hum['n'] / hum['cpu'])} | {hum['load_before']:.2f} / "
        f"{hum['load_after']:.2f} | {yes(hum['solves_per_s'] >= TARGETS['humanoid_one'])} |",
        f"| {_k(big['n'])} targets streamed to Parquet: driver ≤ 1 GiB | "
        f"{big['driver_peak_rss'] / 2**20:,.0f} MiB | | {big['load_before']:.2f} / "
        f"{big['load_after']:.2f} | {yes(big['driver_peak_rss'] <= TARGETS['memory'])} |",
    ]
    return lines


def reading(d: dict) -> list[str]:
    """What the targets table says, in words, from the data."""
    thr = d["throughput"]
    n = max(r["n"] for r in thr if r["problem"] == "panda" and r["n"] <= 100_000)
    one = _row(thr, problem="panda", n=n, workers=1)
    two = two_workers(d, n)
    many = _row(d["solve_many"], problem="panda", n=n)
    met = two["ratio"] >= TARGETS["panda_ratio"]
    busy = two["load_min"] > 1.5
    text = (
        f"Reading: on {_k(n)} Panda targets two workers solved {two['ratio']:.2f}× as many "
        f"targets per second (wall) as one ({'median of ' if two['pairs'] > 1 else ''}"
        f"{two['pairs']} pair{'s' * (two['pairs'] > 1)}, each a 1-worker run then a 2-worker "
        f"run; load {two['load_min']:.1f}–{two['load_max']:.1f}); by CPU time — what two free "
        f"cores would give — {two['cpu_ratio']:.2f}×. "
    )
    if two["halves"] is not None:
        text += (
            "Two independent 1-worker processes on half the targets each, in the same rounds, "
            f"gave {two['halves']:.2f}× (median): what the machine offered two processes then. "
        )
    if not met and busy:
        text += (
            "With the load above 1.5 throughout, other processes held part of the two cores, "
            "so the wall ratio is below what the CPU times allow and the 1.8× target is not "
            "shown by this run. "
        )
    elif not met:
        text += "The 1.8× target is not met. "
    text += (
        f"One worker solved {one['n'] / one['wall'] / many['solves_per_s']:.1f}× as many targets "
        f"per second as solve_many, and {one['n'] / one['wall'] / many['limit_per_s']:.1f}× the "
        "rate of solve_many's own per-solve times: the batch's starts take fewer iterations "
        f"({one['iterations_mean']:.1f} per target on average) than restarts from the rest pose."
    )
    if one["failed"]:
        text += (
            f" The targets not met ({_reasons(one)}) are reachable (the FK of random joints): "
            "local_minimum is fastpath's rule (five stationary attempts at one objective)."
        )
    return [text, ""]


def pairs_table(d: dict) -> list[str]:
    got = [p for p in d.get("pairs", []) if p["problem"] == "panda"]
    if not got:
        return []
    lines = [
        f"## One worker against two, alternated (Panda, {_k(got[0]['one']['n'])} targets)",
        "",
        "Each round: one worker, two workers, then two independent 1-worker processes at once "
        "on half the targets each (*halves*: forked after the setup, each timing its own run — "
        "what the machine gives two processes that share nothing, the limit of any 2-worker "
        "engine on it at that load).",
        "",
        "| round | 1 worker [solves/s] | 2 workers [solves/s] | 2 / 1 (wall) | 2 × CPU₁ / CPU₂ "
        "| halves: 1 w / slower half (wall) | load (1 w; 2 w; halves) |",
        "|---:|---:|---:|---:|---:|---:|---|",
    ]
    for p in got:
        a, b, t = p["one"], p["two"], p.get("twins")
        halves = f"{a['wall'] / max(t['walls']):.2f}" if t else "—"
        tl = f"; {t['load_before']:.2f}→{t['load_after']:.2f}" if t else ""
        lines.append(
            f"| {p['pair']} | {_k(a['solves_per_s'])} | {_k(b['solves_per_s'])} | "
            f"{a['wall'] / b['wall']:.2f} | {2 * a['cpu'] / b['cpu']:.2f} | {halves} | "
            f"{a['load_before']:.2f}→{a['load_after']:.2f}; "
            f"{b['load_before']:.2f}→{b['load_after']:.2f}{tl} |"
        )
    return [*lines, ""]


def used(r: dict) -> int:
    """The worker processes a row ran on (recorded; in rows without the record, the rule of the
    code that ran them: one per 2048 targets at most)."""
    return r.get("workers_used") or max(1, min(r["workers"], r["n"] // 2048))


def throughput_table(d: dict, problem: str) -> list[str]:
    many = {r["n"]: r for r in d["solve_many"] if r["problem"] == problem}
    lines = [
        "| N | batch, 1 worker [solves/s] | batch, workers = 2 [solves/s] | 2 / 1 "
        "| 2 × CPU₁ / CPU₂ | solve_many [solves/s] | N / Σ solve_many's solve times [solves/s] "
        "| batch success | loads (1 w; 2 w) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for n in sorted({r["n"] for r in d["throughput"] if r["problem"] == problem}):
        a = _row(d["throughput"], problem=problem, n=n, workers=1)
        b = _row(d["throughput"], problem=problem, n=n, workers=2)
        m = many.get(n)
        lines.append(
            f"| {_k(n)} | {_k(a['solves_per_s'])} | {_k(b['solves_per_s'])}"
            f"{' (1 process)' if used(b) < b['workers'] else ''} | "
            f"{b['solves_per_s'] / a['solves_per_s']:.2f} | {2 * a['cpu'] / b['cpu']:.2f} | "
            f"{_k(m['solves_per_s']) if m else '—'} | {_k(m['limit_per_s']) if m else '—'} | "
            f"{a['success']:.4%} | {a['load_before']:.2f}→{a['load_after']:.2f}; "
            f"{b['load_before']:.2f}→{b['load_after']:.2f} |"
        )
    return lines


def figures(d: dict, out: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, problem in zip(axes, ("panda", "humanoid"), strict=True):
        rows = [r for r in d["throughput"] if r["problem"] == problem]
        for w, style in ((1, "o-"), (2, "s-")):
            pts = sorted((r["n"], r["solves_per_s"]) for r in rows if r["workers"] == w)
            label = (
                "solve_batch, 1 worker" if w == 1 else "solve_batch, workers = 2 (1 process < 4096)"
            )
            ax.plot(*zip(*pts, strict=True), style, label=label)
        many = sorted(
            (r["n"], r["solves_per_s"], r["limit_per_s"])
            for r in d["solve_many"]
            if r["problem"] == problem
        )
        if many:
            ax.plot([m[0] for m in many], [m[1] for m in many], "^--", label="solve_many")
            ax.plot(
                [m[0] for m in many],
                [m[2] for m in many],
                "v:",
                label="N / Σ solve_many's solve times",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("targets N")
        ax.set_ylabel("solves per second (wall)")
        ax.set_title(
            {"panda": "Panda, 6D pose", "humanoid": "humanoid, 4 poses + 1 position"}[problem]
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(out / "solves_per_s.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5.5, 4), constrained_layout=True)
    pts = sorted((r["n"], r["driver_peak_rss"] / 2**20) for r in d["memory"])
    ax.plot(*zip(*pts, strict=True), "o-", label="driver peak RSS (nlpik batch, 2 workers)")
    ax.axhline(1024, color="grey", ls="--", label="1 GiB")
    ax.set_xscale("log")
    ax.set_xlabel("targets N (Panda, 6D pose)")
    ax.set_ylabel("MiB")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center left")
    fig.savefig(out / "memory.png", dpi=110)
    plt.close(fig)


def forms(d: dict) -> str:
    """The loop forms the batch rows ran in (sx/mx: the compiled library; vm: CasADi's VM)."""
    got = sorted({str(r.get("form")) for r in d["throughput"] + d["identity"]})
    names = {
        "sx": "the compiled library (sx)",
        "mx": "the compiled library (mx)",
        "vm": "CasADi's VM",
    }
    return " / ".join(names.get(f, f"{f} (not recorded)") for f in got)


def runs(meta: dict) -> list[str]:
    """Where each part's numbers come from: its command, commit, date and load."""
    lines = []
    parts = meta.get("parts") or {"the whole study": meta}  # a run before --part: one part
    for part, r in parts.items():
        dirty = " (with uncommitted changes)" if r.get("git_dirty") else ""
        lines.append(
            f"- {part}: Command: `{r['command']}` at commit `{(r['git_commit'] or '')[:12]}`"
            f"{dirty}, {r['date']}; load average (1, 5, 15 min) "
            f"{', '.join(f'{x:.2f}' for x in r['load_start'])} at the start, "
            f"{', '.join(f'{x:.2f}' for x in r['load_end'])} at the end."
        )
    return [*lines, ""]


def write_report(out: Path) -> None:
    d = json.loads((out / "results.json").read_text())
    meta = d["meta"]
    figures(d, out)
    m = meta["machine"]
    ident = [r for r in d["identity"] if r["problem"] == "panda"]
    same = d["identity_equal"]["panda"]
    lines = [
        "# Batch solve: solves per second against N and workers, and the driver's memory",
        "",
        "`solve_batch` (compiled route: `auto` picks the fast path; starts from the nearest of a "
        "seeded library, then seeded random restarts; at most 64 attempts per target, no time "
        "limit; success judged on FK recomputed from the returned joints) against `solve_many` "
        "(`auto` with its defaults — the fast path from the rest pose with random restarts, a 1 s "
        "budget per target — history off) on the same reachable targets (the FK of seeded random "
        "joints). *N / Σ solve times* is N over the sum of `solve_many`'s own per-solve times: "
        "the compiled path's rate if nothing else cost anything. Wall times exclude the one-off "
        "setup (loading the compiled code, building the start library), reported in "
        "results.json. The machine's two cores are shared with other sessions, so beside each "
        "wall-clock rate stands what the CPU time says: *per CPU-second* is N over the CPU time "
        "of the batch's processes (driver and workers, setup excluded) — the rate of one free "
        "core —, and *2 × CPU₁ / CPU₂* twice the CPU time of the 1-worker run over that of the "
        "2-worker run — the speed-up two free cores would give. "
        "Setup: [experiments/batch](../../experiments/batch/README.md). The fast path's loop ran "
        f"as {forms(d)} in every batch row.",
        "",
        "## Targets of the issue",
        "",
        *headline(d),
        "",
        *reading(d),
        "## Throughput against N",
        "",
        "![solves per second against N](solves_per_s.png)",
        "",
        "### Panda, 6D pose of panda_hand_tcp",
        "",
        *throughput_table(d, "panda"),
        "",
        "### Humanoid, poses of both hands and feet and the head's position",
        "",
        *throughput_table(d, "humanoid"),
        "",
        *pairs_table(d),
        f"## Workers and block sizes (Panda, {_k(ident[0]['n'])} targets)",
        "",
        "| workers | block | solves/s | success | joints identical to 1 worker, block 4096 "
        "| load |",
        "|---:|---:|---:|---:|---|---|",
        *[
            f"| {r['workers']} | {r['block']} | {_k(r['solves_per_s'])} | {r['success']:.4%} | "
            f"{same[str(r['workers']) + 'x' + str(r['block'])]} | "
            f"{r['load_before']:.2f}→{r['load_after']:.2f} |"
            for r in ident
        ],
        "",
        "## Driver memory against N (`nlpik batch panda --random N --workers 2`, streamed)",
        "",
        "![driver memory against N](memory.png)",
        "",
        "| N | driver peak RSS [MiB] | results file [MiB] | solve wall [s] | success | load |",
        "|---:|---:|---:|---:|---:|---|",
        *[
            f"| {_k(r['n'])} | {r['driver_peak_rss'] / 2**20:,.0f} | "
            f"{r['file_bytes'] / 2**20:,.1f} | {r['solve_wall']:.1f} | {r['success']:.4%} | "
            f"{r['load_before']:.2f}→{r['load_after']:.2f} |"
            for r in d["memory"]
        ],
        "",
        *runs(meta),
        f"Machine: {m.get('cpu')}, {m.get('nproc')} cores shared with other sessions (a load "
        "average above about 1 means other processes shared the two cores). Raw data: "
        "[results.json](results.json) (every measurement, with the load average before and after "
        "it).",
        "",
    ]
    (out / "README.md").write_text("\n".join(lines))


if __name__ == "__main__":
    write_report(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "reports" / "batch")
