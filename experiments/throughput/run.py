"""Experiment throughput: one sweep on each executor, timed, with the machine's load beside it.

Run from the repository root (a few minutes; ``--quick`` about one):

    python experiments/throughput/run.py              # quickstart x 4, 3 interleaved rounds
    python experiments/throughput/run.py --quick      # quickstart x 1, one round (smoke run)
    python experiments/throughput/run.py --repeat 5
    python experiments/throughput/run.py --repetitions 16 --out reports/throughput/x16  # 4x longer

The sweep is the embedded quickstart config (``configs/quickstart.toml``: IPOPT, NLopt SLSQP,
Zhao & Badler's method and damped least squares on chain-7 and the humanoid) with 4 repetitions,
256 cases.  It runs it with ``serial``, ``process`` on 1 and 2 workers, ``dask`` on a scheduler
with two single-threaded workers (``dask scheduler`` and ``dask worker --nworkers 2 --nthreads 1``
started here on 127.0.0.1 before the rounds and warmed up by one small run, as a cluster would
be), ``dask`` with the LocalCluster it makes itself (start-up included) and, as the ceiling,
the serial sweep in two processes at once, each into a fresh directory under
``runs/throughput/``, in interleaved rounds; the median round is reported.

For each run it records what the machine was doing: the 1-minute load average before and after,
the CPU time of every core over the run from /proc/stat minus the CPU time of the processes of
the run (this one, its workers, the Dask scheduler and workers), i.e. what other processes
took, and the per-case CPU time over wall time in the workers (``executor_stats`` of run.json).
It writes ``reports/throughput/results.md``, ``results.json`` (everything) and ``rounds.csv``
(one row per run).
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from report import PAIR, markdown

from nlpik.experiments import metadata
from nlpik.experiments.columns import TIMING_COLUMNS
from nlpik.experiments.config import load_config
from nlpik.experiments.dask_worker import config_environ
from nlpik.experiments.runner import run_experiment

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CONFIG = ROOT / "configs" / "quickstart.toml"
#: (label, executor, workers, on the scheduler started here)
VARIANTS = (
    ("serial", "serial", 1, False),
    ("process-1", "process", 1, False),
    ("process-2", "process", 2, False),
    ("dask-2", "dask", 2, True),
    ("dask-local-2", "dask", 2, False),
    (PAIR, PAIR, 2, False),
)


def _cpu_self_children() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _busy_core_seconds() -> float:
    """CPU time all cores spent busy since boot [s] (/proc/stat; 0 where there is none)."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return 0.0
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


class Cluster:
    """``dask scheduler`` and ``dask worker --nworkers N --nthreads 1`` on 127.0.0.1."""

    def __init__(self, workers: int, log_dir: Path) -> None:
        """Start them and wait until ``workers`` workers are connected."""
        import psutil
        from distributed import Client

        bin_dir = Path(sys.executable).parent
        dask = str(bin_dir / "dask") if (bin_dir / "dask").exists() else "dask"
        log_dir.mkdir(parents=True, exist_ok=True)
        self.address = "tcp://127.0.0.1:8791"
        env = {**os.environ, **config_environ()}  # the settings docs/dask.md gives for nlpik
        common = ["--dashboard-address", "127.0.0.1:0"]
        self.procs = [
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", "8791", *common],
                stdout=subprocess.DEVNULL,
                stderr=open(log_dir / "scheduler.log", "w"),
                env=env,
            )
        ]
        time.sleep(1.0)
        self.procs.append(
            subprocess.Popen(
                [
                    dask,
                    "worker",
                    self.address,
                    "--nworkers",
                    str(workers),
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    *common,
                ],
                stdout=subprocess.DEVNULL,
                stderr=open(log_dir / "workers.log", "w"),
                env=env,
            )
        )
        self.ps = [psutil.Process(p.pid) for p in self.procs]
        with Client(self.address, timeout="60s") as client:
            client.wait_for_workers(workers, timeout=120)

    def cpu(self) -> float:
        """CPU time [s] of the scheduler, the nannies and the worker processes so far."""
        total = 0.0
        for p in self.ps:
            for q in [p, *p.children(recursive=True)]:
                try:
                    t = q.cpu_times()
                    total += t.user + t.system
                except Exception:  # noqa: BLE001 - a process that just ended
                    pass
        return total

    def close(self) -> None:
        """Stop the workers, then the scheduler."""
        for p in reversed(self.procs):
            p.terminate()
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()


def run_variant(
    config, label: str, executor: str, workers: int, cluster: Cluster | None, out_root: Path
) -> dict:
    """One timed run of the sweep on one executor, with the load it saw.

    The objects of the study's earlier runs are frozen meanwhile: as in a fresh process, no
    executor's garbage collector (nor a forked child's) walks them.
    """
    gc.collect()
    gc.freeze()
    try:
        return _run_variant(config, label, executor, workers, cluster, out_root)
    finally:
        gc.unfreeze()


def _run_variant(
    config, label: str, executor: str, workers: int, cluster: Cluster | None, out_root: Path
) -> dict:
    """:func:`run_variant` without the freeze."""
    out = out_root / label
    shutil.rmtree(out, ignore_errors=True)
    load0 = os.getloadavg()[0]
    ours0, busy0 = _cpu_self_children(), _busy_core_seconds()
    cl0 = cluster.cpu() if cluster else 0.0
    t0 = time.perf_counter()
    if executor == PAIR:
        df, stats = run_pair(config, out)
        first = float("nan")
    else:
        res = run_experiment(
            config,
            out,
            executor=executor,
            workers=workers,
            progress=False,
            scheduler=cluster.address if cluster else None,
        )
        df, first = res.results, res.first_result
    wall = time.perf_counter() - t0
    ours = _cpu_self_children() - ours0 + ((cluster.cpu() - cl0) if cluster else 0.0)
    busy = _busy_core_seconds() - busy0
    if executor != PAIR:  # read after the clock stopped
        stats = json.loads((out / "run.json").read_text()).get("executor_stats", {})
    ncores = os.cpu_count() or 1
    return {
        "label": label,
        "executor": executor,
        "workers": workers,
        "cases": len(df),
        "wall_s": wall,
        "cases_per_s": len(df) / wall,
        "first_result_s": first,
        "solve_time_sum_s": float(df.solve_time.sum()),
        "success_rate": float(df.success.mean()),
        "statuses": df.status.value_counts().to_dict(),
        "run_cpu_s": ours,  # this process, its children and the Dask cluster's processes
        "machine_busy_s": busy,
        "others_cpu_s": max(0.0, busy - ours) if busy else float("nan"),
        "others_cores": max(0.0, busy - ours) / wall if busy else float("nan"),
        "idle_cores": max(0.0, ncores - busy / wall) if busy else float("nan"),
        "case_wall_s": stats.get("case_wall_s", float("nan")),
        "case_cpu_s": stats.get("case_cpu_s", float("nan")),
        "case_cpu_share": stats.get("case_cpu_share", float("nan")),
        "median_case_wall_ms": 1e3 * stats.get("median_case_wall_s", float("nan")),
        "tasks": stats.get("tasks"),
        "load_before": load0,
        "load_after": os.getloadavg()[0],
        "results": df.drop(columns=list(TIMING_COLUMNS)),
    }


def _serial_child(config, out: Path) -> None:
    run_experiment(config, out, executor="serial", progress=False)


def run_pair(config, out: Path):
    """The sweep run serially in two processes at once (into ``out``/a and ``out``/b): the rows
    of both, and their case times summed as one executor's."""
    import multiprocessing as mp

    import pandas as pd

    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_serial_child, args=(config, out / n)) for n in "ab"]
    for pr in procs:
        pr.start()
    for pr in procs:
        pr.join()
        if pr.exitcode != 0:
            raise RuntimeError(f"a serial sweep of the pair ended with exit code {pr.exitcode}")
    both = [json.loads((out / n / "run.json").read_text())["executor_stats"] for n in "ab"]
    wall, cpu = sum(s["case_wall_s"] for s in both), sum(s["case_cpu_s"] for s in both)
    stats = {
        "case_wall_s": wall,
        "case_cpu_s": cpu,
        "case_cpu_share": cpu / wall,
        "median_case_wall_s": sum(s["median_case_wall_s"] for s in both) / 2,
    }
    df = pd.concat([pd.read_parquet(out / n / "results.parquet") for n in "ab"], ignore_index=True)
    return df, stats


def _copies(df, n: int) -> list:
    """The sweep's result tables in ``df``: itself, or each n-row copy (the pair's two sweeps)."""
    return [df.iloc[i : i + n].reset_index(drop=True) for i in range(0, len(df), n)]


def same_results(a, b) -> bool:
    """Equal result tables, timing and worker columns aside."""
    cols = [c for c in a.columns if c != "q"]
    return a[cols].equals(b[cols]) and all(
        list(x) == list(y) for x, y in zip(a.q, b.q, strict=True)
    )


def _shown(path: Path) -> str:
    """``path`` relative to the repository where it is inside it."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    """Run the rounds and write the report."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="quickstart x 1, one round")
    ap.add_argument("--repeat", type=int, default=None, help="interleaved rounds (default 3)")
    ap.add_argument(
        "--repetitions",
        type=int,
        default=4,
        help="repetitions of the quickstart in the sweep (default 4: 256 cases)",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "throughput", help="report dir")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "throughput", help="run dirs")
    ap.add_argument(
        "--report-only", action="store_true", help="rewrite results.md from results.json"
    )
    args = ap.parse_args(argv)
    if args.report_only:
        data = json.loads((args.out / "results.json").read_text())
        meta = {k: v for k, v in data.items() if k != "runs"} | {"rewritten": metadata.now()}
        (args.out / "results.md").write_text(markdown(data["runs"], meta))
        return 0
    if args.repetitions < 1:
        ap.error(f"--repetitions must be at least 1; got {args.repetitions}")
    reps = 1 if args.quick else args.repetitions
    config = load_config(CONFIG, [f"experiment.repetitions={reps}"])
    rounds = args.repeat or (1 if args.quick else 3)
    commit, dirty = metadata.git_commit()
    cluster = Cluster(2, args.runs / "cluster-logs")
    try:  # warm the scheduler's workers up (imports, first problem builds) as a cluster in use is
        warm = load_config(CONFIG, ["goal_sets.0.targets=1", "goal_sets.1.targets=1"])
        run_experiment(
            warm, args.runs / "warm-up", executor="dask", scheduler=cluster.address, progress=False
        )
        # and this process (imports, first builds), where serial runs and the pool forks from
        run_experiment(warm, args.runs / "warm-up-serial", executor="serial", progress=False)
        runs: dict[str, list[dict]] = {v[0]: [] for v in VARIANTS}
        for k in range(rounds):
            for label, executor, workers, on_cluster in VARIANTS:
                r = run_variant(
                    config, label, executor, workers, cluster if on_cluster else None, args.runs
                )
                runs[label].append(r)
                print(
                    f"round {k + 1}/{rounds} {label}: {r['cases']} cases in {r['wall_s']:.2f} s, "
                    f"others used {r['others_cores']:.2f} cores, load {r['load_after']:.2f}",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        cluster.close()
    everything = [r for rs in runs.values() for r in rs]
    first = everything[0]["results"]
    identical = all(
        same_results(first, part)
        for r in everything[1:]
        for part in _copies(r["results"], len(first))
    )
    meta = {
        "date": metadata.now(),
        "versions": metadata.versions(),
        "machine": metadata.machine(),
        "git_commit": commit,
        "git_dirty": dirty,
        "identical": identical,
        "rounds": rounds,
        "command": "python experiments/throughput/run.py"
        + (" --quick" if args.quick else "")
        + (f" --repeat {args.repeat}" if args.repeat else "")
        + (f" --repetitions {reps}" if not args.quick and reps != 4 else "")
        + (f" --out {_shown(args.out)}" if args.out != ROOT / "reports" / "throughput" else ""),
        "sweep": f"configs/quickstart.toml with experiment.repetitions={reps}",
    }
    clean = [{k: v for k, v in r.items() if k != "results"} for r in everything]
    for r, c in zip(everything, clean, strict=True):
        c["round"] = runs[r["label"]].index(r) + 1
    text = markdown(clean, meta)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.md").write_text(text)
    (args.out / "results.json").write_text(json.dumps({**meta, "runs": clean}, indent=2) + "\n")
    cols = [
        "round",
        "label",
        "executor",
        "workers",
        "cases",
        "wall_s",
        "cases_per_s",
        "first_result_s",
        "run_cpu_s",
        "machine_busy_s",
        "others_cpu_s",
        "others_cores",
        "idle_cores",
        "case_wall_s",
        "case_cpu_s",
        "case_cpu_share",
        "median_case_wall_ms",
        "tasks",
        "load_before",
        "load_after",
        "success_rate",
    ]
    with open(args.out / "rounds.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        order = [v[0] for v in VARIANTS]
        w.writerows(sorted(clean, key=lambda c: (c["round"], order.index(c["label"]))))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
