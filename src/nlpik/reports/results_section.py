"""The Results section of a benchmark report: per-solver and per-group tables of success (Wilson
intervals over distinct problems), times under the study's :class:`~nlpik.reports.rates.TimeRule`
and the terms each solver ran on, then budgets, statuses, failures, setup and where the time
goes."""

from __future__ import annotations

import math

import pandas as pd

from nlpik.experiments.problems import with_groups
from nlpik.reports import fmt
from nlpik.reports.document import Block, Heading, Note, Paragraph, Table
from nlpik.reports.plots.base import figure_order
from nlpik.reports.rates import TimeRule, solves_per_problem, summary_table, taken, time_rule
from nlpik.reports.run_data import ERROR_COLUMNS, VIOLATION_COLUMNS, RunData
from nlpik.reports.tables import (
    budgets,
    build_times,
    cap_stops,
    error_messages,
    failure_errors,
    refusals,
    setup_times,
    status_counts,
    time_split,
)
from nlpik.reports.terms import accuracy_columns, terms_table


def study_rule(
    data: RunData,
    shift: float | None = None,
    penalty: float | None = None,
    failures: str = "time_limit",
) -> TimeRule:
    """The study's :class:`~nlpik.reports.rates.TimeRule`: ``shift`` and ``penalty`` [s] as given,
    else as its config's ``[report]`` table says (run.json), else by the rule of
    :func:`~nlpik.reports.rates.time_rule`."""
    given = (data.meta.get("config_resolved") or {}).get("report") or {}
    shift = given.get("shift") if shift is None else shift
    penalty = given.get("penalty") if penalty is None else penalty
    return time_rule(data.results, shift, penalty, failures)


def _pair(a: float, b: float) -> str:
    return "–" if fmt.is_missing(a) else f"{fmt.sig(a)} / {fmt.sig(b)}"


def result_blocks(res: pd.DataFrame, rule: TimeRule | None = None) -> list[Block]:
    """The Results section: counts, per-solver and per-group tables with each solver's terms,
    budgets, statuses, failures (``rule``: the study's, by default :func:`time_rule` of ``res``)."""
    rule = rule or time_rule(res)
    ran = taken(res)
    refused = len(res) - len(ran)
    reps = solves_per_problem(res)
    blocks: list[Block] = [
        Heading(2, "Results"),
        Paragraph(
            f"{len(ran)} solves: {res['figure'].nunique()} figure(s), "
            f"{res['goal_set'].nunique() if 'goal_set' in res else 1} goal set(s), "
            f"{res['solver_label'].nunique()} solver label(s)"
            + (
                f"; {refused} case(s) refused (not run, not counted as failures: see below)."
                if refused
                else "."
            )
        ),
    ]
    acc = accuracy_columns(res)
    head = [
        *(["problems"] if reps > 1 else []),
        "success [%]",
        "95 % CI [%]",
        "shifted geom. mean [ms]",
        "relative [-]",
        "median time [ms]",
        "median iterations",
    ]
    acc_head = [f"{name} error of successes, median / worst [{unit}]" for _, name, unit in acc]

    def rows(t: pd.DataFrame, keys: list[str], terms: bool) -> list[list[str]]:
        return [
            [
                *(str(r[k]) for k in keys),
                str(r["n"]),
                *([str(r["problems"])] if reps > 1 else []),
                fmt.pct(r["rate"]),
                fmt.interval(r["ci_low"], r["ci_high"]),
                fmt.ms(r["shgeom"]),
                fmt.sig(r["relative"]),
                fmt.ms(r["median"]),
                fmt.sig(r.get("median_iterations")),
                *([r["starts"], r["stops"]] if terms else []),
                *(_pair(r[f"{c}_median"], r[f"{c}_worst"]) for c, _, _ in acc),
            ]
            for _, r in t.iterrows()
        ]

    overall, how = summary_table(res, ("solver_label",), rule)
    overall = overall.merge(terms_table(res), on="solver_label")
    per = (
        f"Wilson 95 % intervals over the {int(overall['problems'].max())} distinct problems "
        f"(target × start) of each solver; the {reps:g} repetitions of a problem sharpen its time "
        f"(their median) and count once"
        if reps > 1
        else "Wilson 95 % intervals"
    )
    caption = (
        f"Success judged on recomputed forward kinematics, with {per}. Times are per solve (setup "
        f"and build excluded); {how}; relative is to the fastest solver (1.0 is the best). The "
        f"median time is of the measured times of all solves, failures included. Each row's terms: "
        f"its starts (1, or random restarts within the time limit with the attempts made), what "
        f"stopped its successes (the commonest raw statuses; every back end stops on the "
        f"tolerances above, the ones with their own loop when every goal is met, the NLP back "
        f"ends by their own tolerance, tightened for goals asked below 1e-3) and the error of its "
        f"successes — a lead that comes from restarts or from stopping at the success tolerance "
        f"shows here."
    )
    n_num = len(head) + 1
    blocks += [
        Heading(3, "Per solver"),
        Table(
            ["solver", "solves", *head, "starts", "stopped by", *acc_head],
            rows(overall, ["solver_label"], True),
            caption,
            numeric=set(range(1, n_num + 1)) | set(range(n_num + 3, n_num + 3 + len(acc))),
        ),
    ]
    blocks += budget_blocks(res)
    grouped = with_groups(res)
    if grouped["group"].nunique() > 1:
        by_fig, _ = summary_table(grouped, ("group", "solver_label"), rule)
        by_fig = by_fig.merge(terms_table(grouped, ("group", "solver_label")))
        order = {f: i for i, f in enumerate(figure_order(grouped, "group"))}
        by_fig = by_fig.sort_values(
            ["group", "solver_label"], key=lambda s: s.map(order) if s.name == "group" else s
        )
        several = (grouped["group"] != grouped["figure"]).any()
        what = "figure and goal set" if several else "figure"
        blocks += [
            Heading(3, f"Per solver and {what}"),
            Table(
                [what, "solver", "solves", *head, *acc_head],
                rows(by_fig, ["group", "solver_label"], False),
                f"As above within each {what} (figure/goal set where a figure has several goal "
                f"sets, which are never pooled), with the study's shift and penalty; relative is "
                f"to the fastest solver there.",
                numeric=set(range(2, n_num + 2 + len(acc))),
            ),
        ]
    counts = status_counts(res)
    blocks += [
        Heading(3, "Status counts"),
        Table(
            ["solver", *counts.columns],
            [
                [lab, *map(str, row)]
                for lab, row in zip(counts.index, counts.to_numpy().tolist(), strict=True)
            ],
            "Unified status of every solve (success is judged on recomputed FK; the back end's "
            "own status is kept in `raw_status`).",
            numeric=set(range(1, counts.shape[1] + 1)),
        ),
    ]
    rf = refusals(res)
    if len(rf):
        blocks += [
            Heading(3, "Refused"),
            Table(
                ["solver", "goal set", "cases", "reason"],
                [[r.solver_label, r.goal_set, str(r.cases), r.reason] for r in rf.itertuples()],
                "Cases whose back end does not take the problem (a goal kind, hard goals or "
                "constraint rows it cannot handle), found before anything ran. They are not "
                "failures: they are left out of the success rates and times above.",
                numeric={2},
            ),
        ]
    em = error_messages(res)
    if len(em):
        blocks.append(
            Table(
                ["solver", "status", "solves", "message (first line)"],
                [[r.solver_label, r.status, str(r.count), r.message] for r in em.itertuples()],
                "The commonest messages of solves that raised or were killed.",
                numeric={2},
            )
        )
    fe = failure_errors(res)
    units = {**ERROR_COLUMNS, **VIOLATION_COLUMNS}
    cols = [c for c in fe.columns if c != "failures" and fe[c].notna().any()]
    blocks += [
        Heading(3, "Errors of the failures"),
        Table(
            ["solver", "failures", *(f"{c} [{units.get(c, '-')}]" for c in cols)],
            [
                [lab, str(int(r["failures"])), *(fmt.sig(r[c]) for c in cols)]
                for lab, r in fe.iterrows()
            ],
            "Median over the failed solves of each solver of the largest per-goal error "
            "(position, orientation, ...) and of the largest violation; – where none failed.",
            numeric=set(range(1, len(cols) + 2)),
        ),
    ]
    st = setup_times(res)
    has_setup = "total_setup" in st.columns
    blocks += [
        Heading(3, "Setup and build times"),
        Table(
            [
                "solver",
                "solves",
                *(["total setup [ms]", "largest setup [ms]"] if has_setup else []),
                "median solve [ms]",
            ],
            [
                [
                    lab,
                    str(int(r["solves"])),
                    *([fmt.ms(r["total_setup"]), fmt.ms(r["max_setup"])] if has_setup else []),
                    fmt.ms(r["median_solve"]),
                ]
                for lab, r in st.iterrows()
            ],
            "Preparing a back end for a problem (compilation, solver construction) is timed as "
            "setup, apart from the solves; a prepared back end is reused for later solves.",
            numeric=set(range(1, 5 if has_setup else 3)),
        ),
    ]
    blocks += time_split_blocks(res)
    bt = build_times(res)
    if len(bt):
        keys = [c for c in ("figure", "goal_set") if c in bt.columns]
        blocks.append(
            Table(
                [*(k.replace("_", " ") for k in keys), "builds", "total build [ms]"],
                [
                    [*(str(r[k]) for k in keys), str(int(r["builds"])), fmt.ms(r["total_build"])]
                    for _, r in bt.iterrows()
                ],
                "Building the NLP of a figure × goal set (symbols, CasADi functions) is timed "
                "once per build and not included in any solve or setup time.",
                numeric={len(keys), len(keys) + 1},
            )
        )
    return blocks


def time_split_blocks(res: pd.DataFrame) -> list[Block]:
    """Where the solve time goes: function evaluations against the back end's own work."""
    ts = time_split(res)
    if ts.empty:
        return []
    blocks: list[Block] = [Heading(3, "Where the time goes")]
    timed = ts[ts["timed"] > 0]
    untimed = ts[ts["timed"] == 0]["solver_label"].tolist()
    if timed.empty:
        return blocks + [
            Note(
                "No solve's evaluations were timed: back ends on CasADi's nlpsol (IPOPT, SQP, "
                "fatrop) report theirs, the others with `time_evals = true` in [experiment]."
            )
        ]
    blocks.append(
        Table(
            [
                "solver",
                "timed solves",
                "median solve [ms]",
                "median in evaluations [ms]",
                "in evaluations [%]",
                "largest parts (share of the solve time)",
            ],
            [
                [
                    r.solver_label,
                    f"{r.timed}/{r.solves}",
                    fmt.ms(r.median_solve),
                    fmt.ms(r.median_eval),
                    fmt.pct(r.eval_share, 0),
                    r.parts or "–",
                ]
                for r in timed.itertuples()
            ],
            "A solve's time split into CasADi function evaluations (f, gradient, Hessian, "
            "Jacobians, the residual; CasADi's per-function `t_wall_*` for nlpsol back ends, each "
            "buffered call timed for the others) and the back end's own work (its linear algebra, "
            "QPs, line search and bookkeeping, and the history callback); the share is the median "
            "over solves of evaluation time / solve time. Timing each call adds about 0.3 µs to "
            "it.",
            numeric={1, 2, 3, 4},
        )
    )
    if untimed:
        blocks.append(
            Paragraph(
                f"Not timed: {', '.join(untimed)} (a back end with its own loop is timed with "
                f"`time_evals = true`)."
            )
        )
    return blocks


def _budget_text(max_iter: float, time_limit: float) -> str:
    its = "no iteration cap" if math.isnan(max_iter) else f"at most {max_iter:.0f} iterations"
    tl = "no time limit" if math.isnan(time_limit) else f"{time_limit:g} s"
    return f"{its} and {tl} per solve"


def budget_blocks(res: pd.DataFrame) -> list[Block]:
    """The budget every solver ran with (the same for all unless an entry set its own), and a note
    for each solver whose failures stopped on its iteration cap."""
    b = budgets(res)
    if b.empty:
        return []
    pairs = list(zip(b["max_iter"], b["time_limit"], strict=True))
    common = max(set(pairs), key=pairs.count, default=None)
    if len(set(pairs)) == 1:
        text = f"Budget: every solver ran with the same budget, {_budget_text(*common)}."
    else:
        others = [
            f"{lab}: {_budget_text(m, t)}"
            for lab, m, t in zip(b.index, b["max_iter"], b["time_limit"], strict=True)
            if (m, t) != common
        ]
        text = (
            f"Budget: {_budget_text(*common)} for every solver but {len(others)}, whose entries "
            f"set their own ({'; '.join(others)})."
        )
    text += (
        " An iteration is each back end's own (an IPOPT or SQP iteration, a CCD or FABRIK sweep "
        "over the joints, NLopt's evals_per_iter evaluations; summed over the attempts of "
        "restarts)."
    )
    blocks: list[Block] = [Paragraph(text)]
    caps = cap_stops(res)
    for lab, r in caps[caps["at_cap"] > 0].iterrows():
        blocks.append(
            Note(
                f"{lab} stopped on its iteration cap (max_iter = {r['max_iter']:.0f}) in "
                f"{int(r['at_cap'])} of its {int(r['solves'])} solves ({int(r['at_cap'])} of its "
                f"{int(r['failures'])} failures): its success rate is bounded by the budget, "
                f"not only by its method."
            )
        )
    return blocks
