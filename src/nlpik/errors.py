"""Exceptions: one base class, each message names the offending item and the valid choices."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class NlpikError(Exception):
    """Base class of every error nlpik raises on purpose."""


class SpatialError(NlpikError, ValueError):
    """Bad input to the spatial math: wrong array shapes, zero quaternions or axes."""


class FigureError(NlpikError, ValueError):
    """A figure (tree of joints) is malformed: duplicate names, unknown parent, bad limits."""


class FileFormatError(NlpikError, ValueError):
    """A URDF, BVH or TOML file could not be read; the message names file, element or line."""


class GoalError(NlpikError, ValueError):
    """A goal is malformed: unknown site, non-finite target, negative weight."""


class ProblemError(NlpikError, ValueError):
    """An IK problem cannot be built: empty goal set, infeasible or mis-sized constraints."""


class SolverError(NlpikError, RuntimeError):
    """A solver back end is unknown, unavailable, or failed in strict mode."""


class BatchError(NlpikError, ValueError):
    """Bad input to a batch solve (targets of the wrong width, non-finite rows, a results file of
    another batch); the message names the rows or the setting and what is valid."""


class MotionError(NlpikError, ValueError):
    """Bad motion input (paths, velocity curves, keyframes, clips, motion configs); the message
    names the item or key, what is wrong and what is valid."""


class ConfigError(NlpikError, ValueError):
    """An experiment config is malformed; the message names the file and key path."""


def choices(names: Iterable[str], limit: int = 20) -> str:
    """Format valid names for an error message, shortening long lists."""
    names = list(names)
    shown = ", ".join(repr(n) for n in names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names)} in all)"
    return shown or "(none)"


def did_you_mean(name: str, valid: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the valid name closest to a misspelt ``name``, else ``""``."""
    close = difflib.get_close_matches(str(name), [str(v) for v in valid], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def closest(name: str, valid: Iterable[str], limit: int = 20) -> str:
    """The valid names for a message about a misspelt ``name``: all of them when there are at most
    ``limit``, else the ``limit`` closest to ``name`` (most similar first) and how many there
    are."""
    names = [str(v) for v in valid]
    if len(names) <= limit:
        return choices(names, limit)
    near = difflib.get_close_matches(str(name), names, n=limit, cutoff=0.0)
    return ", ".join(repr(n) for n in near) + f", ... ({len(names)} in all; these are the closest)"


def unknown(what: str, name: str, valid: Iterable[str], limit: int = 20) -> str:
    """``unknown <what> 'name' (did you mean 'x'?); valid <what>s: ...`` (see :func:`closest`)."""
    valid = list(valid)
    return (
        f"unknown {what} {name!r}{did_you_mean(name, valid)}; valid: {closest(name, valid, limit)}"
    )
