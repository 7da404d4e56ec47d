"""The registry of goal kinds: every kind's class by its ``kind`` name.

A goal module registers its class with :func:`register_goal`; ``nlpik/goals/__init__.py`` imports
every goal module, so the registry is complete whenever :mod:`nlpik.goals` is imported.  The
parsers, the target generators, the problem builder and the experiment configs look kinds up here.
"""

from __future__ import annotations

from typing import TypeVar

from nlpik.errors import GoalError, choices, did_you_mean
from nlpik.goals.base import Goal

#: Goal classes by kind, in registration order.
GOAL_KINDS: dict[str, type[Goal]] = {}

G = TypeVar("G", bound=type[Goal])


def register_goal(cls: G) -> G:
    """Class decorator: make a goal kind known by its ``kind``."""
    if not cls.kind or cls.kind == Goal.kind:
        raise GoalError(f"{cls.__name__} sets no kind")
    if cls.kind in GOAL_KINDS and GOAL_KINDS[cls.kind] is not cls:
        raise GoalError(
            f"goal kind {cls.kind!r} is registered twice ({GOAL_KINDS[cls.kind].__name__} "
            f"and {cls.__name__})"
        )
    GOAL_KINDS[cls.kind] = cls
    return cls


def goal_kind(kind, where: str = "goal") -> type[Goal]:
    """The class of goal kind ``kind``; the error names the valid kinds (and the closest)."""
    try:
        return GOAL_KINDS[kind]
    except (KeyError, TypeError):
        raise GoalError(
            f"{where}: unknown goal kind {kind!r}; valid kinds: {choices(GOAL_KINDS)}"
            f"{did_you_mean(kind, GOAL_KINDS)}"
        ) from None


def template_keys() -> dict[str, int]:
    """Every key a goal template may hold beside kind, site and weight, over all kinds."""
    out: dict[str, int] = {}
    for cls in GOAL_KINDS.values():
        out.update(cls.template_keys)
    return out
