"""``nlpik solvers`` and ``nlpik solve``: list the back ends and solve one IK problem.

``solvers`` lists every registered back end (family, constraints, goal kinds, availability);
``solve FIGURE --goal SPEC ...`` builds the NLP for inline goals (or a goals TOML file), runs one
back end from a start point and prints the joints, the status and every goal's errors.  Exit
code 0 when the goals are met (judged on recomputed FK), 1 when the solve did not succeed, 2 on
bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from nlpik.cli.options import (
    add_figure_argument,
    add_figure_options,
    add_goal_options,
    add_pose_options,
    add_solver_options,
    read_goals,
    resolve_q_description,
    settings_from_args,
)
from nlpik.errors import SolverError
from nlpik.goals.spec import inline_forms
from nlpik.measures import MEASURES


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``solvers`` and ``solve`` subcommands."""
    p = sub.add_parser(
        "solvers",
        help="list the solver back ends, or one back end's settings",
        description="List every registered solver back end with its family, whether it "
        "handles hard goals and linear constraints, the goal kinds it is "
        "restricted to (if any), and whether it is available here. With NAME: "
        "that back end's settings, each with its default and meaning.",
    )
    p.add_argument(
        "name",
        nargs="?",
        metavar="NAME",
        help="a back end: list its settings (e.g. nlpik solvers ipopt)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_solvers)

    p = sub.add_parser(
        "solve",
        help="solve one IK problem: figure + goals -> joint vector",
        description="Build the IK problem for FIGURE and the goals, solve it with one back end and "
        "print the joint vector, status, iterations, times and every goal's errors. "
        f"Inline goals: {' | '.join(inline_forms().values())}; append @W for a weight and ! for "
        "a hard goal (a constraint); --obstacle adds world obstacles to the collision goal. "
        "The start is --q/--q-file/--joint (default: the rest pose). Exit code 0 "
        "on success, 1 when the goals were not met, 2 on bad input, 3 for a missing input file.",
    )
    add_figure_argument(p)
    add_goal_options(p)
    add_solver_options(p)
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="MEASURE=VALUE",
        help="a success tolerance, which every back end also stops on (position=1e-9); a number "
        "> 0; repeatable; measures and defaults: "
        + ", ".join(f"{m.name} {m.tolerance:g} [{m.unit}]" for m in MEASURES.values()),
    )
    add_pose_options(p, role="the start of the solve")
    p.add_argument(
        "--history", action="store_true", help="with --json: include the per-iteration history"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p)
    p.set_defaults(func=cmd_solve)


# ---- solvers -------------------------------------------------------------------------------
def solver_rows() -> list[dict]:
    """Every registered back end: name, family, description, constraints, goal_kinds, available,
    reason."""
    from nlpik.solvers import available_solvers, get_solver

    rows = []
    for row in available_solvers():
        cls = get_solver(row["name"])
        kinds = cls.takes.goal_kinds
        takes = {
            "all": "hard goals, linear rows",
            "linear": "linear rows",
            "inequality": "inequality rows",
            "none": "bounds only",
        }[cls.takes.rows]
        rows.append(
            {
                **row,
                "goal_kinds": sorted(kinds) if kinds else None,
                "takes": takes,
                "settings": {
                    k: _jsonable(v) for k, v in dict(getattr(cls, "settings", {})).items()
                },
            }
        )
    return rows


def solver_settings(name: str) -> dict:
    """One back end: name, family, description, what it takes, availability and its settings
    (key, default, meaning, origin) as JSON-ready values."""
    from nlpik.solvers import get_solver
    from nlpik.solvers.base import setting_rows

    cls = get_solver(name)  # unknown: the error offers the closest name and lists the valid ones
    ok, why = cls.available()
    return {
        "name": cls.name,
        "family": cls.family,
        "description": cls.description,
        "takes": cls.takes.describe(),
        "available": ok,
        "reason": why,
        "aliases": dict(cls.aliases),
        "stops": cls.stops,
        "ignores": dict(cls.ignores),
        "settings": [{**r, "default": _jsonable(r["default"])} for r in setting_rows(cls)],
    }


def cmd_solver_settings(args: argparse.Namespace) -> int:
    """``nlpik solvers NAME``: print one back end's description and settings."""
    doc = solver_settings(args.name)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    from rich.markup import escape
    from rich.table import Table

    con = _console()
    avail = (
        "available" if doc["available"] else f"[red]not available[/red] ({escape(doc['reason'])})"
    )
    con.print(
        f"[bold]{escape(doc['name'])}[/bold] ({escape(doc['family'] or '-')}): "
        f"{escape(doc['description'])}; {avail}"
    )
    con.print(f"takes: {escape(doc['takes'])}")
    if doc["stops"]:
        con.print(f"stops: {escape(doc['stops'])}")
    for k, why in doc["ignores"].items():
        con.print(f"does not take {escape(k)!r}: {escape(why)}")
    table = Table(
        title=f"settings of {escape(doc['name'])}",
        caption=escape(
            "set with nlpik solve --setting KEY=VALUE, or settings = {KEY = VALUE} in a config's "
            "[[solvers]] entry (a list sweeps); in an experiment, max_iter and time_limit come "
            "from [experiment] unless the entry sets them"
        )
        + "".join(
            escape(f"; {old!r} is accepted as an old name for {new!r}")
            for old, new in doc["aliases"].items()
        ),
    )
    for col in ("setting", "default", "", "meaning"):
        table.add_column(col, no_wrap=col in ("setting", "default"), overflow="fold")
    for r in doc["settings"]:
        table.add_row(
            escape(r["key"]),
            escape(json.dumps(r["default"])),
            r["origin"],
            escape(r["meaning"] or "-"),
        )
    con.print(table)
    return 0


def cmd_solvers(args: argparse.Namespace) -> int:
    """``nlpik solvers``: list the back ends and whether each is available here."""
    if args.name is not None:
        return cmd_solver_settings(args)
    rows = solver_rows()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    from rich.markup import escape
    from rich.table import Table

    table = Table(
        title="Solver back ends",
        caption="use one with: nlpik solve FIGURE --goal ... --solver NAME; "
        "its settings: nlpik solvers NAME",
    )
    for col in ("solver", "family", "constraints", "goal kinds", "available", "description"):
        table.add_column(col, no_wrap=col in ("solver", "family"))
    for r in rows:
        avail = "yes" if r["available"] else f"[red]no[/red] ({escape(r['reason'])})"
        table.add_row(
            escape(r["name"]),
            escape(r["family"] or "-"),
            r["takes"],
            escape(", ".join(r["goal_kinds"])) if r["goal_kinds"] else "all",
            avail,
            escape(r["description"]),
        )
    _console().print(table)
    return 0


# ---- solve ---------------------------------------------------------------------------------
def parse_tolerances(items: list[str]) -> dict:
    """``--tolerance MEASURE=VALUE`` items as a tolerances dict (values checked by
    :func:`~nlpik.problem.builder.check_tolerance`, before any work is done)."""
    from nlpik.errors import ProblemError
    from nlpik.problem.builder import check_tolerance

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ProblemError(
                f"--tolerance takes MEASURE=VALUE (measures: {', '.join(MEASURES)}); got {item!r}"
            )
        out[key.strip()] = check_tolerance(key.strip(), value.strip())
    return out


def cmd_solve(args: argparse.Namespace) -> int:
    """``nlpik solve``: build the goals' problem on a figure, solve it, print the result."""
    from nlpik.cli.options import figure_options, load_named_figure
    from nlpik.compiled import background
    from nlpik.goals.spec import goal_to_dict
    from nlpik.problem.builder import build_problem
    from nlpik.solvers import get_solver, resolve_settings, solve
    from nlpik.solvers.base import check_takes

    # one solve and exit: a library built in the background would be ended unfinished at exit;
    # the solve runs from the cache or in CasADi's VM, never waiting on a compiler
    background.set_enabled(False)
    cls = get_solver(args.solver)  # unknown name: the error lists the valid ones
    settings = settings_from_args(args, cls)
    figure = load_named_figure(args.figure, **figure_options(args))
    soft, hard = read_goals(args, figure)
    ok, why = cls.available()
    if not ok:
        raise SolverError(f"solver {cls.name!r} is not available here: {why}")
    q0, q0_desc = resolve_q_description(args, figure)
    t0 = time.perf_counter()
    tolerances = parse_tolerances(args.tolerance)
    # unknown site: lists the valid ones; a bad tolerance: names it and the valid range
    problem = build_problem(figure, soft, constraints=hard, tolerances=tolerances)
    build_time = time.perf_counter() - t0
    # the back end's refusal (goal kinds, hard goals, linear rows) as solve() would make it, but as
    # a bad-input error before solving
    check_takes(cls(), problem, resolve_settings(cls, settings))
    result = solve(problem, args.solver, settings, q0=q0)
    goals = [
        {
            "name": g.name,
            "kind": g.kind,
            "site": g.site,
            "hard": h,
            "weight": g.weight,
            "spec": goal_to_dict(g, h),
        }
        for g, h in problem.goals_at()
    ]
    if args.json:
        doc = {
            "figure": figure.name,
            "dof": figure.dof,
            **result.summary(),
            "dof_names": list(figure.dof_names),
            "q0": q0.tolist(),
            "q0_kind": q0_desc,
            "build_time": build_time,
            "goals": goals,
            "tolerances": problem.tolerances,
            "settings": result.settings,
        }
        if args.history:
            doc["history"] = result.history.as_rows()
        print(json.dumps(_jsonable(doc), indent=2))
    else:
        print_solve(figure, problem, result, goals, q0_desc, build_time)
    return 0 if result.success else 1


def print_solve(
    figure, problem, result, goals: list[dict], q0_desc: str, build_time: float
) -> None:
    """The readable form of ``nlpik solve``: a status line, the joints, the goal errors."""
    from rich.markup import escape
    from rich.table import Table

    from nlpik.measures import ERROR_UNITS

    con = _console()
    colour = "green" if result.success else "red"
    con.print(
        f"figure {escape(figure.name)!r}: {figure.dof} DoF; solver {escape(result.solver)!r} from "
        f"the {q0_desc} start"
    )
    con.print(
        f"status [{colour}]{result.status.value}[/{colour}] (back end: "
        f"{escape(str(result.raw_status))}); {result.iterations} iterations, {result.n_f} f / "
        f"{result.n_grad} gradient evaluations; solve {result.solve_time * 1e3:.2f} ms, setup "
        f"{result.setup_time * 1e3:.2f} ms, problem build {build_time * 1e3:.2f} ms; objective "
        f"{result.objective:.3e}"
    )
    if result.message and result.message != result.raw_status:
        con.print(f"message: {escape(result.message.strip().splitlines()[0])}")
    q, lo, hi = result.q, problem.lbx, problem.ubx
    joints = Table(title="joint vector")
    for col in ("coordinate", "value [rad]", "[deg]", "lower", "upper", ""):
        joints.add_column(
            escape(col), justify="left" if col == "coordinate" else "right", no_wrap=True
        )
    for i, name in enumerate(figure.dof_names):
        at = "at lower" if q[i] <= lo[i] + 1e-9 else "at upper" if q[i] >= hi[i] - 1e-9 else ""
        joints.add_row(
            escape(name),
            f"{q[i]:+.6f}",
            f"{math.degrees(q[i]):+.2f}",
            f"{lo[i]:+.4g}",
            f"{hi[i]:+.4g}",
            at,
        )
    con.print(joints)
    measures = [m for m in ERROR_UNITS if any(m in e for e in result.goal_errors)]
    errs = Table(
        title="goal errors (recomputed FK)",
        caption=escape(
            "tolerances: "
            + ", ".join(f"{m} {problem.tolerances[m]:g} {ERROR_UNITS[m]}" for m in measures)
        ),
    )
    errs.add_column("goal", no_wrap=True)
    errs.add_column("hard/soft")
    errs.add_column("weight", justify="right")
    for m in measures:
        errs.add_column(escape(f"{m} [{ERROR_UNITS[m]}]"), justify="right")
    errs.add_column("met")
    met_all = problem.met(q) if np.all(np.isfinite(q)) else [False] * len(goals)
    for g, e, met in zip(goals, result.goal_errors or [{}] * len(goals), met_all, strict=True):
        errs.add_row(
            escape(g["name"]),
            "hard" if g["hard"] else "soft",
            f"{g['weight']:g}",
            *[f"{e[m]:.3e}" if m in e else "-" for m in measures],
            "yes" if met else "[red]no[/red]",
        )
    con.print(errs)
    v = result.violations
    if any(not (x <= 1e-6) for x in v.values()):
        con.print(
            f"[red]violations[/red]: bounds {v['bounds']:.3e}, linear {v['linear']:.3e}, hard "
            f"{v['hard']:.3e}"
        )


def _jsonable(v):
    """``v`` with numpy scalars/arrays as plain Python and non-finite floats as None (strict
    JSON)."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return str(v)


def _console():
    from rich.console import Console

    # A pipe or captured stream gets wide rows instead of wrapped cells.
    return Console(file=sys.stdout, width=None if sys.stdout.isatty() else 200, highlight=False)
