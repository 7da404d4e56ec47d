"""Small helpers that read plain TOML data with precise errors: file, key path, what is valid.

A :class:`Table` wraps one TOML table at a key path (``solvers[2].settings``).  It refuses
unknown keys up front (with a "did you mean" hint), and :meth:`Table.get` checks each value's
type and range, so every :class:`~nlpik.errors.ConfigError` names the file, the full key path
and what would have been accepted.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

from nlpik.errors import ConfigError, choices, did_you_mean

_REQUIRED = object()


def type_name(value: Any) -> str:
    """A TOML-ish name for the type of ``value`` (for messages)."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, dict):
        return "table"
    if isinstance(value, (list, tuple)):
        return "array"
    return type(value).__name__


def join(path: str, key: str | int) -> str:
    """``join("solvers", 2) == "solvers[2]"``,
    ``join("solvers[2]", "name") == "solvers[2].name"``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


class Source:
    """Where config text came from: formats ``file: path: message`` errors."""

    def __init__(self, file: str) -> None:
        self.file = file

    def error(self, path: str, message: str) -> ConfigError:
        """A ConfigError naming the file and key path."""
        where = f"{self.file}: {path}" if path else self.file
        return ConfigError(f"{where}: {message}")


class Table:
    """One TOML table at ``path`` whose keys must be among ``keys``."""

    def __init__(self, src: Source, data: Any, path: str, keys: Iterable[str]) -> None:
        self.src, self.path, self.keys = src, path, tuple(keys)
        if not isinstance(data, dict):
            raise src.error(path, f"must be a table; got {type_name(data)} {data!r}")
        for key in data:
            if key not in self.keys:
                raise src.error(
                    join(path, key),
                    f"unknown key{did_you_mean(key, self.keys)}; valid keys: {choices(self.keys)}",
                )
        self.data = data

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def at(self, key: str) -> str:
        """The key path of ``key`` in this table."""
        return join(self.path, key)

    def error(self, key: str | None, message: str) -> ConfigError:
        """A ConfigError at ``key`` of this table (the table itself when ``key`` is None)."""
        return self.src.error(self.path if key is None else self.at(key), message)

    def get(
        self,
        key: str,
        kind: str,
        default: Any = _REQUIRED,
        check: Callable[[Any], str | None] | None = None,
    ) -> Any:
        """The value of ``key`` checked as ``kind`` (``str``, ``int``, ``float``, ``bool``,
        ``table``, ``list``, ``any``); ``check(value)`` returns an error message or None."""
        if key not in self.data:
            if default is _REQUIRED:
                raise self.error(None, f"missing required key {key!r}")
            return default
        value = self.data[key]
        value = coerce(self.src, self.at(key), value, kind)
        if check is not None:
            problem = check(value)
            if problem:
                raise self.error(key, f"{problem}; got {value!r}")
        return value


def coerce(src: Source, path: str, value: Any, kind: str) -> Any:
    """``value`` checked as ``kind``; ints are accepted (and converted) where floats are wanted."""
    ok = {
        "str": isinstance(value, str),
        "int": isinstance(value, int) and not isinstance(value, bool),
        "float": isinstance(value, (int, float)) and not isinstance(value, bool),
        "bool": isinstance(value, bool),
        "table": isinstance(value, dict),
        "list": isinstance(value, list),
        "any": True,
    }
    if kind not in ok:
        raise ValueError(f"unknown kind {kind!r}")
    if not ok[kind]:
        want = {
            "str": "a string",
            "int": "an integer",
            "float": "a number",
            "bool": "true or false",
            "table": "a table",
            "list": "an array",
        }[kind]
        raise src.error(path, f"must be {want}; got {type_name(value)} {value!r}")
    if kind == "float":
        value = float(value)
        if math.isnan(value):
            raise src.error(path, "must be a number, not NaN")
    return value


def positive(value: float) -> str | None:
    """Check: > 0."""
    return None if value > 0 else "must be > 0"


def non_negative(value: float) -> str | None:
    """Check: >= 0."""
    return None if value >= 0 else "must be >= 0"


def one_of(valid: Iterable[str]) -> Callable[[Any], str | None]:
    """Check: one of ``valid``."""
    valid = tuple(valid)
    return lambda v: (
        None if v in valid else f"must be one of {choices(valid)}{did_you_mean(v, valid)}"
    )


def numbers(src: Source, path: str, value: Any, n: int | None = None) -> tuple[float, ...]:
    """An array of ``n`` finite numbers (any length when ``n`` is None)."""
    if not isinstance(value, list) or not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in value
    ):
        raise src.error(path, f"must be an array of numbers; got {value!r}")
    if n is not None and len(value) != n:
        raise src.error(path, f"must have {n} numbers; got {len(value)}")
    if not all(math.isfinite(x) for x in value):
        raise src.error(path, f"must be finite; got {value!r}")
    return tuple(float(x) for x in value)


def unique(
    src: Source, items: list[tuple[str, str]], what: str, fix: str = "names must be unique"
) -> None:
    """Raise when a name repeats (``items`` are (key path, name)); ``what`` says what the names
    are."""
    seen: dict[str, str] = {}
    for path, name in items:
        if name in seen:
            raise src.error(path, f"{what} {name!r} is used twice ({seen[name]} and {path}); {fix}")
        seen[name] = path


def tolerances(src: Source, t: Table, key: str) -> dict:
    """The success-tolerance table at ``key`` (a measure of :mod:`nlpik.measures` each),
    each > 0."""
    from nlpik.measures import MEASURES

    tol = Table(src, t.get(key, "table", {}), t.at(key), tuple(MEASURES))
    return {k: tol.get(k, "float", check=positive) for k in tol.data}
