"""Batch throughput: solves/s of solve_batch against N and workers, beside solve_many and the
sum of its per-solve times, and the driver's memory against N (streamed to Parquet).

Run from the repository root:

    python experiments/batch/run.py                  # the whole study, about 12 minutes
    python experiments/batch/run.py --part panda     # one part (panda, humanoid, memory): the
                                                     # rest of results.json is kept
    python experiments/batch/run.py --quick          # N up to 10^3, a few seconds of timing

Every number of a part comes from one run of it; the load average is recorded before and after
each measurement.  Writes reports/batch/README.md, results.json (every measurement, with each
part's commit, date and load) and the figures.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nlpik.batch import compiled, solve_batch
from nlpik.batch import table as tb
from nlpik.experiments import metadata
from nlpik.figure import builtin_figure
from nlpik.goals import random_reachable_goals
from nlpik.problem.builder import build_problem
from nlpik.solvers import solve_many

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = {
    "panda": ("panda", ["pose:panda_hand_tcp"]),
    "humanoid": (
        "humanoid",
        [
            "pose:left_hand",
            "pose:right_hand",
            "pose:left_foot",
            "pose:right_foot",
            "position:head_top",
        ],
    ),
}
#: N per problem: the batch's sweep and the largest N solve_many runs (its time grows as N).
FULL = {
    "panda": ([100, 1000, 10_000, 100_000, 1_000_000], 100_000),
    "humanoid": ([100, 1000, 10_000], 10_000),
}
QUICK = {"panda": ([100, 1000], 1000), "humanoid": ([100], 100)}
SEED = 2024
PARTS = ("panda", "humanoid", "memory")
#: 1-worker / 2-worker pairs of the Panda at 10^5 targets, run alternately: the median ratio.
PAIRS = 5


def load() -> float:
    return os.getloadavg()[0]


def targets(name: str, n: int):
    fig_name, template = PROBLEMS[name]
    fig = builtin_figure(fig_name)
    problem = build_problem(fig, random_reachable_goals(fig, template, 0)[0])
    slots = tb.template_slots(template)
    P, faults = tb.to_parameters(problem, slots, tb.reachable_columns(fig, problem, slots, n, SEED))
    assert not faults
    return problem, P


def run_batch(problem, P, workers: int, block: int = 4096) -> tuple[dict, np.ndarray]:
    l0 = load()
    res = solve_batch(problem, P, workers=workers, block=block)
    m = res.meta
    return {
        "n": len(P),
        "workers": workers,
        "block": block,
        "wall": m["wall_time"],
        "setup": m["setup_time"],
        "solves_per_s": len(P) / m["wall_time"],
        "success": float(res.success.mean()),
        "failed": int((~res.success).sum()),
        "iterations_mean": float(res.iterations.mean()),
        "attempts_mean": float(res.attempts.mean()),
        "attempts_max": int(res.attempts.max()),
        "time_sum": float(res.time.sum()),
        "cpu": m["run_cpu"],  # the driver's and its workers', setup excluded
        "form": m["form"],  # the loop's: sx/mx compiled, vm CasADi's VM
        "workers_used": m["workers_used"],  # fewer than asked for a small batch
        "reasons": {
            str(k): int(v) for k, v in zip(*np.unique(res.reason, return_counts=True), strict=True)
        },
        "load_before": l0,
        "load_after": load(),
    }, res.q


def run_many(problem, P) -> dict:
    l0 = load()
    t0 = time.perf_counter()
    c0 = time.process_time()
    rs = solve_many(problem, list(P), "auto", {"history": False})
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    per = np.array([r.solve_time for r in rs])
    return {
        "n": len(P),
        "wall": wall,
        "solves_per_s": len(P) / wall,
        "cpu": cpu,
        "solve_time_sum": float(per.sum()),
        "limit_per_s": len(P) / float(per.sum()),
        "solve_time_median": float(np.median(per)),
        "success": float(np.mean([r.success for r in rs])),
        "load_before": l0,
        "load_after": load(),
    }


def memory(n: int, workers: int) -> dict:
    """``nlpik batch`` of n Panda targets in a fresh process: its own peak RSS and its time."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.parquet"
        code = (
            "import sys\nfrom nlpik.cli import main\n"
            f"c = main(['batch', 'panda', '--goals-template', 'pose:panda_hand_tcp', '--random', "
            f"'{n}', '--seed', '{SEED}', '--out', {str(out)!r}, '--workers', '{workers}', "
            "'--quiet', '--json'])\n"
            # VmHWM: this process's own peak (ru_maxrss keeps the study's, from before exec)
            "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0]\n"
            "print('RSS', hwm.split()[1], c, file=sys.stderr)"
        )
        l0 = load()
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        rss = int(p.stderr.split("RSS")[-1].split()[0]) * 1024
        summary = json.loads(p.stdout)
        size = out.stat().st_size
    return {
        "n": n,
        "workers": workers,
        "driver_peak_rss": rss,
        "command_wall": wall,
        "solve_wall": summary["wall_time"],
        "success": summary["success_rate"],
        "file_bytes": size,
        "load_before": l0,
        "load_after": load(),
    }


def _half(problem, P, lo: int, hi: int, conn) -> None:
    res = solve_batch(problem, P[lo:hi], workers=1, index=np.arange(lo, hi))
    conn.send((res.meta["wall_time"], res.meta["run_cpu"]))
    conn.close()
    os._exit(0)


def twins(problem, P) -> dict:
    """Two independent 1-worker processes at once, each on half the targets (forked after the
    setup, each timing its own run): what the machine gives two processes that share nothing —
    the limit of any 2-worker engine here."""
    ctx = mp.get_context("fork")
    half, l0 = len(P) // 2, load()
    procs, conns = [], []
    for lo, hi in ((0, half), (half, len(P))):
        a, b = ctx.Pipe(duplex=False)
        procs.append(ctx.Process(target=_half, args=(problem, P, lo, hi, b)))
        conns.append(a)
    for p in procs:
        p.start()
    got = [c.recv() for c in conns]
    for p in procs:
        p.join()
    return {
        "walls": [w for w, _ in got],
        "cpus": [c for _, c in got],
        "load_before": l0,
        "load_after": load(),
    }


def pairs(problem, P, count: int) -> list[dict]:
    """``count`` rounds of a 1-worker run, a 2-worker run and two independent 1-worker processes
    on half the targets each (:func:`twins`), one after the other (the load moves less within a
    round than across the study)."""
    out = []
    for k in range(count):
        one, _ = run_batch(problem, P, 1)
        two, _ = run_batch(problem, P, 2)
        twin = twins(problem, P)
        out.append(
            {
                "pair": k,
                "one": one,
                "two": two,
                "twins": twin,
                "ratio": one["wall"] / two["wall"],
                "twins_ratio": one["wall"] / max(twin["walls"]),
            }
        )
        print("pair", k, f"{out[-1]['ratio']:.3f} twins {out[-1]['twins_ratio']:.3f}", flush=True)
    return out


def problem_part(name: str, quick: bool) -> dict:
    """Throughput against N and workers, solve_many, the identity rows (and the Panda's pairs)."""
    ns, many_max = (QUICK if quick else FULL)[name]
    out: dict = {"throughput": [], "solve_many": [], "identity": [], "pairs": []}
    problem, P = targets(name, max(ns))
    # load the compiled code (a batch this large waits for its build): setup, not throughput
    solve_batch(problem, P[: compiled.WAIT_FROM])
    for n in ns:
        for w in (1, 2):
            row, _ = run_batch(problem, P[:n], w)
            out["throughput"].append({"problem": name, **row})
            print(name, row, flush=True)
        if n <= many_max:
            row = run_many(problem, P[:n])
            out["solve_many"].append({"problem": name, **row})
            print(name, "solve_many", row, flush=True)
    n = 1000 if quick else min(100_000, max(ns))
    if name == "panda":
        out["pairs"] = [
            {"problem": name, **r} for r in pairs(problem, P[:n], 2 if quick else PAIRS)
        ]
    qs = {}
    for w in (1, 2):
        for block in (64, 4096):
            row, qs[w, block] = run_batch(problem, P[:n], w, block)
            out["identity"].append({"problem": name, **row})
    ref = qs[1, 4096]
    out["identity_equal"] = {
        name: {f"{w}x{b}": bool(np.array_equal(q, ref)) for (w, b), q in qs.items()}
    }
    return out


def memory_part(quick: bool) -> dict:
    rows = []
    for n in [1000] if quick else [10_000, 100_000, 1_000_000]:
        rows.append(memory(n, 2))
        print("memory", rows[-1], flush=True)
    return {"memory": rows}


def merge(old: dict, part: str, new: dict) -> dict:
    """``old`` results with ``part``'s measurements replaced by ``new``."""
    d = dict(old)
    for key in ("throughput", "solve_many", "identity", "pairs"):
        kept = [r for r in d.get(key, []) if r.get("problem") != part]
        d[key] = kept + new.get(key, [])
    if part == "memory":
        d["memory"] = new["memory"]
    d.setdefault("memory", [])
    d["identity_equal"] = {**d.get("identity_equal", {}), **new.get("identity_equal", {})}
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--part", choices=PARTS, action="append", help="run only this part")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "batch")
    args = ap.parse_args(argv)
    commit, dirty = metadata.git_commit(ROOT)
    path = args.out / "results.json"
    d = json.loads(path.read_text()) if args.part and path.exists() else {}
    if "parts" not in d.get("meta", {}):
        d = {}  # an older run of the whole study at once: replaced, not merged
    meta = d.get("meta", {})
    meta.update(machine=metadata.machine(), versions=metadata.versions())
    meta.setdefault("parts", {})
    for part in args.part or PARTS:
        run = {
            "command": metadata.command_line(),
            "git_commit": commit,
            "git_dirty": dirty,
            "date": metadata.now(),
            "load_start": list(os.getloadavg()),
        }
        new = memory_part(args.quick) if part == "memory" else problem_part(part, args.quick)
        run["load_end"] = list(os.getloadavg())
        run["self_peak_rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        meta["parts"][part] = run
        d = merge(d, part, new)
        d["meta"] = meta
        args.out.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".json.tmp")  # each part kept as soon as it is done, whole
        tmp.write_text(json.dumps(d, indent=2) + "\n")
        os.replace(tmp, path)
    missing = [p for p in PARTS if p not in meta["parts"]]
    if missing:
        print(f"results.json lacks the parts {missing}: the report waits for them")
        return 0
    from report import write_report  # experiments/batch/report.py

    write_report(args.out)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    sys.exit(main())
