"""The packages of nlpik import only downward: each package imports only packages of lower layers
(lazy imports inside functions included), so no two packages depend on each other.
"""

from __future__ import annotations

import ast
from pathlib import Path

import nlpik

#: From the bottom up; packages on one line are peers and must not import each other.
LAYERS = (
    ("errors", "measures", "compiled", "files"),
    ("spatial", "config"),
    ("figure",),
    ("kinematics", "collision"),
    ("goals",),
    ("problem",),
    ("solvers",),
    ("batch",),
    ("viz",),
    ("experiments", "motion"),
    ("reports",),
    ("cli",),
    ("__main__",),
)
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}
ROOT = Path(nlpik.__file__).parent


def _imports(path: Path) -> set[str]:
    """The nlpik packages (first component below ``nlpik``) that ``path`` imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + (
                [f"nlpik.{a.name}" for a in node.names] if node.module == "nlpik" else []
            )
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "nlpik" and len(parts) > 1:
                out.add(parts[1])
    return out


def test_every_package_is_in_a_layer():
    packages = {p.stem if p.is_file() else p.name for p in ROOT.iterdir()}
    packages = {p for p in packages if not p.startswith(("_", ".")) or p == "__main__"}
    packages -= {"data", "py", "__pycache__"}
    assert packages <= set(RANK), f"not in LAYERS: {sorted(packages - set(RANK))}"


def test_packages_import_only_lower_layers():
    wrong = []
    for path in sorted(ROOT.rglob("*.py")):
        own = path.relative_to(ROOT).parts[0].removesuffix(".py")
        if own == "__init__":
            continue
        for other in _imports(path) - {own}:
            if RANK.get(other, -1) >= RANK[own]:
                wrong.append(f"{path.relative_to(ROOT)} imports nlpik.{other}")
    assert not wrong, "imports that do not run downward:\n" + "\n".join(wrong)
