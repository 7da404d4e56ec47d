"""What the commands share: the FIGURE argument, the figure options, and the joint vector.

Every command that loads a figure takes FIGURE (a built-in name or a file) with ``--floating``
(and ``--free-mimic``); every command that takes a pose reads it from ``--q``/``--q-file`` and
``--joint NAME=VALUE`` through :func:`resolve_q`.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import sys
from pathlib import Path

import numpy as np

from nlpik.errors import FigureError, NlpikError, choices


def add_figure_argument(p: argparse.ArgumentParser) -> None:
    """The positional FIGURE argument every command that loads a figure takes."""
    p.add_argument(
        "figure",
        metavar="FIGURE",
        help="built-in name (chain-7, humanoid, ...) or a .urdf/.xml (MJCF)/.bvh/.toml file",
    )


def add_figure_options(p: argparse.ArgumentParser, mimic: bool = True) -> None:
    """The options of every command that loads a figure: ``--floating`` (and ``--free-mimic``)."""
    p.add_argument(
        "--floating",
        action="store_true",
        help="put the figure on a free root for whole-body IK: root_xyz (3 "
        "translations) and root_rot (a ball joint, 3 rotation-vector coordinates, "
        "no gimbal lock); built-in, URDF and TOML figures (a BVH root has its own "
        "channels)",
    )
    if mimic:
        p.add_argument(
            "--free-mimic",
            action="store_true",
            help="keep a URDF's (or TOML figure's) mimic joints free coordinates "
            "instead of following the joint they mimic",
        )


def figure_options(args: argparse.Namespace) -> dict:
    """The :func:`~nlpik.figure.io.load_figure` options of :func:`add_figure_options`' flags."""
    out: dict = {}
    if getattr(args, "floating", False):
        out["floating_base"] = True
    if getattr(args, "free_mimic", False):
        out["mimic"] = False
    return out


def load_named_figure(spec: str, **options):
    """:func:`~nlpik.figure.io.load_figure` with ``options`` (:func:`figure_options`).

    A missing loader becomes a one-line error.
    """
    from nlpik.figure.io import load_figure

    try:
        return load_figure(spec, **options)
    except NlpikError:
        raise
    except (ImportError, OSError) as exc:
        raise FigureError(f"figure {spec!r} is unavailable: {type(exc).__name__}: {exc}") from None


def parse_value(text: str, what: str) -> float:
    """A float from ``text``; a ``deg`` suffix converts degrees to radians."""
    s = text.strip()
    scale = 1.0
    if s.lower().endswith("deg"):
        s, scale = s[:-3].strip(), math.pi / 180.0
    try:
        return float(s) * scale
    except ValueError:
        raise FigureError(f"{what}: {text!r} is not a number") from None


def parse_q_list(text: str, figure) -> np.ndarray:
    """The joint vector from ``--q`` text ``v1,v2,...``; checks length and finiteness."""
    parts = [t for t in text.replace(";", ",").split(",")]
    if parts and parts[-1].strip() == "":
        parts = parts[:-1]  # allow a trailing comma
    values = np.array([parse_value(t, f"--q entry {i}") for i, t in enumerate(parts)])
    return check_joint_vector(values, figure, "--q")


def load_q_file(path: Path, figure) -> np.ndarray:
    """The joint vector stored in a ``.npy`` or text file (commas or whitespace), or under the key
    ``q`` of a ``.json``/``.toml`` file (as ``nlpik drag`` saves a pose)."""
    if not path.exists():
        raise FigureError(f"--q-file {path}: no such file")
    if path.suffix.lower() in (".json", ".toml"):
        return check_joint_vector(_q_from_document(path, figure), figure, f"--q-file {path}")
    try:
        if path.suffix.lower() == ".npy":
            a = np.load(path, allow_pickle=False)
        else:
            text = path.read_text()
            a = np.loadtxt(path, delimiter="," if "," in text else None, ndmin=1)
    except (OSError, ValueError) as exc:
        raise FigureError(f"--q-file {path}: cannot read a joint vector: {exc}") from None
    a = np.asarray(a, dtype=float)
    if a.ndim > 1:
        if a.shape[0] != 1 and a.ndim == 2 and a.shape[1] == 1:
            a = a.T
        if a.shape[0] != 1:
            raise FigureError(
                f"--q-file {path}: holds {a.shape[0]} rows (shape {a.shape}); fk takes one joint "
                "vector"
            )
        a = a.reshape(-1)
    return check_joint_vector(a, figure, f"--q-file {path}")


def _q_from_document(path: Path, figure) -> np.ndarray:
    """``q`` of a JSON/TOML pose file; its ``dof_names``, if present, must be the figure's."""
    import tomllib

    try:
        text = path.read_text()
        doc = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (OSError, ValueError) as exc:  # TOMLDecodeError and JSONDecodeError are ValueErrors
        raise FigureError(f"--q-file {path}: cannot read: {exc}") from None
    if not isinstance(doc, dict) or "q" not in doc:
        raise FigureError(
            f"--q-file {path}: expected a table with a key 'q' (a list of {figure.dof} numbers)"
        )
    names = doc.get("dof_names")
    if names is not None and list(names) != list(figure.dof_names):
        raise FigureError(
            f"--q-file {path}: dof_names do not match figure {figure.name!r} "
            f"(saved for {doc.get('figure', 'another figure')!r}?)"
        )
    try:
        return np.asarray(doc["q"], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise FigureError(f"--q-file {path}: 'q' must be a list of numbers") from None


def check_joint_vector(q: np.ndarray, figure, what: str) -> np.ndarray:
    """``q`` if it has ``figure.dof`` finite entries; else an error naming the bad entries."""
    if q.shape != (figure.dof,):
        raise FigureError(
            f"{what} has {q.size} values; figure {figure.name!r} needs {figure.dof} "
            f"(one per coordinate: {choices(figure.dof_names, limit=8)})"
        )
    bad = np.flatnonzero(~np.isfinite(q))
    if bad.size:
        names = [f"{figure.dof_names[i]} (entry {i}) = {q[i]}" for i in bad[:5]]
        raise FigureError(f"{what} has non-finite values: {', '.join(names)}")
    return q


def apply_sets(q: np.ndarray, figure, assignments: list[str]) -> np.ndarray:
    """Copy of ``q`` with ``NAME=VALUE`` assignments applied (a joint name takes one value per
    axis)."""
    q = q.copy()
    for item in assignments:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise FigureError(
                f"--set {item!r}: expected NAME=VALUE, e.g. --set {figure.dof_names[0]}=0.5"
                if figure.dof
                else f"--set {item!r}: figure {figure.name!r} has no coordinates"
            )
        if name in figure.dof_index:
            idx = [figure.dof_index[name]]
        elif name in figure.mimics:
            k = figure.mimics[name][0]
            source = figure.dof_names[k]
            raise FigureError(
                f"--set {item!r}: joint {name!r} mimics {source!r} and has no "
                f"coordinate of its own; set {source!r} (or load the figure with "
                "--free-mimic)"
            )
        elif name in figure.joint_index and figure.joint(name).dof > 0:
            sl = figure.dof_slice(name)
            idx = list(range(sl.start, sl.stop))
        else:
            close = difflib.get_close_matches(name, figure.dof_names, n=3, cutoff=0.6)
            hint = f"did you mean {choices(close)}? " if close else ""
            raise FigureError(
                f"--set {item!r}: figure {figure.name!r} has no coordinate {name!r}; {hint}"
                f"valid: {choices(figure.dof_names, limit=len(figure.dof_names))}"
            )
        values = [parse_value(v, f"--set {name}") for v in value.split(",")]
        if len(values) != len(idx):
            raise FigureError(
                f"--set {item!r}: {name!r} has {len(idx)} coordinate(s); got {len(values)} value(s)"
            )
        for i, v in zip(idx, values, strict=True):
            if not math.isfinite(v):
                raise FigureError(
                    f"--set {item!r}: value for {figure.dof_names[i]!r} is not finite"
                )
            q[i] = v
    return q


def resolve_q(args: argparse.Namespace, figure) -> np.ndarray:
    """The joint vector the ``fk`` arguments describe."""
    if args.q is not None:
        q = parse_q_list(args.q, figure)
    elif args.q_file is not None:
        q = load_q_file(args.q_file, figure)
    else:
        q = figure.rest.copy()
    return apply_sets(q, figure, args.set)


def console():
    """A rich console on stdout (wide rows instead of wrapped cells when piped)."""
    from rich.console import Console

    # A pipe or captured stream gets wide rows instead of wrapped cells.
    return Console(file=sys.stdout, width=None if sys.stdout.isatty() else 200, highlight=False)
