"""Target files: a row per target, a column per number of each goal's inline form.

A goal template (``["pose:panda_hand_tcp", "position:head_top"]``, or tables with a ``weight`` and
the kind's template keys such as ``scale``) fixes the goal structure; a target file gives each
goal's numbers in the columns ``PREFIX.NAME``, NAME from the kind's inline form
(:attr:`~nlpik.goals.base.Goal.inline`: ``pose:SITE:x,y,z:qw,qx,qy,qz`` gives ``x y z qw qx qy
qz``) and PREFIX the goal's site (``kind:site`` where two goals share a site).  An optional
``PREFIX.weight`` column gives per-target weights.  Parquet and CSV files are read; other columns
are ignored.

:func:`to_parameters` turns the columns into the problem's parameter rows (array arithmetic for
position, orientation and pose goals; the kind's ``from_inline`` row by row for the others) and
:func:`reachable_columns` draws reachable targets (the FK of seeded random joints, a block at once)
in the same columns.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from nlpik.batch.judge import SiteFK
from nlpik.errors import BatchError, NlpikError
from nlpik.goals.registry import GOAL_KINDS
from nlpik.goals.targets import goal_structure, random_reachable_goals
from nlpik.spatial.quaternion import quat_from_matrix, quat_to_matrix

#: |q| may differ from 1 by this before a quaternion is refused (as an inline goal's).
QUAT_TOL = 1e-3
_FAST = ("position", "orientation", "pose")


@dataclass(frozen=True)
class Slot:
    """One goal of the template: its kind, site, weight, template keys and columns."""

    kind: str
    site: str | None
    weight: float
    extras: dict
    prefix: str
    groups: tuple[tuple[str, ...], ...]

    @property
    def columns(self) -> list[str]:
        """Its value columns, in inline order."""
        return [f"{self.prefix}.{n}" for g in self.groups for n in g]


def template_slots(template) -> list[Slot]:
    """The :class:`Slot` of every goal of ``template`` (validated as a goal template)."""
    items = goal_structure(template)
    sites = [d.get("site") for d in items]
    out = []
    for d in items:
        cls = GOAL_KINDS[d["kind"]]
        if not cls.inline:
            raise BatchError(
                f"goal template: {d['kind']} goals have no inline numbers, so they cannot come "
                "from a target file"
            )
        site = d.get("site")
        prefix = site if sites.count(site) == 1 else f"{d['kind']}:{site}"
        extras = {k: v for k, v in d.items() if k not in ("kind", "site", "weight")}
        groups = tuple(tuple(g.split(",")) for g in cls.inline.split(":")[2:])
        out.append(Slot(d["kind"], site, float(d.get("weight", 1.0)), extras, prefix, groups))
    prefixes = [s.prefix for s in out]
    if len(set(prefixes)) < len(prefixes):
        raise BatchError(f"goal template: two goals of one kind on one site ({prefixes})")
    return out


def template_goals(slots: list[Slot], columns: dict, row: int = 0) -> list:
    """The goals of row ``row`` of ``columns`` (to build the problem from)."""
    out = []
    for s in slots:
        w = (
            float(columns[f"{s.prefix}.weight"][row])
            if f"{s.prefix}.weight" in columns
            else s.weight
        )
        vals = [[float(columns[f"{s.prefix}.{n}"][row]) for n in g] for g in s.groups]
        goal = GOAL_KINDS[s.kind].from_inline(s.site, vals, w)
        out.append(replace(goal, **s.extras) if s.extras else goal)
    return out


def read_targets(path, slots: list[Slot]) -> dict[str, np.ndarray]:
    """The template's columns of a Parquet or CSV target file, as float arrays."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    path = Path(path)
    want = [c for s in slots for c in s.columns]
    weights = [f"{s.prefix}.weight" for s in slots]
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            names = pq.read_schema(path).names
            table = pq.read_table(path, columns=[c for c in want + weights if c in names])
        elif suffix == ".csv":
            table = pcsv.read_csv(path)
        else:
            raise BatchError(f"{path}: a target file is .parquet or .csv; got {suffix or 'none'}")
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise BatchError(f"{path}: cannot read the targets ({exc})") from exc
    missing = [c for c in want if c not in table.column_names]
    if missing:
        raise BatchError(
            f"{path}: missing target column(s) {missing[:8]}; this template needs "
            f"{want} (and optionally {weights})"
        )
    out = {}
    for c in want + [w for w in weights if w in table.column_names]:
        col = table.column(c)
        if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
            raise BatchError(f"{path}: column {c!r} must hold numbers; got {col.type}")
        out[c] = col.to_numpy().astype(float)
    return out


def to_parameters(problem, slots: list[Slot], columns: dict) -> tuple[np.ndarray, dict]:
    """(P ``(N, p)``, bad rows by why) of the target columns; bad rows' P is NaN."""
    n = len(next(iter(columns.values())))
    P = np.full((n, problem.p0.size), np.nan)
    faults: dict[str, list] = {}
    for s, b in zip(slots, problem.blocks, strict=True):
        a = b.p_slice.start
        w = columns.get(f"{s.prefix}.weight", np.full(n, s.weight))
        vals = {name: columns[f"{s.prefix}.{name}"] for g in s.groups for name in g}
        P[:, a] = w
        if s.kind in _FAST and not (set(s.extras) - {"scale"}):
            bad = _fast(s, vals, P[:, a + 1 : b.p_slice.stop], b.goal)
            if bad.size:
                faults.setdefault(f"{s.prefix}: quaternion not of unit length", []).extend(bad)
            continue
        for i in range(n):
            groups = [[vals[name][i] for name in g] for g in s.groups]
            try:
                goal = GOAL_KINDS[s.kind].from_inline(s.site, groups, float(w[i]))
                goal = replace(goal, **s.extras) if s.extras else goal
                P[i, a + 1 : b.p_slice.stop] = goal.values()
            except (NlpikError, ValueError) as exc:
                faults.setdefault(f"{s.prefix}: {str(exc).split(';')[0]}", []).append(i)
    out = {k: np.unique(np.array(v, dtype=np.int64)) for k, v in faults.items()}
    for rows in out.values():
        P[rows] = np.nan
    return P, out


def _fast(s: Slot, vals: dict, dest: np.ndarray, built) -> np.ndarray:
    """Fill ``dest`` (the goal's values, rows of targets) for a position, orientation or pose
    goal; the rows whose quaternion is not unit."""
    k = 0
    if s.kind in ("position", "pose"):
        dest[:, 0:3] = np.column_stack([vals["x"], vals["y"], vals["z"]])
        k = 3
    if s.kind == "position":
        return np.zeros(0, np.int64)
    q = np.column_stack([vals["qw"], vals["qx"], vals["qy"], vals["qz"]])
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norm - 1.0) <= QUAT_TOL))
    with np.errstate(invalid="ignore", divide="ignore"):
        R = quat_to_matrix(q / norm[:, None])
    dest[:, k : k + 3], dest[:, k + 3 : k + 6] = R[:, :, 0], R[:, :, 1]
    dest[:, k + 6 : k + 8] = np.asarray(s.extras.get("scale", built.scale), dtype=float)
    return bad


def reachable_columns(figure, problem, slots: list[Slot], n: int, seed: int) -> dict:
    """Columns of ``n`` reachable targets: the FK at seeded random joints within the limits
    (``numpy.random.default_rng(seed)``), for position, orientation and pose goals; other kinds
    draw theirs with their own ``reachable`` (row by row)."""
    Q = figure.random_q(np.random.default_rng(seed), n)
    fk = SiteFK(problem)
    cols: dict[str, np.ndarray] = {}
    slow = [s for s in slots if s.kind not in _FAST]
    for s in slots:
        if s.kind not in _FAST:
            continue
        pos = np.empty((n, 3))
        quat = np.empty((n, 4))
        for a in range(0, n, 65536):
            b = min(n, a + 65536)
            p, R = fk(Q[a:b])
            i = fk.column[s.site]
            pos[a:b], quat[a:b] = p[:, i], quat_from_matrix(R[:, i])
        if s.kind in ("position", "pose"):
            cols.update({f"{s.prefix}.{c}": pos[:, j] for j, c in enumerate("xyz")})
        if s.kind in ("orientation", "pose"):
            cols.update({f"{s.prefix}.q{c}": quat[:, j] for j, c in enumerate("wxyz")})
    if slow:
        spec = [{"kind": s.kind, "site": s.site, **s.extras} for s in slow]
        for s in slow:
            for c in s.columns:
                cols[c] = np.empty(n)
        for i in range(n):
            rng = np.random.default_rng([seed, i])
            goals, _ = random_reachable_goals(figure, spec, rng, q=Q[i])
            for s, g in zip(slow, goals, strict=True):
                for c, v in zip(s.columns, _inline_numbers(g, len(s.groups)), strict=True):
                    cols[c][i] = v
    return cols


def _inline_numbers(goal, groups: int) -> list[float]:
    """The numbers of ``goal``'s inline form: its first ``groups`` value fields (the kinds that
    keep the default ``from_inline``, which takes the groups as those fields in order)."""
    names = [name for name, _ in goal.value_layout()[:groups]]
    return [float(x) for name in names for x in getattr(goal, name)]
