"""The whole ``nlpik run`` command on two workers against the machine's ceiling, as a user times it.

Run from the repository root (about 5 minutes with the defaults):

    python experiments/whole_command/run.py                  # quickstart x 16, 3 rounds
    python experiments/whole_command/run.py --repetitions 2 --rounds 1   # smoke run

Each command is a fresh ``python -m nlpik run configs/quickstart.toml --set
experiment.repetitions=N --out DIR --quiet`` process, timed from its start to its exit: start-up
(imports, config, case expansion), workers, problem builds, the cases, the results tables and
the end-of-run summary.  In each round, interleaved:

- ``serial``: one command, serial executor;
- ``ceiling``: two serial commands started at once, nothing shared but the machine; the wall
  time is until both have exited.  It does twice the cases, so a two-worker command matches it
  when its wall time is half the ceiling's;
- ``process``: one command, ``--executor process --workers 2``;
- ``dask``: one command, ``--scheduler`` a ``dask scheduler`` with ``dask worker --nworkers 2
  --nthreads 1`` started by this script on 127.0.0.1 before the rounds and warmed up by one run.

Share of the ceiling = (cases / wall) / (2 cases / ceiling wall), per round; the median over the
rounds is the figure (targets: process >= 90 %, Dask >= 80 %).  Each command's ``run.json`` gives
the time inside ``run_experiment`` (``wall_time``), so the rest — start-up and what follows the
run — is ``outside``.  Writes ``reports/whole_command/results.json`` (every command) and
``README.md`` (numbers from the JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CONFIG = ROOT / "configs" / "quickstart.toml"
sys.path.insert(0, str(ROOT / "experiments" / "throughput"))
TARGETS = {"process": 0.90, "dask": 0.80}


def command(out: Path, reps: int, *extra: str) -> list[str]:
    """``nlpik run`` of the quickstart with ``reps`` repetitions into ``out``."""
    return [
        sys.executable,
        "-m",
        "nlpik",
        "run",
        str(CONFIG),
        "--set",
        f"experiment.repetitions={reps}",
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def timed(argvs: list[list[str]], outs: list[Path], env: dict | None = None) -> dict:
    """Start every command at once; wall time until all have exited, CPU of each, run.json's
    ``wall_time`` of each."""
    for o in outs:
        shutil.rmtree(o, ignore_errors=True)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen(a, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT, env=env)
        for a in argvs
    ]
    walls, cpus = [], []
    for p in procs:
        _, status, ru = os.wait4(p.pid, 0)
        walls.append(time.perf_counter() - t0)
        cpus.append(ru.ru_utime + ru.ru_stime)
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode:
            raise SystemExit(f"{' '.join(argvs[0])} failed:\n{p.stderr.read().decode()}")
    inside = [json.loads((o / "run.json").read_text())["wall_time"] for o in outs]
    cases = [json.loads((o / "run.json").read_text())["n_cases"] for o in outs]
    return {
        "wall_s": max(walls),
        "walls_s": walls,
        "cpu_s": cpus,
        "inside_s": inside,
        "outside_s": [w - i for w, i in zip(walls, inside, strict=True)],
        "cases": sum(cases),
        "load_before": load,
        "load_after": os.getloadavg()[0],
    }


def round_of(runs: Path, reps: int, address: str, before: Path | None = None) -> dict:
    """One round: serial, ceiling, process, dask (and the last two with the driver's code from
    ``before``/src, if given)."""
    a, b = runs / "a", runs / "b"
    out = {}
    out["serial"] = timed([command(a, reps)], [a])
    out["ceiling"] = timed([command(a, reps), command(b, reps)], [a, b])
    out["process"] = timed([command(a, reps, "--executor", "process", "--workers", "2")], [a])
    out["dask"] = timed([command(a, reps, "--scheduler", address)], [a])
    kinds = ["process", "dask"]
    if before is not None:
        env = {**os.environ, "PYTHONPATH": str(before / "src")}
        proc = ("--executor", "process", "--workers", "2")
        out["process-before"] = timed([command(a, reps, *proc)], [a], env)
        out["dask-before"] = timed([command(a, reps, "--scheduler", address)], [a], env)
        kinds += ["process-before", "dask-before"]
    for k in kinds:
        out[k]["share_of_ceiling"] = (out[k]["cases"] / out[k]["wall_s"]) / (
            out["ceiling"]["cases"] / out["ceiling"]["wall_s"]
        )
    return out


def readme(s: dict) -> str:
    """README.md from the summary ``s``."""
    rounds = s["rounds"]
    med = s["median_share"]
    n = rounds[0]["serial"]["cases"]
    dirty = " (dirty)" if s["git_dirty"] else ""
    lines = [
        "# The whole `nlpik run` command on two workers against the machine's ceiling",
        "",
        f"Command: `{s['command']}`, git {s['git_commit'][:10]}{dirty}"
        f", {s['finished']}; {s['machine']['cpu']}, {s['machine']['nproc']} cores shared with "
        f"other sessions (1-min load before each command in `results.json`: "
        f"{min(r[k]['load_before'] for r in rounds for k in r if isinstance(r[k], dict)):.2f}–"
        f"{max(r[k]['load_before'] for r in rounds for k in r if isinstance(r[k], dict)):.2f}). "
        f"Sweep: `configs/quickstart.toml` × {s['repetitions']} repetitions, {n} cases. "
        "Each command is a fresh process timed from start to exit "
        "(experiments/whole_command/run.py says how).",
        "",
        "| round | serial [s] | ceiling: two serial at once [s] | process, 2 workers [s] | "
        "Dask scheduler, 2 workers [s] | process / ceiling | Dask / ceiling |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for i, r in enumerate(rounds):
        lines.append(
            f"| {i + 1} | {r['serial']['wall_s']:.2f} | {r['ceiling']['wall_s']:.2f} | "
            f"{r['process']['wall_s']:.2f} | {r['dask']['wall_s']:.2f} | "
            f"{100 * r['process']['share_of_ceiling']:.1f} % | "
            f"{100 * r['dask']['share_of_ceiling']:.1f} % |"
        )
    lines += [
        "",
        f"Median over the rounds: process pool **{100 * med['process']:.1f} %** of the ceiling "
        f"(target ≥ 90 %: {'met' if med['process'] >= TARGETS['process'] else 'NOT met'}), "
        f"Dask on a scheduler **{100 * med['dask']:.1f} %** (target ≥ 80 %: "
        f"{'met' if med['dask'] >= TARGETS['dask'] else 'NOT met'}).",
        "",
        *(
            [
                f"With the driver's code of `{s['before']}` (an earlier commit; the Dask workers "
                f"run this commit's code either way), in the same rounds: process pool "
                f"{100 * med['process-before']:.1f} %, Dask {100 * med['dask-before']:.1f} % "
                "(per round in `results.json`).",
                "",
            ]
            if "process-before" in med
            else []
        ),
        "Time outside `run_experiment` (start-up before it, the summary after it), median over "
        "the rounds [s]: "
        + ", ".join(
            f"{k} {statistics.median(x for r in rounds for x in r[k]['outside_s']):.2f}"
            for k in rounds[0]
        )
        + ".",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Start the Dask cluster, run the rounds, write the report."""
    from run import Cluster  # experiments/throughput/run.py: dask scheduler + workers

    from nlpik.experiments import metadata

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repetitions", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "whole_command")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "whole_command")
    ap.add_argument(
        "--before",
        type=Path,
        help="a checkout of an earlier commit: its src/ also drives process and dask each round",
    )
    args = ap.parse_args(argv)
    args.runs.mkdir(parents=True, exist_ok=True)
    cluster = Cluster(2, args.runs / "dask-logs")
    try:
        warm = args.runs / "warm"
        timed([command(warm, 1)], [warm])  # imports, the compiled-code cache
        timed([command(warm, 1, "--scheduler", cluster.address)], [warm])
        rounds = []
        for i in range(args.rounds):
            rounds.append(round_of(args.runs, args.repetitions, cluster.address, args.before))
            r = rounds[-1]
            print(
                f"round {i + 1}: serial {r['serial']['wall_s']:.2f} s, ceiling "
                f"{r['ceiling']['wall_s']:.2f} s, process {r['process']['wall_s']:.2f} s "
                f"({100 * r['process']['share_of_ceiling']:.1f} %), dask "
                f"{r['dask']['wall_s']:.2f} s ({100 * r['dask']['share_of_ceiling']:.1f} %)",
                flush=True,
            )
    finally:
        cluster.close()
    commit, dirty = metadata.git_commit(ROOT)
    s = {
        "command": "python experiments/whole_command/run.py"
        + ("" if args.repetitions == 16 else f" --repetitions {args.repetitions}")
        + ("" if args.rounds == 3 else f" --rounds {args.rounds}"),
        "repetitions": args.repetitions,
        "rounds": rounds,
        "before": None if args.before is None else str(args.before),
        "median_share": {
            k: statistics.median(r[k]["share_of_ceiling"] for r in rounds)
            for k in rounds[0]
            if "share_of_ceiling" in rounds[0][k]
        },
        "git_commit": commit,
        "git_dirty": dirty,
        "finished": metadata.now(),
        "machine": metadata.machine(),
        "versions": metadata.versions(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(s, indent=1, default=str) + "\n")
    (args.out / "README.md").write_text(readme(s))
    print(f"wrote {args.out / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
