"""Forward-kinematics throughput: configurations per second, single and batched, per call path.

Run from the repository root:

    python experiments/fk_throughput/run.py            # full run, about a minute
    python experiments/fk_throughput/run.py --quick    # smoke run: small figures, short timings

Writes ``reports/fk_throughput/results.md`` and ``results.json`` (with library versions, CPU and
load average) and prints the Markdown.  Every time is the median over ``--repeat`` timing runs
of ``timeit``; each run loops the call enough times to take about ``--target`` seconds.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import BufferedFunction
from nlpik.figure.io import load_figure
from nlpik.kinematics.fk import Kinematics

FIGURES = ("chain-7", "humanoid", "humanoid-hands", "chain-1000")
ROOT = Path(__file__).resolve().parents[2]


def per_call(fn, repeat: int, target: float) -> dict:
    """Median, min and max seconds per call of ``fn()`` over ``repeat`` timeit runs."""
    fn()  # warm up (first-call allocations, thread pools)
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-7)
    number = max(1, int(target / one))
    runs = [t / number for t in timeit.repeat(fn, number=number, repeat=repeat)]
    return {
        "median_s": statistics.median(runs),
        "min_s": min(runs),
        "max_s": max(runs),
        "number": number,
        "repeat": repeat,
    }


def raw_buffer(fn: ca.Function, q: np.ndarray):
    """The bare ``Function.buffer()`` evaluation with numpy arrays bound once (no copies, no
    reshape)."""
    buf, ev = fn.buffer()
    arg = np.ascontiguousarray(q, dtype=float)
    res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
    buf.set_arg(0, memoryview(arg))
    for i, r in enumerate(res):
        buf.set_res(i, memoryview(r))
    return ev, res, (buf, arg)  # keep buf and arg alive as long as ev is used


def build_time(figure, repeat: int) -> dict:
    """Seconds to construct the symbolic FK and its Functions, ``Kinematics(figure)``."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        Kinematics(figure)
        runs.append(time.perf_counter() - t0)
    return {
        "median_s": statistics.median(runs),
        "min_s": min(runs),
        "max_s": max(runs),
        "repeat": repeat,
    }


def measure_figure(
    name: str, n_batch: int, repeat: int, target: float, jit: bool, seed: int
) -> dict:
    figure = load_figure(name)
    rng = np.random.default_rng(seed)
    q = figure.random_q(rng)
    Q = figure.random_q(rng, n=n_batch)
    row: dict = {
        "figure": name,
        "dof": figure.dof,
        "joints": len(figure.joints),
        "sites": len(figure.sites),
        "seed": seed,
        "batch_n": n_batch,
    }
    row["build"] = build_time(figure, repeat=3 if figure.dof >= 500 else repeat)
    kin = Kinematics(figure)
    fn = kin.sites_fn
    reference = fn(q)[0].full()

    single = {
        "plain Function call (DM in/out, .full())": lambda: [o.full() for o in fn(q)],
        "Kinematics.sites(q)": lambda: kin.sites(q),
    }
    buffered = BufferedFunction(fn)
    single["BufferedFunction"] = lambda: buffered(q)
    alive = []  # buffers and bound arrays the raw evaluations need
    raw_eval, *keep = raw_buffer(fn, q)
    alive.append(keep)
    single["raw buffer() eval"] = raw_eval
    errors = {"BufferedFunction": float(np.abs(buffered(q)[0] - reference).max())}
    row["jit"] = {"attempted": jit}
    if jit:
        t0 = time.perf_counter()
        try:
            fast = BufferedFunction(fn, jit=True)
        except Exception as exc:  # recorded, not hidden: the table shows the failure
            row["jit"].update(
                ok=False,
                error=f"{type(exc).__name__}: {exc}"[:2000],
                seconds=time.perf_counter() - t0,
            )
        else:
            row["jit"].update(ok=True, compile_s=time.perf_counter() - t0)
            single["BufferedFunction jit=True"] = lambda: fast(q)
            raw_jit, *keep = raw_buffer(fast.fn, q)
            alive.append(keep)
            single["raw buffer() eval, jit"] = raw_jit
            errors["BufferedFunction jit=True"] = float(np.abs(fast(q)[0] - reference).max())
    row["max_abs_diff_vs_plain"] = errors
    row["single"] = {k: per_call(f, repeat, target) for k, f in single.items()}
    alive.clear()

    QT = Q.T.copy()
    t0 = time.perf_counter()
    mapped = fn.map(n_batch, "thread", 2)
    serial = fn.map(n_batch, "serial")
    row["map_build_s"] = time.perf_counter() - t0
    batched = {
        f"Kinematics.sites(Q), N={n_batch}": lambda: kin.sites(Q),
        f"sites_fn.map(N, 'thread', 2), N={n_batch}": lambda: [o.full() for o in mapped(QT)],
        f"sites_fn.map(N, 'serial'), N={n_batch}": lambda: [o.full() for o in serial(QT)],
    }
    row["batched"] = {k: per_call(f, repeat, target) for k, f in batched.items()}
    return row


def machine_info() -> dict:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def first_line(cmd: list[str]) -> str:
        try:
            return subprocess.run(
                cmd, capture_output=True, text=True, timeout=10, cwd=ROOT
            ).stdout.splitlines()[0]
        except (OSError, IndexError, subprocess.SubprocessError):
            return "unknown"

    return {
        "date_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S"),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu_model": model,
        "nproc": os.cpu_count(),
        "cpus_available": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "jit_compiler": first_line(["cc", "--version"]),
        "nlpik_commit": first_line(["git", "rev-parse", "--short", "HEAD"]),
    }


def rate(m: dict, per: int = 1) -> str:
    """``configs/s (µs per call)`` from a timing."""
    t = m["median_s"]
    return f"{per / t:,.0f} ({t * 1e6:,.1f} µs)"


def to_markdown(doc: dict) -> str:
    m, rows = doc["machine"], doc["rows"]
    out = [
        "# FK throughput",
        "",
        "Configurations per second, median over repeated `timeit` runs (µs per call in brackets).",
        f"Produced by `python experiments/fk_throughput/run.py{doc['argv']}` at nlpik "
        f"{m['nlpik_commit']}.",
        "",
        "| machine | |",
        "|---|---|",
    ]
    for k in (
        "date_utc",
        "python",
        "casadi",
        "numpy",
        "platform",
        "cpu_model",
        "nproc",
        "cpus_available",
        "jit_compiler",
    ):
        out.append(f"| {k} | {m[k]} |")
    out.append(
        f"| load average (1 min) before / after | {doc['load_before'][0]:.2f} / "
        f"{doc['load_after'][0]:.2f} |"
    )
    out.append(
        f"| timing | median of {doc['repeat']} runs of ~{doc['target']} s each; total "
        f"{doc['total_s']:.0f} s |"
    )
    out += [
        "",
        "## Build: symbolic FK and JIT compilation",
        "",
        "| figure | DoF | joints | sites | `Kinematics(fig)` [ms] | JIT compile (shell, -O2) [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        j = r["jit"]
        jit = (
            "not tried"
            if not j["attempted"]
            else f"{j['compile_s']:.2f}"
            if j["ok"]
            else f"FAILED after {j['seconds']:.1f} s"
        )
        out.append(
            f"| {r['figure']} | {r['dof']} | {r['joints']} | {r['sites']} | "
            f"{r['build']['median_s'] * 1e3:,.1f} | {jit} |"
        )
    keys = list(dict.fromkeys(k for r in rows for k in r["single"]))
    out += [
        "",
        "## Single configuration: configs/s (µs per call)",
        "",
        "| figure | " + " | ".join(keys) + " |",
        "|---|" + "---:|" * len(keys),
    ]
    for r in rows:
        out.append(
            f"| {r['figure']} | "
            + " | ".join(rate(r["single"][k]) if k in r["single"] else "—" for k in keys)
            + " |"
        )
    bkeys = list(dict.fromkeys(k for r in rows for k in r["batched"]))
    out += [
        "",
        "## Batched: configs/s (ms per batch)",
        "",
        "| figure | " + " | ".join(bkeys) + " |",
        "|---|" + "---:|" * len(bkeys),
    ]
    for r in rows:
        cells = []
        for k in bkeys:
            t = r["batched"][k]["median_s"]
            cells.append(f"{r['batch_n'] / t:,.0f} ({t * 1e3:,.2f} ms)")
        out.append(f"| {r['figure']} | " + " | ".join(cells) + " |")
    fails = [r for r in rows if r["jit"]["attempted"] and not r["jit"]["ok"]]
    if fails:
        out += ["", "## JIT failures", ""]
        out += [f"- {r['figure']}: `{r['jit']['error'][:500]}`" for r in fails]
    out += [
        "",
        "Checks: the buffered and JIT outputs equal the plain call's to within "
        f"{max(max(r['max_abs_diff_vs_plain'].values()) for r in rows):.1e} m on a random "
        "configuration.",
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--figures", default=",".join(FIGURES), help="comma-separated figure names")
    ap.add_argument("--batch", type=int, default=1000, help="batch size N (default 1000)")
    ap.add_argument(
        "--repeat", type=int, default=7, help="timing runs per measurement (median reported)"
    )
    ap.add_argument("--target", type=float, default=0.1, help="seconds per timing run")
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT-compiled path")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random configurations")
    ap.add_argument(
        "--quick", action="store_true", help="smoke run: chain-7 and humanoid, short timings"
    )
    ap.add_argument(
        "--out", type=Path, default=ROOT / "reports" / "fk_throughput", help="output directory"
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.figures, args.repeat, args.target, args.batch = "chain-7,humanoid", 3, 0.02, 200
    t_start = time.perf_counter()
    load_before = os.getloadavg()
    rows = []
    for name in [s.strip() for s in args.figures.split(",") if s.strip()]:
        print(f"measuring {name} ...", file=sys.stderr, flush=True)
        rows.append(
            measure_figure(name, args.batch, args.repeat, args.target, not args.no_jit, args.seed)
        )
    shown = " ".join(argv if argv is not None else sys.argv[1:])
    doc = {
        "machine": machine_info(),
        "load_before": load_before,
        "load_after": os.getloadavg(),
        "repeat": args.repeat,
        "target": args.target,
        "total_s": time.perf_counter() - t_start,
        "argv": f" {shown}" if shown else "",
        "rows": rows,
    }
    md = to_markdown(doc)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    (args.out / "results.md").write_text(md)
    print(md)
    print(f"wrote {args.out / 'results.md'} and results.json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
