"""Read a Biovision Hierarchy (BVH) motion-capture file: a skeleton and its frames.

The HIERARCHY becomes a :class:`~nlpik.figure.figure.Figure`, the MOTION a frame array in the
figure's joint-vector order, in radians and metres.

Mapping (BVH → nlpik).  The channels of one BVH joint are split into runs of the same kind and
each run becomes one nlpik joint, in the file's channel order:

* ``ROOT Hips`` with ``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` →
  a prismatic joint ``Hips_position`` (axes x, y, z, placed at the OFFSET) followed by a
  revolute joint ``Hips`` (axes z, x, y).  A multi-axis revolute joint turns about its axes
  intrinsically in order, which is the BVH convention v_parent = T(offset) T(pos) Rz Rx Ry v.
* ``JOINT LeftArm`` with three rotation channels → a revolute joint ``LeftArm`` at its OFFSET
  with the axes in channel order; a joint without channels → a fixed joint.
* Sites: ``<joint>_site`` at the origin of every BVH joint (where goals on a joint attach), and
  ``<joint>_end`` for the ``End Site`` of a joint (``_end2``, ... if a joint has several).
  BVH names are kept as written, so a BVH joint may not itself be called ``X_site``/``X_end``
  of another.
* No joint limits (±inf); rest pose zero.  The file's axes are kept (most BVH files are y-up).

Units: OFFSET and position channels are multiplied by ``scale`` (default 0.01: centimetres to
metres); rotation channels are degrees and become radians.  Errors are
:class:`~nlpik.errors.FileFormatError` naming the file and the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from nlpik.errors import FigureError, FileFormatError
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, Site

_AXIS = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
BVH_CHANNELS: tuple[str, ...] = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Xrotation",
    "Yrotation",
    "Zrotation",
)
_CHANNEL_BY_LOWER = {c.lower(): c for c in BVH_CHANNELS}
_KEYWORDS = {"JOINT", "End", "}", "{", "OFFSET", "CHANNELS", "ROOT", "MOTION"}


@dataclass(frozen=True)
class BvhChannel:
    """Where one BVH channel lives: in the file's motion columns and in the joint vector.

    Attributes:
        joint: the BVH joint's name; ``figure_joint`` is the nlpik joint that carries it.
        channel: the channel as written, e.g. ``"Zrotation"``; ``kind`` is position or rotation.
        column: index in a MOTION line; ``dof``: index in the figure's joint vector.
    """

    joint: str
    figure_joint: str
    channel: str
    kind: Literal["position", "rotation"]
    column: int
    dof: int


@dataclass(frozen=True, eq=False)
class BvhClip:
    """A BVH file read: the figure, its frames and the channel mapping.

    Attributes:
        figure: the skeleton as a figure (see the module docstring for names).
        frames: ``(n_frames, figure.dof)`` joint vectors [rad, m], read-only.
        frame_time: seconds between frames.
        channels: one :class:`BvhChannel` per file column, in file order.
        scale: the factor applied to offsets and positions [m per file unit].
        source: the file read.
    """

    figure: Figure
    frames: np.ndarray
    frame_time: float
    channels: tuple[BvhChannel, ...]
    scale: float
    source: str

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.frames.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Time of each frame [s], starting at 0, shape ``(n_frames,)``."""
        return np.arange(self.n_frames) * self.frame_time

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s]."""
        return max(self.n_frames - 1, 0) * self.frame_time


@dataclass
class _Node:
    name: str
    line: int
    parent: _Node | None
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    channels: tuple[str, ...] = ()
    ends: list[tuple[float, float, float]] | None = None


def load_bvh(path: str | Path, scale: float = 0.01) -> BvhClip:
    """Load a BVH file.

    Args:
        path: the ``.bvh`` file.
        scale: metres per file length unit for OFFSETs and position channels (0.01 for cm).

    Returns:
        A :class:`BvhClip` whose ``frames`` are in the figure's joint-vector order.

    Raises:
        FileFormatError: naming the file and line: truncated file, missing brace, unknown
            channel, bad number, wrong number of values on a MOTION line, Frames mismatch.
    """
    path = Path(path)
    if not (np.isfinite(scale) and scale > 0):
        raise FileFormatError(f"{path}: scale must be a positive number; got {scale!r}")
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such BVH file") from None
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read BVH file ({exc})") from None
    lines = text.splitlines()
    parser = _HierarchyParser(str(path), lines)
    nodes, motion_line = parser.parse()
    figure, channels = _build_figure(str(path), nodes, scale)
    frames, frame_time = _read_motion(str(path), lines, motion_line, channels, figure.dof, scale)
    frames.setflags(write=False)
    return BvhClip(figure, frames, frame_time, channels, float(scale), str(path))


class _HierarchyParser:
    """Recursive descent over (token, line number) pairs of the HIERARCHY section."""

    def __init__(self, where: str, lines: list[str]) -> None:
        self.where = where
        self.tokens: list[tuple[str, int]] = []
        self.motion_line: int | None = None  # 0-based index of the MOTION line
        for i, line in enumerate(lines):
            words = line.split()
            if words and words[0] == "MOTION":
                self.motion_line = i
                break
            # braces may touch names: "Hips{" → "Hips", "{"
            for w in words:
                parts = w.replace("{", " { ").replace("}", " } ").split()
                self.tokens += [(p, i + 1) for p in parts]
        self.last_line = len(lines)
        self.pos = 0
        self.nodes: list[_Node] = []

    def fail(self, line: int, what: str) -> FileFormatError:
        return FileFormatError(f"{self.where}: line {line}: {what}")

    def peek(self) -> tuple[str, int] | None:
        return self.tokens[self.pos] if self.pos < len(self.tokens) else None

    def take(self, inside: str) -> tuple[str, int]:
        tok = self.peek()
        if tok is None:
            end = self.last_line if self.motion_line is None else self.motion_line + 1
            raise self.fail(
                end,
                f"unexpected end of the HIERARCHY inside {inside} (truncated file or missing '}}')",
            )
        self.pos += 1
        return tok

    def expect(self, word: str, inside: str) -> int:
        tok, line = self.take(inside)
        if tok != word:
            raise self.fail(line, f"expected '{word}' in {inside}; got {tok!r}")
        return line

    def number(self, inside: str) -> float:
        tok, line = self.take(inside)
        try:
            x = float(tok)
        except ValueError:
            raise self.fail(line, f"bad number {tok!r} in {inside}") from None
        if not np.isfinite(x):
            raise self.fail(line, f"non-finite number {tok!r} in {inside}")
        return x

    def parse(self) -> tuple[list[_Node], int]:
        tok = self.peek()
        if tok is None:
            raise self.fail(1, "empty file; a BVH file starts with HIERARCHY")
        self.expect("HIERARCHY", "the file header")
        while (tok := self.peek()) is not None and tok[0] == "ROOT":
            self.node(None)
        if not self.nodes:
            line = tok[1] if tok else (self.motion_line or 0) + 1
            raise self.fail(
                line, f"expected ROOT after HIERARCHY; got {tok[0] if tok else 'MOTION'!r}"
            )
        if tok is not None:
            raise self.fail(
                tok[1], f"unexpected {tok[0]!r} after the ROOT block; expected ROOT or MOTION"
            )
        if self.motion_line is None:
            raise self.fail(
                self.last_line, "the file ends after the HIERARCHY; expected a MOTION section"
            )
        return self.nodes, self.motion_line

    def node(self, parent: _Node | None) -> None:
        keyword, line = self.take("the HIERARCHY")
        words = []
        while (tok := self.peek()) is not None and tok[1] == line and tok[0] != "{":
            words.append(self.take(keyword)[0])
        if not words:
            raise self.fail(line, f"{keyword} without a name")
        name = " ".join(words)
        if any(n.name == name for n in self.nodes):
            first = next(n.line for n in self.nodes if n.name == name)
            raise self.fail(
                line,
                f"joint name {name!r} is used twice (first at line {first}); names must be unique",
            )
        inside = f"{keyword} {name!r} (line {line})"
        node = _Node(name, line, parent)
        self.nodes.append(node)
        self.expect("{", inside)
        self.expect("OFFSET", inside)
        node.offset = (self.number(inside), self.number(inside), self.number(inside))
        if (tok := self.peek()) is not None and tok[0] == "CHANNELS":
            node.channels = self.channels(inside)
        while True:
            tok, tline = self.take(inside)
            if tok == "}":
                return
            if tok == "JOINT":
                self.pos -= 1
                self.node(node)
            elif tok == "End":
                self.end_site(node, tline)
            elif tok == "CHANNELS":
                raise self.fail(tline, f"CHANNELS must come right after OFFSET in {inside}")
            else:
                raise self.fail(
                    tline, f"unexpected {tok!r} in {inside}; expected JOINT, End Site or '}}'"
                )

    def channels(self, inside: str) -> tuple[str, ...]:
        _, line = self.take(inside)
        tok, tline = self.take(inside)
        try:
            n = int(tok)
        except ValueError:
            raise self.fail(
                tline, f"CHANNELS count {tok!r} in {inside} is not an integer"
            ) from None
        if not 0 <= n <= 6:
            raise self.fail(
                tline, f"CHANNELS count {n} in {inside}; a BVH joint has 0 to 6 channels"
            )
        out = []
        for k in range(n):
            tok, tline = self.take(inside)
            if tok in _KEYWORDS:
                raise self.fail(
                    line,
                    f"CHANNELS {n} in {inside} lists only {k} channel name(s); "
                    f"then comes {tok!r} (line {tline})",
                )
            if tok.lower() not in _CHANNEL_BY_LOWER:
                raise self.fail(
                    tline,
                    f"unknown channel {tok!r} in {inside}; valid channels: "
                    f"{', '.join(BVH_CHANNELS)}",
                )
            out.append(_CHANNEL_BY_LOWER[tok.lower()])
        return tuple(out)

    def end_site(self, node: _Node, line: int) -> None:
        inside = f"End Site of {node.name!r} (line {line})"
        self.expect("Site", inside)
        self.expect("{", inside)
        self.expect("OFFSET", inside)
        offset = (self.number(inside), self.number(inside), self.number(inside))
        self.expect("}", inside)
        node.ends = (node.ends or []) + [offset]


def _build_figure(
    where: str, nodes: list[_Node], scale: float
) -> tuple[Figure, tuple[BvhChannel, ...]]:
    joints: list[Joint] = []
    sites: list[Site] = []
    carried: list[tuple[_Node, str, str, str]] = []  # node, nlpik joint, channel, kind
    last_joint: dict[str, str] = {}
    bvh_names = {n.name: n.line for n in nodes}
    made: dict[str, int] = {}

    def claim(name: str, node: _Node) -> str:
        """Reserve a generated name, or fail at the line of the BVH joint it comes from."""
        clash = made.get(name, bvh_names.get(name) if name != node.name else None)
        if clash is not None:
            raise FileFormatError(
                f"{where}: line {node.line}: the name {name!r} that nlpik makes for {node.name!r} "
                f"is already taken (line {clash}); nlpik adds joints '<name>_position' and sites "
                "'<name>_site', '<name>_end' to the BVH joint names, so rename one of them"
            )
        made[name] = node.line
        return name

    for node in nodes:
        parent = None if node.parent is None else last_joint[node.parent.name]
        xyz = tuple(scale * v for v in node.offset)
        runs: list[tuple[str, list[str]]] = []
        for ch in node.channels:
            kind = "position" if ch.endswith("position") else "rotation"
            if runs and runs[-1][0] == kind:
                runs[-1][1].append(ch)
            else:
                runs.append((kind, [ch]))
        if not runs:
            joints.append(Joint(claim(node.name, node), parent, "fixed", (), xyz))
            last_joint[node.name] = node.name
        used: dict[str, int] = {}
        for r, (kind, chans) in enumerate(runs):
            if r == len(runs) - 1:
                jname = node.name
            else:
                used[kind] = used.get(kind, 0) + 1
                jname = f"{node.name}_{kind}" + ("" if used[kind] == 1 else str(used[kind]))
            jtype = "prismatic" if kind == "position" else "revolute"
            axes = tuple(_AXIS[c[0].lower()] for c in chans)
            joints.append(
                Joint(claim(jname, node), parent, jtype, axes, xyz if r == 0 else (0.0, 0.0, 0.0))
            )
            carried += [(node, jname, c, kind) for c in chans]
            parent = jname
        last_joint[node.name] = parent if runs else node.name
        sites.append(Site(claim(f"{node.name}_site", node), last_joint[node.name]))
        for e, offset in enumerate(node.ends or []):
            suffix = "_end" if e == 0 else f"_end{e + 1}"
            sites.append(
                Site(
                    claim(node.name + suffix, node),
                    last_joint[node.name],
                    tuple(scale * v for v in offset),
                )
            )
    meta = {"source": where, "format": "bvh", "scale": scale}
    name = Path(where).stem
    try:
        figure = Figure(name, tuple(joints), tuple(sites), meta=meta)
    except FigureError as exc:  # names are checked above; kept as a guard
        raise FileFormatError(f"{where}: {exc}") from None
    channels = []
    count: dict[str, int] = {}
    for column, (node, jname, ch, kind) in enumerate(carried):
        k = count.get(jname, 0)
        count[jname] = k + 1
        channels.append(
            BvhChannel(node.name, jname, ch, kind, column, figure.dof_slice(jname).start + k)
        )
    return figure, tuple(channels)


def _read_motion(
    where: str,
    lines: list[str],
    motion: int,
    channels: tuple[BvhChannel, ...],
    dof: int,
    scale: float,
) -> tuple[np.ndarray, float]:
    """Frames from the lines after MOTION (0-based index ``motion``)."""

    def fail(line: int, what: str) -> FileFormatError:
        return FileFormatError(f"{where}: line {line}: {what}")

    header: dict[str, tuple[str, int]] = {}
    i = motion + 1
    for key in ("Frames", "Frame Time"):
        while i < len(lines) and not lines[i].strip():
            i += 1
        if i >= len(lines):
            raise fail(
                len(lines), f"the file ends before '{key}:' in the MOTION section (truncated file)"
            )
        label, sep, value = lines[i].partition(":")
        if not sep or " ".join(label.split()) != key:
            raise fail(
                i + 1, f"expected '{key}: <value>' in the MOTION section; got {lines[i].strip()!r}"
            )
        header[key] = (value.strip(), i + 1)
        i += 1
    (n_text, n_line), (t_text, t_line) = header["Frames"], header["Frame Time"]
    try:
        n = int(n_text)
    except ValueError:
        raise fail(n_line, f"Frames: {n_text!r} is not a whole number") from None
    if n < 0:
        raise fail(n_line, f"Frames: {n} is negative")
    try:
        frame_time = float(t_text)
    except ValueError:
        raise fail(t_line, f"Frame Time: {t_text!r} is not a number") from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise fail(t_line, f"Frame Time: {t_text} must be a positive number of seconds")

    width = len(channels)
    raw = np.zeros((n, width))
    k = 0
    for j in range(i, len(lines)):
        words = lines[j].split()
        if not words:
            continue
        if k == n:
            raise fail(j + 1, f"more frame lines than 'Frames: {n}' (line {n_line}) declares")
        if len(words) != width:
            raise fail(
                j + 1, f"frame {k + 1} has {len(words)} values; the HIERARCHY has {width} channels"
            )
        try:
            raw[k] = np.array(words, dtype=float)
        except ValueError:
            bad = next(w for w in words if not _is_float(w))
            raise fail(j + 1, f"bad number {bad!r} in frame {k + 1}") from None
        if not np.all(np.isfinite(raw[k])):
            raise fail(j + 1, f"non-finite value in frame {k + 1}")
        k += 1
    if k < n and width > 0:
        raise fail(
            len(lines),
            f"the file has {k} frame lines but 'Frames: {n}' (line {n_line}) "
            "declares more (truncated file?)",
        )
    frames = np.zeros((n, dof))
    for ch in channels:
        factor = np.pi / 180.0 if ch.kind == "rotation" else scale
        frames[:, ch.dof] = factor * raw[:, ch.column]
    return frames, frame_time


def _is_float(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True
