"""The planted bugs of issue 21's list, each put into a copy of the code one at a time, with the
tests that should catch it run against that copy; the code is restored after each (the copy is a
``git archive`` of HEAD in a temporary folder, so the worktree is never touched).

Run from the repository root (a few minutes; targeted tests, no study):

    python experiments/planted_bugs/run.py          # every bug
    python experiments/planted_bugs/run.py 0 3      # bugs 0 and 3 only (not written to reports/)

Each bug: (what it is, file, the text replaced, what replaces it, the tests run).  A bug is
*caught* when at least one of its tests fails.  Writes ``reports/planted_bugs/results.json``
(every run: the failing tests, pytest's last line) and ``README.md`` (the table, from the JSON).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "reports" / "planted_bugs"
#: The fast path's certificate and verdict tests (the fast engineer's).
T_CERT = ["tests/solvers/test_certificate.py", "tests/solvers/test_fastpath_verdicts.py"]
#: (what, file, text replaced, replacement, tests)
BUGS = [
    (
        "chord 2 sin(tau/2) -> 2 sin tau",
        "src/nlpik/goals/verdict.py",
        "return 2 * ca.sin(ca.fmin(angle, math.pi) / 2)",
        "return 2 * ca.sin(ca.fmin(angle, math.pi))",
        T_CERT,
    ),
    (
        "pose certificate x/y scales swapped",
        "src/nlpik/goals/pose.py",
        "orientation_verdict(r[3:9], w, v[3:6], v[6:9], v[9], v[10],",
        "orientation_verdict(r[3:9], w, v[3:6], v[6:9], v[10], v[9],",
        T_CERT,
    ),
    (
        "fast-path start clipped to the lower limit only",
        "src/nlpik/solvers/fastpath/step.py",
        "qc = ca.fmin(ca.fmax(q0, lo), hi)",
        "qc = ca.fmax(q0, lo)",
        T_CERT,
    ),
    (
        "goal markers: default tolerances over given ones",
        "src/nlpik/viz/goals.py",
        "tol = {**DEFAULT_TOLERANCES, **(tolerances or {})}",
        "tol = {**(tolerances or {}), **DEFAULT_TOLERANCES}",
        ["tests/viz/test_marker_tolerances.py"],
    ),
    (
        "Dask case clock without the build allowance",
        "src/nlpik/experiments/dask_executor.py",
        "(bud.build_timeout if i == 0 else 0.0, bud.case(c))",
        "(0.0, bud.case(c))",
        [
            "tests/experiments/test_dask_faults.py::test_a_build_slower_than_the_case_limit_is_allowed_its_build_time"
        ],
    ),
    (
        "process-pool case clock without the build allowance",
        "src/nlpik/experiments/process_pool.py",
        "+ (0.0 if case.key in slot.built else self.budget.build_timeout)",
        "+ 0.0",
        [
            "tests/experiments/test_experiment_executors.py::test_process_pool_allows_a_slow_build_its_build_time"
        ],
    ),
    (
        "dry-run refusal for inequality-only back ends dropped",
        "src/nlpik/experiments/refusals.py",
        "(why is not None or inequality)",
        "(why is not None)",
        ["tests/experiments/test_refusals.py"],
    ),
    (
        "mimic chains composed as o + b",
        "src/nlpik/figure/mimic.py",
        "a, b = a * m, a * o + b",
        "a, b = a * m, o + b",
        ["tests/figure/test_mimic_chains.py", "tests/figure"],
    ),
    (
        "arc-length Newton step of the wrong sign",
        "src/nlpik/motion/arclength.py",
        "step = u[i] - f / fp",
        "step = u[i] + f / fp",
        ["tests/motion/test_arclength.py"],
    ),
    (
        "arc-length error bound: per-interval share dropped",
        "src/nlpik/motion/arclength.py",
        "<= tol * estimate * (b - a) / width:",
        "<= tol * estimate:",
        ["tests/motion/test_arclength.py"],
    ),
    (
        "drag re-solves from the session's start, not the current pose",
        "src/nlpik/viz/drag.py",
        "q0=self.q, p=p)",
        "q0=self.q0, p=p)",
        ["tests/viz/test_drag_warm_start.py"],
    ),
    (
        "SGM with a fixed 10 ms shift",
        "src/nlpik/reports/stats.py",
        "return float(SHIFT_FRACTION * np.quantile(t[ok], SHIFT_QUANTILE))",
        "return 0.01",
        ["tests/reports/test_rates.py", "tests/reports/test_stats.py"],
    ),
    (
        "failures at each back end's own time limit",
        "src/nlpik/reports/rates.py",
        't = t.where(results["success"].astype(bool), rule.penalty)',
        't = t.where(results["success"].astype(bool), time_limits(results))',
        ["tests/reports/test_rates.py"],
    ),
    (
        "success intervals over repetitions, not distinct problems",
        "src/nlpik/reports/rates.py",
        'm, k = len(g), float(g["success"].sum())',
        'm, k = int(g["solves"].sum()), float((g["success"] * g["solves"]).sum())',
        ["tests/reports/test_rates.py"],
    ),
    (
        "performance profile counts failures at tau = inf",
        "src/nlpik/reports/stats.py",
        "solved = np.sort(col[np.isfinite(col)])",
        "solved = np.sort(col[~np.isnan(col)])",
        ["tests/reports/test_stats.py", "tests/reports/test_rates.py"],
    ),
    (
        "squad C1 in its key parameter, not in time",
        "src/nlpik/spatial/squad.py",
        "h0, h1 = t[i] - t[i - 1], t[i + 1] - t[i]",
        "h0, h1 = 1.0, 1.0",
        ["tests/spatial/test_squad_in_time.py", "tests/motion/test_inbetween.py"],
    ),
    (
        "bad input: SGM shift <= 0 accepted",
        "src/nlpik/experiments/config.py",
        'if 0 < v < float("inf")\n            else "must be a time > 0 [s] (added',
        'if v < float("inf")\n            else "must be a time > 0 [s] (added',
        ["tests/experiments/test_equal_terms.py"],
    ),
    (
        "bad input: penalty below the time limit accepted",
        "src/nlpik/experiments/config.py",
        "if penalty is not None and penalty < max(limits):",
        "if penalty is not None and penalty < 0:",
        ["tests/experiments/test_equal_terms.py"],
    ),
    (
        "bad input: equal terms for a back end that cannot restart accepted",
        "src/nlpik/experiments/config_solvers.py",
        "if restarts is not None and (why := start_terms_refusal(name, bool(restarts))):",
        "if False and (why := start_terms_refusal(name, bool(restarts))):",
        ["tests/experiments/test_equal_terms.py"],
    ),
    (
        "restarts refuses its own resolved default tol (found by the fair study)",
        "src/nlpik/solvers/base.py",
        "if k in cls.ignores and v != COMMON_SETTINGS.get(k):",
        "if k in cls.ignores:",
        ["tests/experiments/test_equal_terms.py"],
    ),
]


def run_tests(tree: Path, tests: list[str]) -> tuple[int, list[str], str, float]:
    """pytest on ``tests`` in ``tree`` (its src/ first on the path; a fresh compiled-code cache)."""
    env = {**os.environ, "NLPIK_CACHE_DIR": tempfile.mkdtemp(), "PYTHONPATH": str(tree / "src")}
    t0 = time.perf_counter()
    argv = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rf", *tests]
    p = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True)
    failed = [
        ln.split(" ", 1)[1].split(" - ")[0]
        for ln in p.stdout.splitlines()
        if ln.startswith("FAILED")
    ]
    last = (p.stdout.strip().splitlines() or [""])[-1]
    return p.returncode, failed, last, time.perf_counter() - t0


def copy_of_head(where: Path) -> str:
    """HEAD's files into ``where``; HEAD's commit."""
    archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, capture_output=True, check=True)
    with tempfile.TemporaryFile() as f:
        f.write(archive.stdout)
        f.seek(0)
        with tarfile.open(fileobj=f) as tar:
            tar.extractall(where, filter="data")
    head = ["git", "rev-parse", "HEAD"]
    return subprocess.run(head, cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()


def readme(s: dict) -> str:
    """README.md from the summary."""
    rows = s["bugs"]
    caught = sum(1 for r in rows if r["failed"])
    lines = [
        "# Planted bugs of issue 21: which test catches each",
        "",
        f"Command: `{s['command']}`, git {s['git_commit'][:10]}, {s['finished']}. Each bug is put "
        "into a copy of the code alone, the tests named beside it are run on that copy, and the "
        f"code is restored; every number here is in `results.json`. {caught} of {len(rows)} "
        f"caught. Before any bug, all {len(s['baseline']['tests'])} test paths named here pass.",
        "",
        "| # | planted bug | file | caught by (failing tests) |",
        "|---:|:---|:---|:---|",
    ]
    for r in rows:
        names = sorted({t.split("[")[0] for t in r["failed"]})
        shown = "<br>".join(f"`{n}`" for n in names) if names else "**not caught**"
        lines.append(
            f"| {r['n']} | {r['bug']} | `{r['file']}` | {shown} ({len(r['failed'])} failed) |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Plant, test, restore; write reports/planted_bugs."""
    only = {int(a) for a in (argv if argv is not None else sys.argv[1:])}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp)
        commit = copy_of_head(tree)
        every = sorted({t for *_, tests in BUGS for t in tests})
        rc, failed, last, _ = run_tests(tree, every)
        if rc or failed:
            raise SystemExit(f"the tests fail before any bug is planted: {failed or last}")
        for n, (what, f, old, new, tests) in enumerate(BUGS):
            if only and n not in only:
                continue
            path = tree / f
            text = path.read_text()
            if text.count(old) != 1:
                raise SystemExit(f"bug {n} ({what}): {old!r} is in {f} {text.count(old)} times")
            path.write_text(text.replace(old, new))
            try:
                rc, failed, last_n, dt = run_tests(tree, tests)
            finally:
                path.write_text(text)
            row = {"n": n, "bug": what, "file": f, "replaced": old, "by": new, "tests": tests}
            row |= {"failed": failed, "pytest": last_n, "seconds": round(dt, 1)}
            rows.append(row)
            print(f"{n}: {what}: {len(failed)} failed", flush=True)
    if only:
        return 0
    from nlpik.experiments import metadata

    s = {
        "command": "python experiments/planted_bugs/run.py",
        "git_commit": commit,
        "finished": metadata.now(),
        "baseline": {"tests": every, "last": last},
        "bugs": rows,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "results.json").write_text(json.dumps(s, indent=1) + "\n")
    (OUT / "README.md").write_text(readme(s))
    print(f"wrote {OUT / 'README.md'}")
    return 0 if all(r["failed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
