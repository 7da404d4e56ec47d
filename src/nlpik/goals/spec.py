"""Goals from plain data: dicts (TOML tables) and the CLI's inline ``kind:site:...`` strings.

Each goal kind says how it is written (:attr:`~nlpik.goals.base.Goal.inline`,
:meth:`~nlpik.goals.base.Goal.from_table`); this module only reads the text and asks the kind.

TOML::

    [[goal]]
    kind = "pose"           # position, orientation, pose, aim, line, plane, halfspace, box, posture
    site = "right_hand"
    target = [0.3, -0.2, 1.1]
    quat = [1, 0, 0, 0]     # or x_axis / y_axis
    weight = 1.0
    hard = false            # a constraint instead of an objective term
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

from nlpik.errors import GoalError
from nlpik.goals.base import Goal, inline_numbers
from nlpik.goals.registry import GOAL_KINDS, goal_kind

#: Keys every goal table may hold besides its kind's fields (success tolerances are per problem
#: or goal set, not per goal).
COMMON_KEYS = ("kind", "hard")


def goal_from_dict(d: dict, where: str = "goal") -> tuple[Goal, bool]:
    """(goal, hard) from a table such as
    ``{"kind": "position", "site": "tip", "target": [...]}``."""
    if not isinstance(d, dict):
        raise GoalError(f"{where}: a goal must be a table; got {type(d).__name__}")
    kind = d.get("kind")
    cls = goal_kind(kind, where=f"{where}.kind")
    fields = set(cls.field_names())
    valid = fields | set(COMMON_KEYS) | set(cls.table_extras)
    unknown = sorted(set(d) - valid)
    for key in unknown:
        others = [k for k, c in GOAL_KINDS.items() if key in c.table_extras]
        if others:
            raise GoalError(f"{where}: {key!r} applies to {' and '.join(others)} goals, not {kind}")
    if unknown:
        raise GoalError(
            f"{where}: unknown key(s) {unknown} for a {kind} goal; valid: {sorted(valid)}"
        )
    hard = d.get("hard", False)
    if not isinstance(hard, bool):
        raise GoalError(f"{where}.hard: hard must be true or false; got {hard!r}")
    args = {k: v for k, v in d.items() if k not in COMMON_KEYS}
    try:
        goal = cls.from_table(args)
    except TypeError as exc:
        missing = sorted(
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.name not in args
        )
        raise GoalError(f"{where}: a {kind} goal needs {missing}: {exc}") from None
    except GoalError as exc:
        raise GoalError(f"{where}: {exc}") from None
    return goal, hard


def goal_to_dict(goal: Goal, hard: bool = False) -> dict:
    """The inverse of :func:`goal_from_dict` (plain lists, TOML-ready)."""
    d = goal.to_table()
    if hard:
        d["hard"] = True
    return d


def goals_from_toml(path: str | Path, figure=None) -> tuple[list[Goal], list[Goal]]:
    """(soft goals, hard goals) from the ``[[goal]]`` tables of a TOML file; with a ``figure``,
    each goal is also checked against it (:meth:`~nlpik.goals.base.Goal.check`), the error naming
    the file and the table."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise GoalError(f"{path}: cannot read goals: {exc}") from None
    tables = data.get("goal")
    if not isinstance(tables, list) or not tables:
        raise GoalError(f"{path}: no [[goal]] tables found")
    soft, hard = [], []
    for i, t in enumerate(tables):
        where = f"{path}: goal[{i}]"
        g, h = goal_from_dict(t, where=where)
        if figure is not None:
            try:
                g.check(figure)
            except GoalError as exc:
                raise GoalError(f"{where}: {exc}") from None
        (hard if h else soft).append(g)
    return soft, hard


def inline_forms() -> dict[str, str]:
    """The inline form of every kind that has one, by kind."""
    return {k: cls.inline for k, cls in GOAL_KINDS.items() if cls.inline}


def parse_goal(spec: str) -> tuple[Goal, bool]:
    """(goal, hard) from an inline spec such as ``pose:right_hand:0.3,0.2,1:1,0,0,0``.

    Append ``@W`` for a weight (``position:tip:1,0,0@2``) and ``!`` for a hard goal.  The forms
    are the kinds' :attr:`~nlpik.goals.base.Goal.inline`; each kind reads the parts after its
    name (:meth:`~nlpik.goals.base.Goal.parse_inline`: by default a site, then number groups of
    as many numbers as their placeholders name).
    """
    s = spec.strip()
    hard = s.endswith("!")
    s = s.rstrip("!")
    weight = 1.0
    if "@" in s:
        s, w = s.rsplit("@", 1)
        weight = inline_numbers(w, 1, "weight", spec)[0]
    parts = s.split(":")
    forms = inline_forms()
    kind = parts[0]
    if kind not in forms:
        raise GoalError(
            f"goal {spec!r}: unknown kind {kind!r}; inline forms: {'; '.join(forms.values())}"
        )
    return GOAL_KINDS[kind].parse_inline(parts[1:], weight, spec), hard
