"""What the commands share, defined once so that every command spells them alike.

* FIGURE (a built-in name or a file) with ``--floating``, ``--all-links`` (and
  ``--free-mimic``);
* the joint vector: ``--q V1,V2,...|rest|random:SEED``, ``--q-file FILE`` and
  ``--joint NAME=VALUE`` (one coordinate), read by :func:`resolve_q` — the pose to draw or
  evaluate, and the start of a command that solves;
* the solver: ``--solver NAME`` (default ``auto`` in every command that solves),
  ``--setting KEY=VALUE`` (one solver setting), ``--max-iter``, ``--time-limit``;
* ``--set KEY=VALUE`` is kept for config keys (``nlpik run``, ``nlpik animate``); elsewhere it is
  refused with the two names that replaced it.

A missing input file is :class:`InputFileError` (exit code 3).
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import sys
from pathlib import Path

import numpy as np

from nlpik.errors import FigureError, FileFormatError, GoalError, NlpikError, SolverError, choices

#: The back end of every command that solves, unless ``--solver`` says otherwise.
DEFAULT_SOLVER = "auto"
Q_FORMS = "'rest', 'random:SEED' or a comma-separated joint vector v1,v2,..."


class InputFileError(NlpikError, FileNotFoundError):
    """An input file or directory that does not exist or cannot be read (exit code 3)."""


def input_path(path, what: str) -> Path:
    """``path`` if it exists, else an :class:`InputFileError` naming ``what`` (``--goals``)."""
    path = Path(path)
    if not path.exists():
        raise InputFileError(f"{what} {path}: no such file or directory")
    return path


def add_figure_argument(p: argparse.ArgumentParser) -> None:
    """The positional FIGURE argument every command that loads a figure takes."""
    p.add_argument(
        "figure",
        metavar="FIGURE",
        help="built-in name (chain-7, humanoid, ...) or a .urdf/.xml (MJCF)/.bvh/.toml file",
    )


def add_figure_options(p: argparse.ArgumentParser, files: bool = True) -> None:
    """The options of every command that loads a figure: ``--floating``, ``--all-links`` (and
    ``--free-mimic``); ``files=False`` for a command of built-in figures only (``--floating``)."""
    p.add_argument(
        "--floating",
        action="store_true",
        help="put the figure on a free root for whole-body IK: root_xyz (3 "
        "translations) and root_rot (a ball joint, 3 rotation-vector coordinates, "
        "no gimbal lock); built-in, URDF and TOML figures (a BVH root has its own "
        "channels)",
    )
    if files:
        p.add_argument(
            "--all-links",
            action="store_true",
            help="make every link of a URDF a site (default: its root, leaf and frame links, "
            "e.g. tool0, flange, feet)",
        )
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
    if getattr(args, "all_links", False):
        out["all_links"] = True
    return out


def load_named_figure(spec: str, **options):
    """:func:`~nlpik.figure.io.load_figure` with ``options`` (:func:`figure_options`).

    A missing loader becomes a one-line error.
    """
    from nlpik.figure.io import load_figure

    try:
        return load_figure(spec, **options)
    except FileFormatError as exc:
        if Path(spec).suffix and not Path(spec).exists():  # after the options were checked
            raise InputFileError(str(exc)) from None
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
    input_path(path, "--q-file")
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
                f"--joint {item!r}: expected NAME=VALUE, e.g. --joint {figure.dof_names[0]}=0.5"
                if figure.dof
                else f"--joint {item!r}: figure {figure.name!r} has no coordinates"
            )
        if name in figure.dof_index:
            idx = [figure.dof_index[name]]
        elif name in figure.mimics:
            k = figure.mimics[name][0]
            source = figure.dof_names[k]
            raise FigureError(
                f"--joint {item!r}: joint {name!r} mimics {source!r} and has no "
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
                f"--joint {item!r}: figure {figure.name!r} has no coordinate {name!r}; {hint}"
                f"valid: {choices(figure.dof_names, limit=len(figure.dof_names))}"
            )
        values = [parse_value(v, f"--joint {name}") for v in value.split(",")]
        if len(values) != len(idx):
            raise FigureError(
                f"--joint {item!r}: {name!r} has {len(idx)} coordinate(s); "
                f"got {len(values)} value(s)"
            )
        for i, v in zip(idx, values, strict=True):
            if not math.isfinite(v):
                raise FigureError(
                    f"--joint {item!r}: value for {figure.dof_names[i]!r} is not finite"
                )
            q[i] = v
    return q


def resolve_q(args: argparse.Namespace, figure) -> np.ndarray:
    """The joint vector of ``--q`` / ``--q-file`` (default: the rest pose), then ``--joint``."""
    return resolve_q_description(args, figure)[0]


def resolve_q_description(args: argparse.Namespace, figure) -> tuple[np.ndarray, str]:
    """(joint vector, what it is: "rest", "random (seed 3)", "given", "from FILE")."""
    text = getattr(args, "q", None)
    if text is not None and text.strip() == "rest":
        text = None
    if text is not None and text.strip().startswith("random"):
        _, sep, seed = text.strip().partition(":")
        if not sep or not seed.strip().isdigit():
            raise FigureError(
                f"--q {text!r}: a random pose needs a seed, random:SEED (e.g. random:0); "
                f"valid forms: {Q_FORMS}"
            )
        q, what = figure.random_q(int(seed)), f"random (seed {int(seed)})"
    elif text is not None:
        if not any(c.isdigit() for c in text):
            raise FigureError(f"--q {text!r}: valid forms: {Q_FORMS}")
        q, what = parse_q_list(text, figure), "given"
    elif getattr(args, "q_file", None) is not None:
        q, what = load_q_file(args.q_file, figure), f"from {args.q_file}"
    else:
        q, what = figure.rest.copy(), "rest"
    joints = getattr(args, "joint", [])
    if joints:
        what += f" with {len(joints)} coordinate(s) set"
    return apply_sets(q, figure, joints), what


# ---- the shared options -----------------------------------------------------------------------
def add_pose_options(p: argparse.ArgumentParser, role: str = "the pose") -> None:
    """``--q``, ``--q-file`` and ``--joint``: the joint vector (``role``: what it is for)."""
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--q",
        metavar="Q",
        help=f"{role}: {Q_FORMS} (write --q=-0.5,... for a leading minus; default: rest)",
    )
    src.add_argument(
        "--q-file",
        metavar="FILE",
        type=Path,
        help=f"{role} from a .npy or text file, or the key q of a .json/.toml file "
        "(as nlpik drag saves one)",
    )
    p.add_argument(
        "--joint",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set one joint coordinate by name (a 'deg' suffix converts degrees; a multi-axis "
        "joint takes NAME=V1,V2,..); repeatable",
    )
    _renamed_set(p)


def add_goal_options(p: argparse.ArgumentParser, required: bool = False) -> None:
    """``--goal SPEC`` (repeatable) and ``--goals FILE.toml``."""
    p.add_argument(
        "--goal",
        action="append",
        default=[],
        metavar="SPEC",
        help="an inline goal, e.g. position:SITE:x,y,z or pose:SITE:x,y,z:qw,qx,qy,qz "
        "(forms: nlpik solve --help); append @W for a weight, ! for a hard goal; repeatable",
    )
    p.add_argument(
        "--goals", type=Path, metavar="FILE.toml", help="goals from the [[goal]] tables of a file"
    )
    p.add_argument(
        "--obstacle",
        action="append",
        default=[],
        metavar="SPEC",
        help="a world obstacle for the collision goal(s): sphere:x,y,z:r, capsule:x,y,z:x,y,z:r, "
        "box:x,y,z:hx,hy,hz[:qw,qx,qy,qz] or halfspace:nx,ny,nz:offset (the solid below "
        "n.x = offset); needs --goal collision[:d_min]; repeatable",
    )


def add_solver_options(p: argparse.ArgumentParser, default: str = DEFAULT_SOLVER) -> None:
    """``--solver``, ``--setting``, ``--max-iter`` and ``--time-limit``."""
    p.add_argument(
        "--solver",
        default=default,
        metavar="NAME",
        help=f"back end (default: {default}"
        + (", the compiled fast path where it applies, else IPOPT" if default == "auto" else "")
        + "; see 'nlpik solvers')",
    )
    p.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help='one solver setting; VALUE is read as JSON or TOML (1e-8, true, null, "text"), else '
        "as text; KEY.SUB=VALUE sets one entry of a table setting (options.mu_strategy=adaptive); "
        "repeatable (a back end's settings: nlpik solvers NAME)",
    )
    p.add_argument("--max-iter", type=int, metavar="N", help="iteration cap (the max_iter setting)")
    p.add_argument(
        "--time-limit", type=float, metavar="S", help="wall-clock limit of one solve [s]"
    )


# ---- reading the solver and goal options ------------------------------------------------------
def parse_setting_value(text: str):
    """A setting value: JSON (numbers, true/false, null, lists, objects), else a TOML value, else
    the text."""
    import tomllib

    try:
        return json.loads(text)
    except ValueError:
        pass
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_settings(items: list[str], cls) -> dict:
    """``--setting KEY=VALUE`` items as a settings dict; ``KEY.SUB=VALUE`` fills a table setting."""
    from nlpik.solvers import resolve_settings

    defaults = resolve_settings(cls, None)
    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SolverError(
                f"--setting {item!r}: expected KEY=VALUE, e.g. --setting tol=1e-8; "
                f"settings of {cls.name!r}: {choices(sorted(defaults), limit=60)}"
            )
        head, dot, sub = key.partition(".")
        val = parse_setting_value(value.strip())
        if dot and isinstance(defaults.get(head), dict):
            out[head] = {**defaults[head], **out.get(head, {}), sub: val}
        else:
            out[key] = val  # an unknown key is reported by resolve_settings with the valid ones
    return out


def read_goals(args: argparse.Namespace, figure=None) -> tuple[list, list]:
    """(soft goals, hard goals) from ``--goal`` specs and the ``--goals`` file (checked against
    ``figure`` when given)."""
    from nlpik.goals.spec import goals_from_toml, parse_goal

    soft, hard = [], []
    if args.goals is not None:
        s, h = goals_from_toml(input_path(args.goals, "--goals"), figure)
        soft += s
        hard += h
    for spec in args.goal:
        goal, is_hard = parse_goal(spec)
        (hard if is_hard else soft).append(goal)
    obstacles = getattr(args, "obstacle", [])
    if obstacles:
        soft, hard = with_obstacles(soft, obstacles), with_obstacles(hard, obstacles)
    if not soft and not hard:
        raise GoalError(
            "no goals: give --goal SPEC (e.g. --goal position:tip:0.5,0.2,0) or --goals FILE.toml"
        )
    if obstacles and not any(g.kind == "collision" for g in soft + hard):
        raise GoalError(
            "--obstacle needs a collision goal to keep the figure clear of it: add --goal "
            "collision[:d_min] (with ! for a hard constraint)"
        )
    return soft, hard


def with_obstacles(goals: list, specs: list[str]) -> list:
    """``goals`` with the ``--obstacle`` specs added to every collision goal; none: an error."""
    from nlpik.goals.collision import CollisionGoal

    if not any(isinstance(g, CollisionGoal) for g in goals):
        return goals
    return [g.with_obstacles(specs) if isinstance(g, CollisionGoal) else g for g in goals]


def settings_from_args(args: argparse.Namespace, cls) -> dict:
    """The settings of ``--setting``, ``--max-iter`` and ``--time-limit`` for back end ``cls``."""
    settings = parse_settings(args.setting, cls)
    if getattr(args, "max_iter", None) is not None:
        settings["max_iter"] = args.max_iter
    if getattr(args, "time_limit", None) is not None:
        settings["time_limit"] = args.time_limit
    return settings


class _Renamed(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(
            f"{option_string} {values} is not an option of this command: a joint coordinate is "
            "--joint NAME=VALUE, a solver setting --setting KEY=VALUE, the start pose --q "
            "(--set KEY=VALUE sets config keys in nlpik run and nlpik animate)"
        )


def _renamed_set(p: argparse.ArgumentParser) -> None:
    """The old ``--set`` (and ``--q0``) of the pose commands: a one-line pointer to the new."""
    p.add_argument("--set", action=_Renamed, help=argparse.SUPPRESS)
    p.add_argument("--q0", action=_Renamed, help=argparse.SUPPRESS)


def console():
    """A rich console on stdout (wide rows instead of wrapped cells when piped)."""
    from rich.console import Console

    # A pipe or captured stream gets wide rows instead of wrapped cells.
    return Console(file=sys.stdout, width=None if sys.stdout.isatty() else 200, highlight=False)
