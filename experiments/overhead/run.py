"""The framework's own overhead: per function evaluation and per solve.

Run from the repository root:

    python experiments/overhead/run.py            # full run, about 2 minutes
    python experiments/overhead/run.py --quick    # smoke run, a few seconds of timing

(a) Per evaluation of f and ∇f (``Problem.grad_fn``) on a chain-7 pose problem and a humanoid
five-goal problem: the DM call, ``BufferedFunction`` before and after its optimisation, its lower
level (``inputs[0][:] = x; eval()``), the bare ``Function.buffer()`` evaluation with arrays bound
once (the floor), and the same with ``build_problem(..., jit=True)``.
(b) Per solve: ``nlpik.solvers.solve(problem, "ipopt")`` against ``casadi.nlpsol`` called
directly with the same options, start, parameters and bounds; the same for an NLopt back end
against a hand-written NLopt loop over the buffered gradient; history on against off.

Writes ``reports/overhead/results.md`` and ``results.json`` (library versions, CPU, nproc, git
commit, load average) and prints the Markdown.  Every number quoted comes from this one run.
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
import types
from pathlib import Path

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import BufferedFunction
from nlpik.figure.io import load_figure
from nlpik.goals.pose import PoseGoal
from nlpik.goals.position import PositionGoal
from nlpik.kinematics.fk import kinematics
from nlpik.problem.builder import build_problem
from nlpik.solvers import get_solver, resolve_settings, solve, solver_names

ROOT = Path(__file__).resolve().parents[2]
#: The last commit with BufferedFunction as it was before this experiment optimised it.
BEFORE_REV = "98d24bd"
NLOPT_BACKENDS = ("nlopt-lbfgs", "nlopt-slsqp")


# ---- problems ------------------------------------------------------------------------------
def goals_at(figure, q: np.ndarray, spec: tuple[tuple[str, str], ...]) -> list:
    """Goals of kinds/sites ``spec`` whose targets are the FK at ``q`` (so they are reachable)."""
    kin = kinematics(figure)
    out = []
    for kind, site in spec:
        T = kin.pose(q, site)
        out.append(
            PoseGoal.from_matrix(site, T) if kind == "pose" else PositionGoal(site, tuple(T[:3, 3]))
        )
    return out


PROBLEMS = {
    "chain-7 pose": ("chain-7", (("pose", "tip"),)),
    "humanoid 5 goals": (
        "humanoid",
        (
            ("pose", "left_hand"),
            ("pose", "right_hand"),
            ("pose", "left_foot"),
            ("pose", "right_foot"),
            ("position", "head_top"),
        ),
    ),
}


def make_problem(name: str, jit: bool = False, n_targets: int = 5, seed: int = 0):
    """(problem, [p for each of ``n_targets`` reachable random targets]); seeds seed..seed+n-1."""
    fig_name, spec = PROBLEMS[name]
    figure = load_figure(fig_name)
    problem = build_problem(figure, goals_at(figure, figure.random_q(seed), spec), jit=jit)
    ps = [problem.pack(goals_at(figure, figure.random_q(seed + k), spec)) for k in range(n_targets)]
    return problem, ps


# ---- timing --------------------------------------------------------------------------------
def interleaved(cands: dict, repeat: int, target: float) -> dict:
    """Seconds per call of each ``cands[name]()``: ``repeat`` timeit runs of ~``target`` s each,
    the candidates interleaved run by run so load changes hit all alike.  ``median_s``/``min_s``
    are process CPU time (robust to other processes on a shared machine), ``wall_median_s`` wall."""
    numbers = {}
    for name, fn in cands.items():
        fn()
        t0 = time.perf_counter()
        fn()
        numbers[name] = max(1, int(target / max(time.perf_counter() - t0, 1e-7)))
    cpu: dict[str, list[float]] = {k: [] for k in cands}
    wall: dict[str, list[float]] = {k: [] for k in cands}
    for _ in range(repeat):
        for name, fn in cands.items():
            n = numbers[name]
            t0, c0 = time.perf_counter(), time.process_time()
            timeit.timeit(fn, number=n)
            c1, t1 = time.process_time(), time.perf_counter()
            cpu[name].append((c1 - c0) / n)
            wall[name].append((t1 - t0) / n)
    return {
        k: {
            "median_s": statistics.median(cpu[k]),
            "min_s": min(cpu[k]),
            "wall_median_s": statistics.median(wall[k]),
            "number": numbers[k],
            "repeat": repeat,
        }
        for k in cands
    }


def raw_buffer(fn: ca.Function, args: list[np.ndarray]):
    """The bare ``fn.buffer()`` evaluation with numpy inputs and outputs bound once (the floor)."""
    buf, ev = fn.buffer()
    ins = [np.ascontiguousarray(a, dtype=float).copy() for a in args]
    outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    for i, a in enumerate(outs):
        buf.set_res(i, memoryview(a))
    return ev, (buf, ins, outs)  # keep buf and the arrays alive as long as ev is used


def before_buffered_class():
    """``BufferedFunction`` as of :data:`BEFORE_REV` (read from git), or None without git."""
    try:
        src = subprocess.run(
            ["git", "show", f"{BEFORE_REV}:src/nlpik/casadi_fast.py"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
            timeout=20,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    mod = types.ModuleType("casadi_fast_before")
    exec(compile(src, f"casadi_fast@{BEFORE_REV}", "exec"), mod.__dict__)  # noqa: S102 (our own file at a commit)
    return mod.BufferedFunction


# ---- (a) per evaluation --------------------------------------------------------------------
def measure_eval(name: str, repeat: int, target: float, jit: bool) -> dict:
    problem, ps = make_problem(name)
    fig = problem.figure
    x, p = fig.random_q(100), ps[0]
    fn = problem.grad_fn
    ref = [np.asarray(o).ravel() for o in fn(x, p)]
    cands: dict = {
        "problem.grad_fn(x, p), DM in/out + .full()": lambda: [o.full() for o in fn(x, p)]
    }
    Before = before_buffered_class()
    if Before is not None:
        before = Before(fn)
        cands[f"BufferedFunction before ({BEFORE_REV})"] = lambda: before(x, p)
    fast = problem.fast("grad_fn")
    cands['problem.fast("grad_fn")(x, p)'] = lambda: fast(x, p)
    x_in = fast.inputs[0]
    fast.inputs[1][:] = p

    def low_level():
        x_in[:] = x
        fast.eval()
        return fast.nz_out

    cands["inputs[0][:] = x; eval() (p bound once)"] = low_level
    ev, keep = raw_buffer(fn, [x, p])
    cands["raw buffer() eval, arrays bound once (floor)"] = ev
    checks = {
        "fast": max(
            float(np.abs(np.ravel(a) - r).max()) for a, r in zip(fast(x, p), ref, strict=True)
        )
    }
    row: dict = {
        "problem": name,
        "dof": problem.dof,
        "n_p": int(problem.p.shape[0]),
        "jit": {"attempted": jit},
    }
    if jit:
        t0 = time.perf_counter()
        try:
            pj, _ = make_problem(name, jit=True)
            fj = pj.fast("grad_fn")  # compiles grad_fn
        except Exception as exc:  # noqa: BLE001 (the table shows the failure; the rest still runs)
            row["jit"].update(ok=False, error=f"{type(exc).__name__}: {exc}"[:1000])
        else:
            row["jit"].update(ok=True, build_and_compile_s=time.perf_counter() - t0)
            cands['jit=True: problem.fast("grad_fn")(x, p)'] = lambda: fj(x, p)
            evj, keep_jit = raw_buffer(pj.grad_fn, [x, p])
            keep = (keep, keep_jit)
            cands["jit=True: raw buffer() eval (floor)"] = evj
            checks["jit"] = max(
                float(np.abs(np.ravel(a) - r).max()) for a, r in zip(fj(x, p), ref, strict=True)
            )
    row["max_abs_diff_vs_dm"] = checks
    row["per_call"] = interleaved(cands, repeat, target)
    del keep
    return row


# ---- (b) per solve -------------------------------------------------------------------------
class Clock:
    """Wall and process-CPU seconds per named path, one entry per timed solve."""

    def __init__(self, *names: str) -> None:
        self.wall: dict[str, list[float]] = {n: [] for n in names}
        self.cpu: dict[str, list[float]] = {n: [] for n in names}

    def time(self, name: str, fn):
        """``fn()``, timed under ``name``; returns (result, wall seconds)."""
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        c1, t1 = time.process_time(), time.perf_counter()
        self.wall[name].append(t1 - t0)
        self.cpu[name].append(c1 - c0)
        return out, t1 - t0

    def paired(self) -> dict:
        """Per path and clock: median, min, and the median ratio and difference to the first path,
        taken pair by pair (the same target in the same round)."""
        out = {}
        for clock, series in (("wall", self.wall), ("cpu", self.cpu)):
            base = next(iter(series.values()))
            for k, v in series.items():
                out.setdefault(k, {})[clock] = {
                    "median_s": statistics.median(v),
                    "min_s": min(v),
                    "n": len(v),
                    "median_pair_ratio": statistics.median(
                        x / y for x, y in zip(v, base, strict=True)
                    ),
                    "median_pair_diff_s": statistics.median(
                        x - y for x, y in zip(v, base, strict=True)
                    ),
                }
        return out


def compare_solves(
    problem,
    ps: list[np.ndarray],
    backend: str,
    direct_name: str,
    direct_run,
    settings: dict | None = None,
) -> dict:
    """Time ``direct_run(q0, p) -> (x, count)`` against ``solve(problem, backend, settings)`` with
    history off and on, target by target and round by round (the caller repeats), from the rest
    pose.

    ``count`` is the direct call's iteration count (IPOPT) or evaluation count (NLopt), compared
    with nlpik's ``iterations`` or ``n_f``."""
    q0 = problem.figure.rest.copy()
    settings = dict(settings or {})
    for h in (False, True):  # prepare (cached on the problem) outside the timing, as setup is
        solve(problem, backend, {**settings, "history": h}, q0=q0, p=ps[0])
    direct_run(q0, ps[0])
    paths = {False: "nlpik solve, history off", True: "nlpik solve, history on"}
    clock = Clock(direct_name, *paths.values())
    inner: dict[str, list[float]] = {k: [] for k in paths.values()}
    outside: dict[str, list[float]] = {k: [] for k in paths.values()}
    agree = {
        "max_abs_dq": 0.0,
        "same_counts": True,
        "successes": 0,
        "solves": 0,
        "history_lengths": [],
    }
    state = {"rounds": 0}

    def one_round():
        state["rounds"] += 1
        for p in ps:
            (x, count), _ = clock.time(direct_name, lambda p=p: direct_run(q0, p))
            for h, key in paths.items():
                r, wall = clock.time(
                    key,
                    lambda h=h, p=p: solve(
                        problem, backend, {**settings, "history": h}, q0=q0, p=p
                    ),
                )
                inner[key].append(r.solve_time)
                outside[key].append(wall - r.solve_time - r.setup_time)
                agree["max_abs_dq"] = max(agree["max_abs_dq"], float(np.nanmax(np.abs(r.q - x))))
                agree["same_counts"] &= (
                    r.iterations if backend.startswith("ipopt") else r.n_f
                ) == count
                if h:
                    agree["history_lengths"].append(len(r.history))
                else:
                    agree["successes"] += int(r.success)
                    agree["solves"] += 1

    def result() -> dict:
        hl = agree.pop("history_lengths")
        agree["median_history_length"] = statistics.median(hl) if hl else 0
        return {
            "problem": "",
            "solver": backend,
            "targets": len(ps),
            "rounds": state["rounds"],
            "per_solve": clock.paired(),
            "backend_run_median_s": {k: statistics.median(v) for k, v in inner.items()},
            "outside_backend_median_s": {k: statistics.median(v) for k, v in outside.items()},
            "settings": settings,
            "judge_parts": judge_parts(problem, backend, ps[0], q0),
            "agreement": agree,
        }

    return {"round": one_round, "result": result}


def measure_ipopt(name: str, rounds: int, n_targets: int) -> dict:
    problem, ps = make_problem(name, n_targets=n_targets)
    st = resolve_settings(get_solver("ipopt"), {"history": False})
    options = get_solver("ipopt")().nlpsol_options(st)  # the same options nlpik's back end sets
    direct = ca.nlpsol("direct_ipopt", "ipopt", problem.nlp(), options)
    bounds = {"lbx": problem.lbx, "ubx": problem.ubx, "lbg": problem.lbg, "ubg": problem.ubg}

    def run(q0, p):
        sol = direct(x0=q0, p=p, **bounds)
        return np.ravel(sol["x"]), direct.stats()["iter_count"]

    cmp = compare_solves(problem, ps, "ipopt", "casadi.nlpsol direct", run)
    for _ in range(rounds):
        cmp["round"]()
    return {**cmp["result"](), "problem": name, "count": "iteration"}


def judge_parts(problem, backend: str, p: np.ndarray, q0: np.ndarray) -> dict:
    """Seconds per call of what ``solve`` does around the back end to judge one result."""
    q = solve(problem, backend, {"history": False}, q0=q0, p=p).q
    cands = {
        "problem.goal_errors(q, p)": lambda: problem.goal_errors(q, p),
        "problem.violations(q, p)": lambda: problem.violations(q, p),
        "problem.success(q, p)": lambda: problem.success(q, p),
        "float(problem.f_fn(q, p))": lambda: float(problem.f_fn(q, p)),
    }
    return {k: v["median_s"] for k, v in interleaved(cands, 5, 0.02).items()}


def nlopt_backend() -> str | None:
    names = solver_names()
    return next((n for n in NLOPT_BACKENDS if n in names and get_solver(n).available()[0]), None)


def direct_nlopt(problem, algorithm: int, st: dict, nlopt_settings: dict):
    """A hand-written NLopt loop over the buffered (f, ∇f): returns
    ``run(q0, p) -> (x, n_evals)``."""
    import nlopt

    bf = BufferedFunction(problem.grad_fn)
    x_in, p_in = bf.inputs
    f_out, g_out = bf.nz_out
    count = [0]

    def objective(x, grad):
        count[0] += 1
        x_in[:] = x
        bf.eval()
        if grad.size:
            grad[:] = g_out
        return float(f_out[0])

    opt = nlopt.opt(algorithm, problem.dof)
    opt.set_min_objective(objective)
    opt.set_lower_bounds(problem.lbx)
    opt.set_upper_bounds(problem.ubx)
    opt.set_maxeval(int(nlopt_settings.get("maxeval", st["max_iter"])))
    for key, setter in (
        ("ftol_rel", opt.set_ftol_rel),
        ("ftol_abs", opt.set_ftol_abs),
        ("xtol_rel", opt.set_xtol_rel),
        ("xtol_abs", opt.set_xtol_abs),
        ("stopval", opt.set_stopval),
    ):
        if nlopt_settings.get(key) is not None:
            setter(float(nlopt_settings[key]))
    if st["time_limit"] is not None:
        opt.set_maxtime(float(st["time_limit"]))

    def run(q0, p):
        count[0] = 0
        p_in[:] = p
        try:
            x = opt.optimize(np.clip(q0, problem.lbx, problem.ubx))
        except nlopt.RoundoffLimited:
            x = np.full(problem.dof, np.nan)
        return x, count[0]

    return run


def measure_nlopt(name: str, backend: str, rounds: int, n_targets: int) -> dict:
    problem, ps = make_problem(name, n_targets=n_targets)
    cls = get_solver(backend)
    # nlpik's NLopt back ends also stop at max_iter improvements (force_stop), which the direct loop
    # does not imitate; a cap no solve reaches keeps both on NLopt's own stopping rules.
    settings = {"max_iter": 1000}
    st = resolve_settings(cls, {**settings, "history": False})
    algorithm, nlopt_settings = nlopt_mapping(cls, st)
    cmp = compare_solves(
        problem,
        ps,
        backend,
        "nlopt direct loop",
        direct_nlopt(problem, algorithm, st, nlopt_settings),
        settings,
    )
    for _ in range(rounds):
        cmp["round"]()
    return {**cmp["result"](), "problem": name, "count": "evaluation"}


def nlopt_mapping(cls, st: dict) -> tuple[int, dict]:
    """(NLopt algorithm, stopping settings) of the nlpik gradient back end ``cls`` at settings
    ``st``, as ``nlpik.solvers.nlopt_backend`` documents them: ``tol`` → ftol_abs unless given,
    maxeval = max_iter × evals_per_iter (5 for gradient methods) unless given."""
    import nlopt

    algorithm = getattr(nlopt, cls.algorithm)
    maxeval = (
        st["maxeval"]
        if st.get("maxeval") is not None
        else int(st["max_iter"]) * int(st.get("evals_per_iter") or 5)
    )
    return int(algorithm), {
        "maxeval": maxeval,
        "ftol_abs": st["tol"] if st.get("ftol_abs") is None else st["ftol_abs"],
        **{k: st.get(k) for k in ("ftol_rel", "xtol_rel", "xtol_abs", "stopval")},
    }


# ---- machine, report -----------------------------------------------------------------------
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
                cmd, capture_output=True, text=True, timeout=10, cwd=ROOT, check=False
            ).stdout.splitlines()[0]
        except (OSError, IndexError, subprocess.SubprocessError):
            return "unknown"

    try:
        import nlopt

        nlopt_version = nlopt.__version__
    except ImportError:
        nlopt_version = "not installed"
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    ).stdout.strip()
    return {
        "date_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S"),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "nlopt": nlopt_version,
        "numpy": np.__version__,
        "platform": platform.platform(),
        "cpu_model": model,
        "nproc": os.cpu_count(),
        "cpus_available": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "jit_compiler": first_line(["cc", "--version"]),
        "nlpik_commit": first_line(["git", "rev-parse", "HEAD"]),
        "worktree": "modified tracked files" if dirty else "clean",
    }


def us(s: float) -> str:
    return f"{s * 1e6:,.2f}"


def ms(s: float) -> str:
    return f"{s * 1e3:,.3f}"


def to_markdown(doc: dict) -> str:
    m = doc["machine"]
    out = [
        "# Framework overhead",
        "",
        (
            f"Produced by `python experiments/overhead/run.py{doc['argv']}` at nlpik "
            f"{m['nlpik_commit'][:12]} (work tree {m['worktree']}). All numbers below come from "
            "this one run."
        ),
        "",
        "| machine | |",
        "|---|---|",
    ]
    for k in (
        "date_utc",
        "python",
        "casadi",
        "nlopt",
        "numpy",
        "platform",
        "cpu_model",
        "nproc",
        "cpus_available",
        "jit_compiler",
        "nlpik_commit",
    ):
        out.append(f"| {k} | {m[k]} |")
    out.append(
        f"| load average (1 min) before / after | {doc['load_before'][0]:.2f} / "
        f"{doc['load_after'][0]:.2f} |"
    )
    out.append(
        f"| timing | per evaluation: median of {doc['repeat']} interleaved runs of "
        f"~{doc['target']} s; total {doc['total_s']:.0f} s |"
    )
    out += [
        "",
        "## (a) Per evaluation of (f, ∇f) = `grad_fn(x, p)`",
        "",
        (
            "µs of process CPU time per call, median and min of the interleaved runs, and the "
            "wall-clock median; overhead = CPU median − the floor's CPU median."
        ),
        "",
    ]
    for row in doc["eval"]:
        pc = row["per_call"]
        floor = pc["raw buffer() eval, arrays bound once (floor)"]["median_s"]
        jfloor = pc.get("jit=True: raw buffer() eval (floor)", {}).get("median_s")
        out += [
            f"### {row['problem']} ({row['dof']} DoF, {row['n_p']} parameters)",
            "",
            "| call path | µs per call (CPU) | min | wall | overhead over the floor [µs] | × "
            "floor |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for k, v in pc.items():
            base = jfloor if k.startswith("jit=True") else floor
            out.append(
                f"| {k} | {us(v['median_s'])} | {us(v['min_s'])} | {us(v['wall_median_s'])} | "
                f"{us(v['median_s'] - base)} | "
                f"{v['median_s'] / base:.2f} |"
            )
        j = row["jit"]
        out.append("")
        if j["attempted"]:
            out.append(
                f"JIT: build + compile {j['build_and_compile_s']:.2f} s."
                if j["ok"]
                else f"JIT failed: `{j['error']}`"
            )
        out.append(
            f"Checks: buffered outputs equal the DM call's within "
            f"{max(row['max_abs_diff_vs_dm'].values()):.1e}."
        )
        out.append("")
    out += [
        "## (b) Per solve",
        "",
        (
            "Time per solve around the call (wall clock and process CPU), median over every "
            "(target, round) pair; ratios and differences are taken pair by pair against the "
            "direct call, then the median."
        ),
        "",
    ]
    for row in doc["solve"]:
        if "skipped" in row:
            out += [f"### {row['solver']}: skipped — {row['skipped']}", ""]
            continue
        base = next(iter(row["per_solve"]))
        extra = (
            ", settings " + ", ".join(f"{k}={v}" for k, v in row["settings"].items())
            if row["settings"]
            else ""
        )
        out += [
            (
                f"### {row['problem']}, {row['solver']} ({row['targets']} targets × "
                f"{row['rounds']} rounds, start at the rest pose{extra})"
            ),
            "",
            (
                f"| path | wall ms per solve | CPU ms | × {base}, wall | × {base}, CPU | "
                "overhead per solve, wall [ms] | overhead, CPU [ms] |"
            ),
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        for k, v in row["per_solve"].items():
            w, c = v["wall"], v["cpu"]
            out.append(
                f"| {k} | {ms(w['median_s'])} | {ms(c['median_s'])} | {w['median_pair_ratio']:.3f} "
                f"| {c['median_pair_ratio']:.3f} | {ms(w['median_pair_diff_s'])} | "
                f"{ms(c['median_pair_diff_s'])} |"
            )
        a = row["agreement"]
        b, o = row["backend_run_median_s"], row["outside_backend_median_s"]
        off, on = "nlpik solve, history off", "nlpik solve, history on"
        out.append("")
        out.append(
            f"Inside `solve` (wall), the back end's run took {ms(b[off])} ms with history off and "
            f"{ms(b[on])} ms with history on (median); outside it — setting validation, cache "
            "lookup, judging the result on recomputed FK, and with history on building the "
            f"History from {a['median_history_length']:g} recorded iterates (median) — "
            f"{ms(o[off])} ms and {ms(o[on])} ms."
        )
        out.append(
            "Judging one result, per call: "
            + "; ".join(f"`{k}` {us(v)} µs" for k, v in row["judge_parts"].items())
            + "."
        )
        out.append(
            f"Agreement: max |Δq| against the direct call {a['max_abs_dq']:.1e}; same "
            f"{row['count']} counts in every solve: {a['same_counts']}; {a['successes']} of "
            f"{a['solves']} solves succeeded."
        )
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--repeat", type=int, default=9, help="interleaved timing runs per evaluation path"
    )
    ap.add_argument("--target", type=float, default=0.1, help="seconds per timing run")
    ap.add_argument(
        "--rounds", type=int, default=6, help="rounds over the targets per solve comparison"
    )
    ap.add_argument("--targets", type=int, default=5, help="random reachable targets per problem")
    ap.add_argument("--no-jit", action="store_true", help="skip the JIT-compiled evaluation")
    ap.add_argument("--quick", action="store_true", help="smoke run: short timings, 2 rounds")
    ap.add_argument(
        "--out", type=Path, default=ROOT / "reports" / "overhead", help="output directory"
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.repeat, args.target, args.rounds, args.targets = 3, 0.02, 2, 2
    t_start = time.perf_counter()
    load_before = os.getloadavg()
    evals = []
    for name in PROBLEMS:
        print(f"per evaluation: {name} ...", file=sys.stderr, flush=True)
        evals.append(measure_eval(name, args.repeat, args.target, not args.no_jit))
    solves = []
    for name in PROBLEMS:
        print(f"per solve: {name}, ipopt ...", file=sys.stderr, flush=True)
        solves.append(measure_ipopt(name, args.rounds, args.targets))
    backend = nlopt_backend()
    for name in PROBLEMS:
        if backend is None:
            solves.append(
                {
                    "solver": "NLopt back end",
                    "skipped": f"none of {NLOPT_BACKENDS} is registered and "
                    "available at this commit",
                }
            )
            break
        print(f"per solve: {name}, {backend} ...", file=sys.stderr, flush=True)
        solves.append(measure_nlopt(name, backend, args.rounds, args.targets))
    shown = " ".join(argv if argv is not None else sys.argv[1:])
    doc = {
        "machine": machine_info(),
        "load_before": load_before,
        "load_after": os.getloadavg(),
        "repeat": args.repeat,
        "target": args.target,
        "total_s": time.perf_counter() - t_start,
        "argv": f" {shown}" if shown else "",
        "eval": evals,
        "solve": solves,
    }
    md = to_markdown(doc)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    (args.out / "results.md").write_text(md)
    print(md)
    print(f"wrote {args.out / 'results.md'} and results.json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
