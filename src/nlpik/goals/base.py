"""The goal contract: a residual r over an end-effector frame, potential P = |r|², and what a goal
kind says about itself.

Zhao & Badler pose IK as minimising G(θ) = Σ wᵢ Pᵢ(eᵢ(θ)), each goal pairing an end-effector
site with a potential that measures its distance from the goal.  Here every goal gives a
residual vector r (CasADi expression) with P = |r|², so the same goal serves as a soft term
(wᵢ|rᵢ|² in the objective), as a hard constraint (r = 0 within a tolerance, or a one-sided
inequality), and as least-squares rows for Gauss–Newton style baselines.

Targets are NLP *parameters*: a goal's numeric targets are packed into a vector
(:meth:`Goal.values`) and its residual is written over a symbol of the same length, so one built
problem serves any number of targets.

A goal kind is one module: a :class:`Goal` subclass registered with
:func:`nlpik.goals.registry.register_goal` (and imported in ``nlpik/goals/__init__.py``).  The
class describes itself — how it is written inline and as a table, how it checks itself against a
figure, how a reachable or unreachable target is drawn for it, whether it reads a site, what a
picture shows of it (:meth:`Goal.marker`) — and the parsers, the target generators, the problem
builder, the experiment configs and the renderer ask it, never a list of kinds.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar

import casadi as ca
import numpy as np

from nlpik.errors import GoalError
from nlpik.goals.marker import Marker, format_errors

if TYPE_CHECKING:
    from nlpik.figure.figure import Figure
    from nlpik.goals.frame_values import FrameValues
    from nlpik.goals.marker import MarkerView


#: Each goal class's field names, read once (:meth:`Goal.field_names`).
_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


class GoalContext:
    """What a goal's residual may use: symbolic site frames and the joint vector; with the
    figure's :class:`~nlpik.kinematics.fk.Kinematics`, also its link frames and centre of mass
    (for kinds that read more than a site: collision capsules, the centre of mass)."""

    def __init__(self, frame_of, q, kinematics=None) -> None:
        self._frame_of = frame_of
        self.q = q
        self.kinematics = kinematics
        self._links = None
        self._com = None

    def frame(self, site: str):
        """(R 3×3, p 3×1) of ``site`` in world coordinates, as expressions of :attr:`q`."""
        return self._frame_of(site)

    @property
    def figure(self) -> Figure:
        """The figure (needs the kinematics)."""
        return self._kin().figure

    def link(self, joint: str | None):
        """(R 3×3, p 3×1) of ``joint``'s link frame (the world's for None), expressions of q."""
        if joint is None:
            return ca.DM.eye(3), ca.DM.zeros(3, 1)
        if self._links is None:
            P, R = self._kin().links_fn(self.q)
            self._links = (P, R)
        i = self.figure.joint_index[joint]
        P, R = self._links
        return R[:, 3 * i : 3 * i + 3], P[:, i]

    def com(self):
        """The figure's centre of mass (3×1), an expression of q."""
        if self._com is None:
            self._com = self._kin().com_sym(self.q)
        return self._com

    def _kin(self):
        if self.kinematics is None:
            raise GoalError("this goal needs the figure's kinematics in its GoalContext")
        return self.kinematics


@dataclass(frozen=True)
class Goal(ABC):
    """Base class of every goal kind.

    Subclasses are frozen dataclasses with a ``weight`` field and, when the goal reads a site, a
    ``site`` field (a goal without one, such as posture, has a ``site`` property that is None);
    they set ``kind`` and implement :meth:`values`, :meth:`residual`, :meth:`errors` and
    :meth:`with_values`.  The hooks below have defaults that fit most kinds.
    """

    kind: ClassVar[str] = "goal"
    #: The inline form (``nlpik solve --goal``), e.g. ``"position:SITE:x,y,z"``; None: no inline
    #: form.
    inline: ClassVar[str | None] = None
    #: Table keys beside the dataclass fields (``quat`` for orientation and pose).
    table_extras: ClassVar[tuple[str, ...]] = ()
    #: Keys a goal template may hold beside kind, site and weight: their count of numbers (1: a
    #: number >= 0), or a type — "number" (any finite number), "bool", "name", "names" (a list)
    #: or "any" (the kind checks it).
    template_keys: ClassVar[dict[str, int | str]] = {}
    #: The fields packed into :meth:`values`, in order, with their lengths (what becomes NLP
    #: parameters; the other fields are part of the goal's structure).
    value_fields: ClassVar[tuple[tuple[str, int], ...]] = ()

    site: ClassVar[str | None]  # a dataclass field in sited kinds, None in the others

    # ---- numeric side ----------------------------------------------------------------------
    def value_layout(self) -> tuple[tuple[str, int], ...]:
        """(field, length) of the packed values (default :attr:`value_fields`)."""
        return self.value_fields

    def values(self) -> np.ndarray:
        """The goal's target numbers, packed (what becomes NLP parameters)."""
        return np.array(
            [x for name, _ in self.value_layout() for x in getattr(self, name)], dtype=float
        )

    @abstractmethod
    def residual(self, ctx: GoalContext, v) -> ca.SX:
        """Residual vector r (column) over the packed parameter symbol ``v``; P = |r|²."""

    @abstractmethod
    def errors(self, R: np.ndarray, p: np.ndarray, q: np.ndarray) -> dict[str, float]:
        """Error measures (names of :data:`nlpik.measures.GOAL_MEASURES`) at a numeric frame (R, p)
        and joints q."""

    def errors_in(self, frames: FrameValues) -> dict[str, Any]:
        """Error measures at numeric frames (:class:`~nlpik.goals.frame_values.FrameValues`: one
        joint vector or a batch), which the judge calls for every goal.

        Default: :meth:`errors` (or :meth:`errors_many` for a batch) at the goal's own site.  A
        kind that reads more than its site — other sites, link frames, the centre of mass —
        overrides this; its :meth:`errors` may then refuse to run alone.
        """
        R, p = frames.site(self.site)
        if frames.batched:
            return self.errors_many(R, p, frames.q)
        return self.errors(R, p, frames.q)

    def errors_many(
        self, R: np.ndarray | None, p: np.ndarray | None, q: np.ndarray
    ) -> dict[str, np.ndarray]:
        """:meth:`errors` at n frames at once: R ``(n, 3, 3)``, p ``(n, 3)`` (None for a goal
        without a site), q ``(n, dof)``; each measure an ``(n,)`` array.

        Default: :meth:`errors` frame by frame (right for every kind); the built-in kinds
        override it with array arithmetic, which histories of thousands of iterates need.
        """
        rows = [
            self.errors(None if R is None else R[i], None if p is None else p[i], q[i])
            for i in range(q.shape[0])
        ]
        keys = rows[0].keys() if rows else ()
        return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}

    def errors_rows(
        self, values: np.ndarray, R: np.ndarray | None, p: np.ndarray | None, q: np.ndarray
    ) -> dict[str, np.ndarray]:
        """:meth:`errors_many` with a target of its own at every frame: row i of ``values``
        ``(n, n_values)`` holds the packed targets (:meth:`values`) that frame i is measured
        against (a batch of targets, :mod:`nlpik.batch`).

        Default: :meth:`errors` of :meth:`at_values` row by row (right for every kind); the
        built-in point and frame kinds override it with array arithmetic.
        """
        rows = [
            self.at_values(values[i], self.weight).errors(
                None if R is None else R[i], None if p is None else p[i], q[i]
            )
            for i in range(q.shape[0])
        ]
        keys = rows[0].keys() if rows else ()
        return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}

    def errors_rows_in(self, values: np.ndarray, frames: FrameValues) -> dict[str, np.ndarray]:
        """:meth:`errors_rows` at batched numeric frames (``frames.q`` ``(n, dof)``), for every
        kind: a kind that reads only its site goes to :meth:`errors_rows`, one that reads more
        (it overrides :meth:`errors_in`) is measured row by row at its own values."""
        if type(self).errors_in is Goal.errors_in:
            return self.errors_rows(values, *frames.site(self.site), frames.q)
        rows = [
            self.at_values(values[i], self.weight).errors_in(frames.row(i))
            for i in range(frames.q.shape[0])
        ]
        keys = rows[0].keys() if rows else ()
        return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}

    def constraint(self, ctx: GoalContext, v, tol: float) -> tuple[ca.SX, np.ndarray, np.ndarray]:
        """Hard form: (g, lbg, ubg) with lbg ≤ g ≤ ubg.

        Default: every residual entry in [−tol, tol].  A hard goal is judged met when its rows
        are within the ``constraint`` tolerance of these bounds
        (:meth:`~nlpik.problem.Problem.assess`), so the rows should say what the goal's error
        measure means: a distance is a norm, not a box of ±tol per component
        (:func:`norm_within`).
        """
        r = self.residual(ctx, v)
        n = r.shape[0]
        return r, np.full(n, -tol), np.full(n, tol)

    # ---- the compiled fast path (nlpik.solvers.fastpath) -----------------------------------
    def certificate(self, r, v, w, tol: dict[str, Any]) -> ca.SX | None:
        """The fast path's verdict on this goal, from its rows of the stacked residual; None for
        a kind without one.

        Arguments, all CasADi SX: ``r`` this goal's rows as the fast path stacks them,
        √w · :meth:`residual` (a column); ``v`` its packed values (:meth:`values`) and ``w`` its
        weight, both parameters of the compiled code; ``tol`` the tolerance of every goal
        measure by name (:data:`nlpik.measures.GOAL_MEASURES`).  Returns an SX scalar worth
        :data:`~nlpik.goals.verdict.MET` only where the judge (:meth:`errors` against ``tol``,
        in :meth:`~nlpik.problem.Problem.assess`) accepts the goal,
        :data:`~nlpik.goals.verdict.UNMET` only where it rejects it, and
        :data:`~nlpik.goals.verdict.UNDECIDED` where the rows cannot tell (a weight or scale of
        0, a value within round-off of its bound); build it from
        :func:`~nlpik.goals.verdict.within` and :func:`~nlpik.goals.verdict.combine`, and test
        it against :meth:`errors` on both sides of every bound.

        The compiled loop stops when every soft goal's verdict is MET and asks the judge when
        the rest are UNDECIDED.  Default None: the fast path judges each attempt of a problem
        with this kind in Python — the same answers, slower.
        """
        return None

    def relaxed_scales(self) -> tuple[tuple[int, range], ...]:
        """Values that multiply rows of :meth:`residual` and that the fast path relaxes first:
        (index into :meth:`values`, the rows that value multiplies) pairs.

        The fast path's continuation (its ``orientation_first`` setting) runs each attempt first
        with these values times a factor below 1 and then with the goal's own.  Default (): no
        such values; orientation and pose goals give their orientation scales (c_x, c_y).
        """
        return ()

    # ---- identity --------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """``kind:site`` (or the kind alone), used in reports and error tables."""
        return f"{self.kind}:{self.site}" if self.site else self.kind

    @property
    def n_values(self) -> int:
        """Length of :meth:`values`."""
        return int(self.values().size)

    def structure(self) -> tuple:
        """What must match for two goals to share one built problem (kind, site, sizes,
        constants)."""
        return (self.kind, self.site, self.n_values)

    def _unpacked(self, values) -> dict[str, tuple[float, ...]]:
        flat = np.asarray(values, dtype=float).tolist()  # Python floats, one conversion
        out, k = {}, 0
        for name, n in self.value_layout():
            out[name] = tuple(flat[k : k + n])
            k += n
        return out

    def with_values(self, values: np.ndarray) -> Goal:
        """A copy with new packed targets (inverse of :meth:`values`), validated like a new goal."""
        fields_now = {name: getattr(self, name) for name in self.field_names()}
        return type(self)(**{**fields_now, **self._unpacked(values)})

    def at_values(self, values: np.ndarray, weight: float) -> Goal:
        """A copy with new packed targets and weight, *not* validated again: for parameters the
        problem packed itself (:meth:`nlpik.problem.Problem.goals_at`, once per solve)."""
        new = object.__new__(type(self))
        now = self.__dict__
        new.__dict__.update({name: now[name] for name in self.field_names()})
        new.__dict__.update(self._unpacked(values))
        new.__dict__["weight"] = float(weight)
        return new

    @classmethod
    def takes_site(cls) -> bool:
        """Whether goals of this kind read a site (have a ``site`` field)."""
        return "site" in cls.field_names()

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The dataclass fields: the keys of its table form (beside ``kind``, ``hard`` and
        :attr:`table_extras`)."""
        names = _FIELD_NAMES.get(cls)
        if names is None:
            names = _FIELD_NAMES[cls] = tuple(f.name for f in fields(cls))
        return names

    # ---- written forms ---------------------------------------------------------------------
    @classmethod
    def parse_inline(cls, parts: list[str], weight: float, spec: str) -> Goal:
        """The goal of an inline spec's parts after its kind (``spec`` whole, for messages).

        Default: :attr:`inline` is ``kind:SITE:group:...``, the site and then one group of
        comma-separated numbers per placeholder, as many as it names (:meth:`from_inline`).
        """
        form = cls.inline.split(":")[1:]
        if len(parts) != len(form):
            raise GoalError(f"goal {spec!r}: expected the form {cls.inline}")
        groups = [
            inline_numbers(text, len(ph.split(",")), _LABELS.get(ph, ph), spec)
            for text, ph in zip(parts[1:], form[1:], strict=True)
        ]
        return cls.from_inline(parts[0], groups, weight)

    @classmethod
    def from_inline(cls, site: str, values: list[list[float]], weight: float) -> Goal:
        """The goal of an inline spec: ``site`` and the number groups of :attr:`inline` in order."""
        return cls(site, *(tuple(v) for v in values), weight)

    @classmethod
    def from_table(cls, table: dict[str, Any]) -> Goal:
        """The goal of a table's keys (its fields and :attr:`table_extras`; ``kind`` and ``hard``
        already taken out)."""
        return cls(**table)

    def to_table(self) -> dict[str, Any]:
        """The table form (plain lists, TOML-ready), ``kind`` first."""
        d: dict[str, Any] = {"kind": self.kind}
        for name in self.field_names():
            v = getattr(self, name)
            d[name] = list(v) if isinstance(v, tuple) else v
        return d

    def check(self, figure: Figure) -> None:
        """Raise :class:`~nlpik.errors.GoalError` if the goal cannot apply to ``figure``
        (default: its site must exist)."""
        if self.site is not None and self.site not in figure.site_index:
            raise GoalError(f"{self.name}: {figure.no_site(self.site)}")

    # ---- target generation -----------------------------------------------------------------
    @classmethod
    def reachable(
        cls,
        figure: Figure,
        site: str | None,
        R: np.ndarray | None,
        p: np.ndarray | None,
        rng: np.random.Generator,
        weight: float = 1.0,
        **options,
    ) -> Goal:
        """A goal of this kind met exactly by a pose in which ``site`` is at frame (R (3, 3),
        p (3,)) — the FK of a random joint vector
        (:func:`~nlpik.goals.targets.random_reachable_goals`), which is ``options["q"]`` (for
        kinds that read more than a site); the other ``options`` are the template's
        :attr:`template_keys`; draw any randomness from ``rng``."""
        raise NotImplementedError(f"{cls.kind} goals have no target generator")

    @classmethod
    def has_place(cls) -> bool:
        """Whether the goal sits somewhere in space, so that it can be moved out of reach
        (it implements :meth:`beyond`)."""
        return cls.beyond is not Goal.beyond

    def beyond(
        self, base: np.ndarray, far: np.ndarray, d: np.ndarray, rng: np.random.Generator
    ) -> Goal:
        """This goal moved so that what it asks for lies at ``far`` or beyond, as seen from the
        chain's ``base`` (``d`` = unit(far − base)): out of reach."""
        raise NotImplementedError(f"{self.kind} goals have no place in space to move out of reach")

    def conflict(self, other: Goal) -> Goal:
        """A partner goal on the same site that no pose meets together with this one; ``other`` is
        the same template goal drawn from another random pose (default: ``other`` itself — two
        points, frames or lines of two random poses)."""
        return other

    # ---- drawing (what a picture shows; no renderer is imported here) -----------------------
    def marker(self, view: MarkerView) -> Marker:
        """What to draw for this goal at the pose in ``view``
        (:class:`~nlpik.goals.marker.MarkerView`: the figure, q, every site's frame, the scene's
        size [m]).

        Contract: a :class:`~nlpik.goals.marker.Marker` of shapes in world coordinates
        (:func:`~nlpik.goals.marker.sphere`, :func:`~nlpik.goals.marker.segments`,
        :func:`~nlpik.goals.marker.polygon`, ...) and the label's anchor point (None: no label).
        Shapes with ``status=True`` are coloured met / missed by the renderer, the rest grey.
        Every call for one goal returns the same tags in the same order (the renderer builds the
        meshes once and moves their points).  Numpy only, cheap: it runs once per video frame.
        Default: nothing to draw (a preference such as posture has no place).
        """
        return Marker()

    def marker_label(self, errors: dict[str, float], hard: bool) -> str:
        """The label written at the marker's anchor, from this goal's :meth:`errors` (default:
        the errors in readable units, ``"hard "`` first for a hard goal)."""
        return ("hard " if hard else "") + (format_errors(errors) or self.kind)

    def handle(self) -> np.ndarray | None:
        """The point [m] a user drags to move the goal (and a camera frames), or None."""
        return None

    def moved(self, shift: np.ndarray) -> Goal:
        """A copy moved rigidly by ``shift`` (3,) [m], so that :meth:`handle` moves by it."""
        raise GoalError(f"{self.name}: a {self.kind} goal has no point to move")


# ---- validation helpers shared by the goal kinds -------------------------------------------

#: How a number group is named in messages, where its placeholder is not plain enough.
_LABELS = {"qw,qx,qy,qz": "quaternion"}


def inline_numbers(text: str, n: int | None, what: str, spec: str) -> list[float]:
    """``n`` finite comma-separated numbers (any count for None) of an inline spec's group."""
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise GoalError(
            f"goal {spec!r}: {what} must be comma-separated numbers; got {text!r}"
        ) from None
    if n is not None and len(vals) != n:
        raise GoalError(f"goal {spec!r}: {what} needs {n} numbers; got {len(vals)}")
    if not np.all(np.isfinite(vals)):
        raise GoalError(f"goal {spec!r}: {what} must be finite; got {text!r}")
    return vals


def check_weight(goal: str, weight: float) -> float:
    """A finite weight ≥ 0."""
    try:
        w = float(weight)
    except (TypeError, ValueError):
        raise GoalError(f"{goal}: weight must be a number; got {weight!r}") from None
    if not math.isfinite(w) or w < 0:
        raise GoalError(f"{goal}: weight must be finite and >= 0; got {weight!r}")
    return w


def check_vec(goal: str, what: str, value, n: int) -> tuple[float, ...]:
    """A finite vector of length n."""
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise GoalError(f"{goal}: {what} must be {n} numbers; got {value!r}") from None
    if a.size != n:
        raise GoalError(f"{goal}: {what} must have {n} numbers; got {a.size}")
    if not np.all(np.isfinite(a)):
        raise GoalError(f"{goal}: {what} must be finite; got {a.tolist()}")
    return tuple(float(x) for x in a)


def check_unit(goal: str, what: str, value) -> tuple[float, ...]:
    """A unit 3-vector: any non-zero direction, normalised.

    A vector already unit to round-off is kept bit for bit, so normalising is idempotent and a
    goal rebuilt from its own values (TOML round trip, :meth:`Goal.with_values`) compares equal.
    """
    a = np.asarray(check_vec(goal, what, value, 3))
    n = np.linalg.norm(a)
    if n < 1e-12:
        raise GoalError(f"{goal}: {what} must be a non-zero direction; got {a.tolist()}")
    if abs(n - 1.0) > 1e-12:
        a = a / n
    return tuple(float(x) for x in a)


def check_site(goal: str, site) -> str:
    """A non-empty site name (existence is checked when the problem is built)."""
    if not isinstance(site, str) or not site:
        raise GoalError(f"{goal}: site must be a site name; got {site!r}")
    return site


def norm_within(r, tol: float) -> tuple[ca.SX, np.ndarray, np.ndarray]:
    """Constraint rows (g, lbg, ubg) for |r| ≤ tol.

    With tol > 0 one row (|r|² − tol²)/(2 tol) ≤ 0: smooth (constant Hessian I/tol, no square
    root at r = 0) and in r's units, its violation |r| − tol to first order.  With tol = 0 the
    equalities r = 0 (the squared row would have a zero gradient there).  A box of ±tol per
    component would allow |r| up to √(dim r)·tol.
    """
    if tol > 0:
        return (ca.sumsqr(r) - tol * tol) / (2.0 * tol), np.array([-np.inf]), np.array([0.0])
    n = r.shape[0]
    return r, np.zeros(n), np.zeros(n)


def safe_norm(v, eps: float = 1e-12):
    """sqrt(|v|² + eps²): a norm whose gradient exists at v = 0."""
    return ca.sqrt(ca.sumsqr(v) + eps * eps)
