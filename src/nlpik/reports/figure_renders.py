"""The figures of a benchmark report, rendered: each figure's rest pose beside a solved pose.

For every figure a run names (in the report's figure order), :func:`figure_blocks` loads the
figure as the run's config resolved it (run.json), picks the first successful solve by case id
(else the one with the lowest objective), regenerates that case's goals from the config (targets
come from their recorded seeds) and draws rest | solved with the goal markers.  Whatever cannot
be done here — no rendering, a figure file gone, a config that no longer loads — becomes a
one-line note instead of an image, so a report is always written.
"""

from __future__ import annotations

import math

import numpy as np

from nlpik.reports.document import Block, Heading, Image, Note, Paragraph

#: Figures drawn per report at most (the smallest and largest by DoF are kept).
MAX_FIGURES = 8
SIZE = (1600, 600)  # wide enough for a paper column pair, with a legend per panel


def figure_blocks(data, size=SIZE) -> list[Block]:
    """A heading, then one image (or a note) per figure of ``data``.

    ``data`` is a :class:`~nlpik.reports.run_data.RunData`.
    """
    from nlpik.reports.plots.base import figure_order
    from nlpik.viz.backend import rendering_problem

    res = data.results
    blocks: list[Block] = [Heading(2, "Figures")]
    problem = rendering_problem()
    if problem:
        return blocks + [Note(f"The figures are not drawn here: {problem}.")]
    labels = list(figure_order(res))
    if len(labels) > MAX_FIGURES:
        blocks.append(Note(f"{MAX_FIGURES} of {len(labels)} figures are drawn."))
        labels = labels[: MAX_FIGURES // 2] + labels[len(labels) - MAX_FIGURES // 2 :]
    blocks.append(
        Paragraph(
            "Each figure at its rest pose (left) and at a solved pose (right) with that "
            "case's goals; the side panel of each picture lists every goal with its error, "
            "green where met and magenta where missed, and keys the joints' colours: grey in "
            "mid-range, orange near and red at a limit."
        )
    )
    cases = _CaseIndex(data.meta)
    for label in labels:
        try:
            blocks += _figure_block(label, res[res["figure"] == label], data.meta, cases, size)
        except Exception as exc:  # noqa: BLE001 - a report is written whatever one figure does
            blocks.append(Note(f"Figure {label!r} is not drawn: {type(exc).__name__}: {exc}"))
    return blocks


def _figure_block(label: str, rows, meta: dict, cases: _CaseIndex, size) -> list[Block]:
    from nlpik.viz.image import png_bytes, render_pair

    figure = _load(label, meta)
    row = _pick(rows)
    notes: list[Block] = []
    if row is None:
        q, goals, what = figure.rest, None, "no solve returned a joint vector"
    else:
        q = figure.check_q(np.asarray(row["q"], dtype=float))
        goals, why = cases.goals(row, figure)
        outcome = "solved" if bool(row["success"]) else f"best attempt ({row['status']})"
        what = f"{outcome}: {row['solver_label']}, {row['goal_set']} target {row['target']}"
        if goals is None:
            notes.append(Note(f"{label}: the goals of {row['case_id']} are not drawn: {why}."))
    img = render_pair(figure, figure.rest, q, goals, size, captions=("rest pose", what))
    slug = "".join(c if c.isalnum() else "-" for c in label)
    caption = f"{label} ({figure.dof} DoF): rest pose and {what}" + (
        f" (case `{row['case_id']}`)." if row is not None else "."
    )
    return [
        Heading(3, f"Figure: {label}"),
        Image(f"figure-{slug}", f"{label} rendered", png_bytes(img), caption),
        *notes,
    ]


def _load(label: str, meta: dict):
    from nlpik.figure.io import load_figure

    for spec in (meta.get("config_resolved") or {}).get("figures", []):
        if spec.get("label") == label:
            return load_figure(spec["source"], **(spec.get("params") or {}))
    return load_figure(label)  # a run without run.json: the label is usually the built-in name


def _pick(rows):
    """The first successful row by case id with a joint vector, else the lowest objective."""
    if "q" not in rows.columns:
        return None
    ok = rows[
        rows["q"].map(lambda v: v is not None and len(v) > 0 and bool(np.all(np.isfinite(v))))
    ]
    if ok.empty:
        return None
    solved = ok[ok["success"].astype(bool)]
    if len(solved):
        return solved.sort_values("case_id").iloc[0]
    obj = ok["objective"].map(lambda v: math.inf if v is None or not np.isfinite(v) else v)
    return ok.loc[obj.idxmin()]


class _CaseIndex:
    """The run's problems by (figure label, goal set), from the config in run.json (lazily).

    A case's goals depend on its problem and target only, not on its solver: a config whose
    solver tables no longer validate (a setting a back end has since dropped) is read again with
    one plain solver, so the goals of an old run can still be drawn.
    """

    def __init__(self, meta: dict) -> None:
        self.meta = meta
        self._problems: dict | None = None
        self._error = ""

    def goals(self, row, figure) -> tuple[list | None, str]:
        """((goal, hard) pairs of ``row``'s case, "") or (None, why not)."""
        if self._problems is None:
            self._expand()
        spec = (self._problems or {}).get((row["figure"], row["goal_set"]))
        if spec is None:
            return None, self._error or f"case {row['case_id']!r} is not in the run's config"
        from nlpik.experiments.worker import target_goals

        soft, hard = target_goals(spec, figure, int(row["target"]))
        return [(g, False) for g in soft] + [(g, True) for g in hard], ""

    def _expand(self) -> None:
        self._problems = {}
        text, path = self.meta.get("config_given"), self.meta.get("config_path")
        if not text or not path:
            self._error = "run.json holds no config"
            return
        from nlpik.experiments.cases import expand
        from nlpik.experiments.config import load_config

        overrides = tuple(self.meta.get("overrides") or ())
        for extra in ((), ('solvers=[{ name = "ipopt" }]',)):
            try:
                config = load_config(path, overrides + extra, text=text)
                self._problems = {c.key: c.problem for c in expand(config)}
                self._error = ""
                return
            except Exception as exc:  # noqa: BLE001 - e.g. a figure file the config names is gone
                if not self._error:
                    self._error = (
                        f"the run's config does not load here ({type(exc).__name__}: {exc})"
                    )
