"""``nlpik figures``, ``nlpik fk`` and ``nlpik demo``: look at figures and their forward kinematics.

``figures`` lists the built-in figures; ``fk FIGURE`` prints every site's world position,
rotation and 9D end effector e = (p, x̂, ŷ) at a joint vector (the rest pose unless told
otherwise); ``demo`` poses the humanoid and renders the rest and a waving pose side by side.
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

# Built-in figures ``nlpik figures`` shows: (name, note).  chain-7 stands for chain-N.
BUILTIN_EXAMPLES: tuple[tuple[str, str], ...] = (
    ("chain-7", "chain-N: a snake of N revolute joints"),
    ("humanoid", "Jack-like human, fixed pelvis"),
    ("humanoid-hands", "humanoid with five-fingered hands"),
    ("octopus-8x12", "octopus-AxL: A arms of L links"),
    ("panda", "Franka Emika Panda arm (URDF sample)"),
)


def add_figure_argument(p: argparse.ArgumentParser) -> None:
    """The positional FIGURE argument every command that loads a figure takes."""
    p.add_argument(
        "figure",
        metavar="FIGURE",
        help="built-in name (chain-7, humanoid, ...) or a .urdf/.bvh/.toml file",
    )


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``figures``, ``fk`` and ``demo`` subcommands."""
    p = sub.add_parser(
        "figures",
        help="list the built-in figures (DoF, joints, sites)",
        description="List the built-in figures with DoF, joint count and site names.",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p, mimic=False)
    p.set_defaults(func=cmd_figures)

    p = sub.add_parser(
        "fk",
        help="forward kinematics of a figure at a joint vector",
        description="World position [m], rotation and 9D end effector e = (p, x-axis, y-axis) of "
        "each site. The joint vector is the rest pose unless --q/--q-file is given; "
        "--set then changes single coordinates. Values are radians (metres for "
        "prismatic joints); a 'deg' suffix (e.g. 90deg) converts degrees. Write a "
        "list that starts with a minus sign as --q=-0.5,1,0.",
    )
    add_figure_argument(p)
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--q", metavar="V1,V2,...", help="the whole joint vector, comma separated (dof values)"
    )
    src.add_argument(
        "--q-file", metavar="FILE", type=Path, help="joint vector from a .npy or text file"
    )
    src.add_argument("--rest", action="store_true", help="the rest pose (the default)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set one coordinate by name (see the figure's dof names; a multi-axis joint "
        "also takes NAME=V1,V2,..); repeatable",
    )
    p.add_argument(
        "--site",
        action="append",
        default=[],
        metavar="S",
        help="only these sites (repeatable, or comma separated)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_figure_options(p)
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser(
        "demo",
        help="pose the humanoid, print end effectors, render the poses",
        description="Build the humanoid, run FK at the rest pose and a wave, print "
        "the 9D end effector of some sites and render both poses side "
        "by side (off screen, pyvista).",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("reports/demo"),
        metavar="DIR",
        help="directory for the PNG (default: reports/demo)",
    )
    add_figure_options(p, mimic=False)
    p.set_defaults(func=cmd_demo)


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


# ---- figures -------------------------------------------------------------------------------
def figure_rows(**options) -> list[dict]:
    """Summaries of the built-in figures, loaded with ``options`` (``floating_base=True``).

    One that cannot be built has ``available: False``.
    """
    from nlpik.figure.io import load_figure

    rows = []
    for name, note in BUILTIN_EXAMPLES:
        try:
            fig = load_figure(name, **options)
        except Exception as exc:  # an unfinished loader or missing sample must not hide the rest
            rows.append(
                {
                    "name": name,
                    "note": note,
                    "available": False,
                    "error": f"{type(exc).__name__}: {exc}",
                }
            )
            continue
        rows.append({**fig.summary(), "note": note, "available": True})
    return rows


def cmd_figures(args: argparse.Namespace) -> int:
    """``nlpik figures``: list the built-in figures (a table, or JSON with ``--json``)."""
    rows = figure_rows(**figure_options(args))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    from rich.markup import escape
    from rich.table import Table

    table = Table(
        title="Built-in figures", caption="chain-N and octopus-AxL take any size, e.g. chain-1000"
    )
    for col, kw in (
        ("figure", {"no_wrap": True}),
        ("DoF", {"justify": "right"}),
        ("joints", {"justify": "right"}),
        ("sites", {}),
        ("note", {}),
    ):
        table.add_column(col, **kw)
    for r in rows:
        if r["available"]:
            table.add_row(
                r["name"], str(r["dof"]), str(r["joints"]), ", ".join(r["sites"]), r["note"]
            )
        else:
            table.add_row(
                r["name"], "-", "-", f"[red]unavailable[/red] ({escape(r['error'])})", r["note"]
            )
    _console().print(table)
    return 0


# ---- fk ------------------------------------------------------------------------------------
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


def site_frames(figure, q: np.ndarray, sites: list[str] | None = None) -> dict[str, dict]:
    """Per site: ``position`` (3,) [m], ``rotation`` (3, 3) and ``e9`` (9,) = (p, x̂, ŷ)."""
    from nlpik.kinematics.fk import kinematics

    names = [s.name for s in figure.sites] if not sites else sites
    for n in names:
        figure.site(n)  # raises with the valid names
    P, R = kinematics(figure).sites(q)
    out = {}
    for n in names:
        i = figure.site_index[n]
        p, r = P[i], R[i]
        out[n] = {"position": p, "rotation": r, "e9": np.concatenate([p, r[:, 0], r[:, 1]])}
    return out


def resolve_q(args: argparse.Namespace, figure) -> np.ndarray:
    """The joint vector the ``fk`` arguments describe."""
    if args.q is not None:
        q = parse_q_list(args.q, figure)
    elif args.q_file is not None:
        q = load_q_file(args.q_file, figure)
    else:
        q = figure.rest.copy()
    return apply_sets(q, figure, args.set)


def cmd_fk(args: argparse.Namespace) -> int:
    """``nlpik fk``: print the world frames of a figure's sites at a joint vector."""
    figure = load_named_figure(args.figure, **figure_options(args))
    q = resolve_q(args, figure)
    wanted = [s.strip() for item in args.site for s in item.split(",") if s.strip()]
    frames = site_frames(figure, q, wanted or None)
    if args.json:
        doc = {
            "figure": figure.name,
            "dof": figure.dof,
            "q": q.tolist(),
            "dof_names": list(figure.dof_names),
            "sites": {n: {k: v.tolist() for k, v in f.items()} for n, f in frames.items()},
        }
        if figure.mimics:  # the full joint vector, mimic joints included
            doc["full_q"] = figure.expand(q).tolist()
            doc["full_dof_names"] = list(figure.full_dof_names)
        print(json.dumps(doc, indent=2))
        return 0
    print_fk_table(figure, q, frames)
    return 0


def _vec(v, digits: int = 4) -> str:
    """``(+0.1234, -0.5000, +0.0000)``; values that round to zero print without a minus sign."""
    v = np.round(np.asarray(v, dtype=float), digits) + 0.0
    return "(" + ", ".join(f"{x:+.{digits}f}" for x in v) + ")"


def print_fk_table(figure, q: np.ndarray, frames: dict[str, dict]) -> None:
    """The readable form of ``nlpik fk``: one row per site."""
    from rich.markup import escape
    from rich.table import Table

    con = _console()
    moved = np.flatnonzero(q != figure.rest)
    desc = (
        "rest pose"
        if moved.size == 0
        else (
            f"rest pose except {moved.size} coordinate(s)"
            if moved.size <= 8 and moved.size < figure.dof
            else "given joint vector"
        )
    )
    mimic = f" ({len(figure.mimics)} mimic joints follow others)" if figure.mimics else ""
    con.print(
        f"figure {figure.name!r}: {figure.dof} DoF, {len(figure.joints)} joints{mimic}; q = {desc}"
    )
    for i in moved[:8] if moved.size <= 8 else []:
        con.print(f"  {figure.dof_names[i]} = {q[i]:+.6g} rad ({math.degrees(q[i]):+.2f} deg)")
    table = Table(
        caption=escape(
            "rotation R = [x-axis y-axis z-axis] (columns, world frame); "
            "9D end effector e = (position, x-axis, y-axis)"
        )
    )
    for col in ("site", "position [m]", "x-axis", "y-axis", "z-axis"):
        table.add_column(escape(col), no_wrap=True)
    for n, f in frames.items():
        r = f["rotation"]
        table.add_row(escape(n), _vec(f["position"]), _vec(r[:, 0]), _vec(r[:, 1]), _vec(r[:, 2]))
    con.print(table)


def _console():
    from rich.console import Console

    # A pipe or captured stream gets wide rows instead of wrapped cells.
    return Console(file=sys.stdout, width=None if sys.stdout.isatty() else 200, highlight=False)


# ---- demo ----------------------------------------------------------------------------------
DEMO_SITES = ("head_top", "left_hand", "right_hand", "left_foot")


def demo_poses(figure) -> dict[str, np.ndarray]:
    """The demo's joint vectors: the rest pose and a wave (left arm up, right elbow bent, a
    step)."""
    wave = apply_sets(
        figure.rest,
        figure,
        [
            "left_shoulder[1]=80deg",
            "left_elbow=-30deg",
            "right_shoulder[0]=-45deg",
            "right_elbow=-90deg",
            "left_hip[0]=-30deg",
            "left_knee=40deg",
            "neck[2]=20deg",
        ],
    )
    return {"rest": figure.rest.copy(), "wave": wave}


def cmd_demo(args: argparse.Namespace) -> int:
    """``nlpik demo``: print the humanoid's end effectors in demonstration poses, render a PNG."""
    from nlpik.viz.image import render_pair, save_png

    figure = load_named_figure("humanoid", **figure_options(args))
    poses = demo_poses(figure)
    print(f"{figure!r}")
    for pose, q in poses.items():
        frames = site_frames(figure, q, list(DEMO_SITES))
        print(f"\npose {pose!r}: 9D end effector e = (position [m], x-axis, y-axis)")
        for n, f in frames.items():
            e = f["e9"]
            print(f"  {n:<11} p={_vec(e[:3])}  x={_vec(e[3:6])}  y={_vec(e[6:])}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "humanoid_poses.png"
    save_png(
        render_pair(
            figure,
            poses["rest"],
            poses["wave"],
            size=(1100, 550),
            captions=(f"{figure.name}: rest", f"{figure.name}: wave"),
        ),
        path,
    )
    print(f"\nwrote {path} (rendered off screen; 'nlpik render' draws any figure, pose and goals)")
    return 0
