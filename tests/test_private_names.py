"""No module reaches into another's private names: in the package and the studies, an
``_underscore`` attribute is only read on ``self``, ``cls`` or ``super()``, where the module itself
defines that name (a method or attribute of its own classes), or on a third-party module (such as
``argparse._SubParsersAction``); and nothing imports an ``_underscore`` name from an nlpik
module."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted([*(ROOT / "src" / "nlpik").rglob("*.py"), *(ROOT / "experiments").rglob("*.py")])


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def offences(path: Path) -> list[str]:
    """``file:line: what`` for every use of another module's private name in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    external = set()  # names bound to third-party modules or objects
    own = set()  # private names this module defines (methods, class attributes, self._x = ...)
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            own.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if not a.name.startswith("nlpik"):
                    external.add((a.asname or a.name).split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.module:
            if not node.module.startswith("nlpik"):
                external.update(a.asname or a.name for a in node.names)
            else:
                out += [
                    f"{path.relative_to(ROOT)}:{node.lineno}: imports {a.name} from {node.module}"
                    for a in node.names
                    if _private(a.name)
                ]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in own:
            base = node.value
            if isinstance(base, ast.Name) and base.id in {"self", "cls"} | external:
                continue
            if (
                isinstance(base, ast.Call)
                and isinstance(base.func, ast.Name)
                and base.func.id == "super"
            ):
                continue
            out.append(
                f"{path.relative_to(ROOT)}:{node.lineno}: reads .{node.attr} of {ast.unparse(base)}"
            )
    return out


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(ROOT)) for p in FILES])
def test_no_module_uses_another_modules_private_names(path):
    assert offences(path) == []


def test_the_check_finds_a_planted_offence(tmp_path):
    planted = ROOT / "src" / "nlpik" / "_planted_for_the_test.py"
    planted.write_text(
        "from nlpik.solvers.base import _REGISTRY\n\n\ndef f(problem):\n    return problem._cache\n"
    )
    try:
        found = offences(planted)
    finally:
        planted.unlink()
    assert len(found) == 2 and "_REGISTRY" in found[0] and "._cache of problem" in found[1]
