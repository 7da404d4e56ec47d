"""``--set key=value`` overrides of a config's TOML data, by dotted key path.

``experiment.time_limit=5``, ``goal_sets.0.targets=3``, ``solvers.1.settings.max_iter=50``
(``solvers[1].settings.max_iter`` works too).  The value is parsed as a TOML value (``5``,
``0.5``, ``true``, ``"text"``, ``[1, 2]``, ``{a = 1}``); anything that does not parse is taken
as a bare string, so ``experiment.name=trial`` needs no quotes.
"""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path
from typing import Any

from nlpik.config.validate import Source, join, type_name
from nlpik.errors import ConfigError


def parse_value(text: str) -> Any:
    """A TOML value from ``text``, or ``text`` itself when it is not TOML."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def split_path(key: str) -> list[str | int]:
    """``"solvers[1].settings.max_iter"`` or ``"solvers.1.settings.max_iter"`` →
    ``["solvers", 1, "settings", "max_iter"]``."""
    parts: list[str | int] = []
    for piece in re.sub(r"\[(\d+)\]", r".\1", key).split("."):
        if not piece:
            raise ConfigError(f"--set {key}: empty part in the key path")
        parts.append(int(piece) if piece.isdigit() else piece)
    return parts


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...], src: Source) -> dict:
    """A copy of ``data`` with every ``key=value`` override applied, in order."""
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(
                f"--set {item!r}: expected KEY=VALUE, e.g. experiment.time_limit=5 or "
                "solvers.0.settings.max_iter=50"
            )
        parts = split_path(key)
        node: Any = data
        path = ""
        for j, part in enumerate(parts):
            last = j == len(parts) - 1
            if isinstance(part, int):
                if not isinstance(node, list):
                    raise src.error(
                        path,
                        f"--set {key}: {path or 'the top level'} is a {type_name(node)}, not an "
                        "array; index it by key",
                    )
                if not 0 <= part < len(node):
                    raise src.error(
                        path,
                        f"--set {key}: index {part} is out of range; {path} has {len(node)} "
                        "entries " + (f"(valid indices 0..{len(node) - 1})" if node else ""),
                    )
            else:
                if not isinstance(node, dict):
                    raise src.error(
                        path, f"--set {key}: {path} is a {type_name(node)}, not a table"
                    )
                if not last and part not in node:
                    # Create intermediate tables ([experiment] may be absent); validation then
                    # judges the keys.
                    node[part] = [] if isinstance(parts[j + 1], int) else {}
            path = join(path, part)
            if last:
                node[part] = parse_value(text.strip())
            else:
                node = node[part]
    return data


def read_config(
    path: str | Path, overrides, text: str | None, what: str = "config"
) -> tuple[Path, Source, str, dict]:
    """(path, its Source, its text, its TOML data with ``overrides`` applied) of a config file;
    ``text`` stands for the file's contents when given.  Unreadable files and invalid TOML are a
    one-line :class:`ConfigError` naming the file (``what``: the kind of config, for the
    message)."""
    path = Path(path)
    src = Source(str(path))
    if text is None:
        try:
            text = path.read_text()
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    return path, src, text, apply_overrides(data, list(overrides), src)
