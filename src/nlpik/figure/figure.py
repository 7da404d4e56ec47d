"""Figure: an immutable tree of joints with named end-effector sites."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from nlpik.errors import FigureError, choices, closest, did_you_mean
from nlpik.figure.joint import Joint, Site
from nlpik.figure.mass import LinkMass, check_masses
from nlpik.figure.mimic import limits_with_mimic, resolve_mimic
from nlpik.figure.shapes import Capsule, check_shapes


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of ``a`` is finite: a finite sum says so at once (the cheap test, a few
    hundred ns on a solve's hot path); an overflowing sum of finite entries falls back to the
    entrywise one."""
    return math.isfinite(a.sum()) or bool(np.all(np.isfinite(a)))


@dataclass(frozen=True)
class Figure:
    """A hierarchical model: joints in topological order (parents first) and sites.

    The joint vector θ concatenates every joint's free coordinates in that order;
    ``dof_slice(name)`` gives a joint's slice of it.  Joint names are unique among the joints and
    site names among the sites, but a joint and a site may share a name (URDF keeps joints and
    links apart, and nlpik names a URDF link's site after it): a name is looked up as a joint by
    :meth:`joint` and as a site by :meth:`site`.  Construction validates the tree and raises
    :class:`~nlpik.errors.FigureError` naming the offending joint or site.

    Mimic joints (:attr:`Joint.mimic`) have no entry of their own in θ.  Then :attr:`dof`,
    :attr:`dof_names`, :attr:`lower`, :attr:`upper` and :attr:`rest` are about the free
    coordinates only, and the *full* joint vector φ (one entry per axis of every joint, the mimic
    ones included: :attr:`full_dof`, :attr:`full_dof_names`, :meth:`full_slice`) is
    φ = E θ + c (:meth:`expand`, :attr:`coupling`), which the forward kinematics applies inside its
    one graph.  A free coordinate's limits are its own joint's intersected with those its mimic
    joints imply (lower_m ≤ multiplier · θ + offset ≤ upper_m), so every θ within the limits puts
    every joint within its own.  Without mimic joints φ = θ.

    ``masses`` (:class:`~nlpik.figure.mass.LinkMass`, the mass model behind the centre of mass) and
    ``shapes`` (:class:`~nlpik.figure.shapes.Capsule`, collision primitives) hang from joints as
    sites do; both may be empty.
    """

    name: str
    joints: tuple[Joint, ...]
    sites: tuple[Site, ...] = ()
    meta: dict = field(default_factory=dict, compare=False, hash=False)
    masses: tuple[LinkMass, ...] = ()
    shapes: tuple[Capsule, ...] = ()

    def __post_init__(self) -> None:
        joints = tuple(self.joints)
        sites = tuple(self.sites)
        for kind, items in (("joint", joints), ("site", sites)):
            seen: set[str] = set()
            for item in items:
                if item.name in seen:
                    raise FigureError(
                        f"figure {self.name!r}: duplicate {kind} name {item.name!r}; "
                        f"{kind} names must be unique (a joint and a site may "
                        "share one)"
                    )
                seen.add(item.name)
        names = {j.name for j in joints}
        for j in joints:
            if j.parent is not None and j.parent not in names:
                raise FigureError(
                    f"figure {self.name!r}: joint {j.name!r} has unknown parent {j.parent!r}"
                    f"{did_you_mean(j.parent, names - {j.name})}; "
                    f"valid parents: None (the world) or {choices(sorted(names - {j.name}))}"
                )
        for s in sites:
            if s.parent is not None and s.parent not in names:
                raise FigureError(
                    f"figure {self.name!r}: site {s.name!r} has unknown parent joint {s.parent!r}"
                    f"{did_you_mean(s.parent, names)}; "
                    f"valid: None (the world) or {choices(sorted(names))}"
                )
        object.__setattr__(self, "joints", _topological(self.name, joints))
        object.__setattr__(self, "sites", sites)
        object.__setattr__(self, "masses", tuple(self.masses))
        object.__setattr__(self, "shapes", tuple(self.shapes))
        check_masses(self.name, self.masses, names)
        check_shapes(self.name, self.shapes, names)
        if any(j.mimic for j in self.joints):
            _ = self._limits  # resolves the mimic joints: raises on a bad source, cycle, no room

    # ---- structure -------------------------------------------------------------------------
    @cached_property
    def joint_index(self) -> dict[str, int]:
        """Joint name → position in :attr:`joints`."""
        return {j.name: i for i, j in enumerate(self.joints)}

    @cached_property
    def site_index(self) -> dict[str, int]:
        """Site name → position in :attr:`sites`."""
        return {s.name: i for i, s in enumerate(self.sites)}

    @cached_property
    def _offsets(self) -> np.ndarray:
        return np.cumsum([0] + [0 if j.mimic else j.dof for j in self.joints])

    @cached_property
    def _full_offsets(self) -> np.ndarray:
        return np.cumsum([0] + [j.dof for j in self.joints])

    @property
    def dof(self) -> int:
        """Length of the joint vector θ: the free coordinates (mimic joints have none)."""
        return int(self._offsets[-1])

    def dof_slice(self, joint: str) -> slice:
        """The slice of θ that belongs to ``joint`` (empty for a fixed or a mimic joint)."""
        self.joint(joint)  # raises with the valid names
        i = self.joint_index[joint]
        return slice(int(self._offsets[i]), int(self._offsets[i + 1]))

    @cached_property
    def dof_names(self) -> tuple[str, ...]:
        """Names of the entries of θ (:attr:`Joint.dof_names` of the free joints)."""
        return tuple(n for j in self.joints if not j.mimic for n in j.dof_names)

    @cached_property
    def dof_joints(self) -> tuple[Joint, ...]:
        """The joint each entry of θ belongs to (length :attr:`dof`)."""
        return tuple(j for j in self.joints if not j.mimic for _ in range(j.dof))

    @cached_property
    def dof_index(self) -> dict[str, int]:
        """Coordinate name (see :attr:`Joint.dof_names`) → index in θ."""
        return {n: i for i, n in enumerate(self.dof_names)}

    # ---- mimic joints: the full joint vector ----------------------------------------------
    @cached_property
    def mimics(self) -> dict[str, tuple[int, float, float]]:
        """Mimic joint name → (index in θ of the coordinate it follows, multiplier, offset).

        Chains of mimic joints are resolved to the free coordinate at their end; empty without
        mimic joints.
        """
        resolved = resolve_mimic(self.name, self.joints)
        return {name: (self.dof_slice(src).start, a, b) for name, (src, a, b) in resolved.items()}

    @property
    def full_dof(self) -> int:
        """Length of the full joint vector φ: every axis of every joint, mimic joints included."""
        return int(self._full_offsets[-1])

    def full_slice(self, joint: str) -> slice:
        """The slice of the full joint vector φ that belongs to ``joint``."""
        self.joint(joint)
        i = self.joint_index[joint]
        return slice(int(self._full_offsets[i]), int(self._full_offsets[i + 1]))

    @cached_property
    def full_dof_names(self) -> tuple[str, ...]:
        """Names of the entries of φ (equal to :attr:`dof_names` without mimic joints)."""
        return tuple(n for j in self.joints for n in j.dof_names)

    @cached_property
    def coupling(self) -> tuple[np.ndarray, np.ndarray]:
        """(E (full_dof, dof), c (full_dof,)) with the full joint vector φ = E θ + c (read-only)."""
        E = np.zeros((self.full_dof, self.dof))
        c = np.zeros(self.full_dof)
        for j in self.joints:
            full = self.full_slice(j.name)
            if j.name in self.mimics:
                k, a, b = self.mimics[j.name]
                E[full.start, k], c[full.start] = a, b
            else:
                own = self.dof_slice(j.name)
                E[full, own] = np.eye(j.dof)
        E.flags.writeable = False
        c.flags.writeable = False
        return E, c

    def expand(self, q) -> np.ndarray:
        """The full joint vector φ = E θ + c of ``q``: (..., dof) → (..., full_dof)."""
        q = self.check_q(q)
        if not self.mimics:
            return q.copy()
        E, c = self.coupling
        return q @ E.T + c

    def joint(self, name: str) -> Joint:
        """The joint called ``name``; the error lists the valid names."""
        try:
            return self.joints[self.joint_index[name]]
        except KeyError:
            raise FigureError(
                f"figure {self.name!r} has no joint "
                f"{name!r}{did_you_mean(name, self.joint_index)}; valid joints: "
                f"{closest(name, self.joint_index)}"
            ) from None

    def site(self, name: str) -> Site:
        """The site called ``name``; the error lists the valid names."""
        try:
            return self.sites[self.site_index[name]]
        except KeyError:
            raise FigureError(self.no_site(name)) from None

    def no_site(self, name: str) -> str:
        """Why ``name`` is not a site, in one line (:func:`no_site_message`)."""
        return no_site_message(
            self.name, name, self.site_index, self.meta.get("links_not_sites", ())
        )

    @cached_property
    def children(self) -> dict[str | None, tuple[str, ...]]:
        """Parent name (``None`` = world) → names of its child joints."""
        out: dict[str | None, list[str]] = {}
        for j in self.joints:
            out.setdefault(j.parent, []).append(j.name)
        return {k: tuple(v) for k, v in out.items()}

    def chain_to(self, name: str) -> tuple[str, ...]:
        """Joint names from the root down to ``name``: a site's parent joint, or a joint.

        A name that is both a site's and a joint's is taken as the site.
        """
        parent = self.site(name).parent if name in self.site_index else self.joint(name).name
        path = []
        while parent is not None:
            path.append(parent)
            parent = self.joints[self.joint_index[parent]].parent
        return tuple(reversed(path))

    @property
    def total_mass(self) -> float:
        """Σ of the link masses [kg] (0 without a mass model)."""
        return float(sum(m.mass for m in self.masses))

    # ---- vectors ---------------------------------------------------------------------------
    @cached_property
    def lower(self) -> np.ndarray:
        """Lower limits of θ, shape (dof,) [rad or m] (with mimic joints: see the class)."""
        return self._limits[0]

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper limits of θ, shape (dof,)."""
        return self._limits[1]

    @cached_property
    def rest(self) -> np.ndarray:
        """Rest pose θ₀, shape (dof,): the free joints' rest values.

        With mimic joints they are clipped into the limits those imply.
        """
        r = np.array([x for j in self.joints if not j.mimic for x in j.rest], dtype=float)
        return np.clip(r, self.lower, self.upper) if self.mimics else r

    @cached_property
    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([x for j in self.joints if not j.mimic for x in j.lower], dtype=float)
        hi = np.array([x for j in self.joints if not j.mimic for x in j.upper], dtype=float)
        return limits_with_mimic(self.name, lo, hi, self.mimics, self.joint, self.dof_names)

    def check_q(self, q, what: str = "q") -> np.ndarray:
        """``q`` as a float vector of length :attr:`dof`, or a clear error."""
        a = np.asarray(q, dtype=float)
        if a.shape[-1:] != (self.dof,):
            raise FigureError(
                f"{what} must have {self.dof} entries for figure {self.name!r}; got shape {a.shape}"
            )
        if not all_finite(a):
            raise FigureError(
                f"{what} has non-finite entries at {np.flatnonzero(~np.isfinite(a)).tolist()[:10]}"
            )
        return a

    def random_q(
        self,
        rng: np.random.Generator | int | None = None,
        n: int | None = None,
        unbounded_range: float = np.pi,
    ) -> np.ndarray:
        """Uniform random joint vector(s) within the limits;
        unlimited axes use ±``unbounded_range``."""
        rng = np.random.default_rng(rng)
        lo = np.where(np.isfinite(self.lower), self.lower, -unbounded_range)
        hi = np.where(np.isfinite(self.upper), self.upper, unbounded_range)
        size = (self.dof,) if n is None else (n, self.dof)
        return rng.uniform(lo, hi, size=size)

    def summary(self) -> dict:
        """Name, DoF, joint and site counts, site names: what ``nlpik figures`` prints."""
        return {
            "name": self.name,
            "dof": self.dof,
            "joints": len(self.joints),
            "sites": [s.name for s in self.sites],
        }

    def __repr__(self) -> str:
        return (
            f"Figure({self.name!r}, dof={self.dof}, joints={len(self.joints)}, "
            f"sites={len(self.sites)})"
        )


def _topological(figure: str, joints: tuple[Joint, ...]) -> tuple[Joint, ...]:
    """Parents before children, keeping the given order among siblings; detects cycles."""
    by_name = {j.name: j for j in joints}
    state: dict[str, int] = {}  # 1 = visiting, 2 = done
    out: list[Joint] = []
    for start in joints:
        stack = []
        node: str | None = start.name
        while node is not None and state.get(node) != 2:
            if state.get(node) == 1:
                cycle = " -> ".join(stack[stack.index(node) :] + [node])
                raise FigureError(
                    f"figure {figure!r}: joints form a cycle: {cycle}; a figure must be a tree"
                )
            state[node] = 1
            stack.append(node)
            node = by_name[node].parent
        for name in reversed(stack):
            state[name] = 2
            out.append(by_name[name])
    return tuple(out)


def no_site_message(figure: str, name: str, sites, links_not_sites=()) -> str:
    """Why ``name`` is not one of figure ``figure``'s ``sites``, in one line: the closest valid
    names or, for a URDF link left out of the default sites (:mod:`nlpik.figure.urdf_sites`), how
    to ask for every link. The one message of every place that looks a site up."""
    if name in links_not_sites:
        return (
            f"figure {figure!r} has no site {name!r}: it is a link, but a URDF's sites are "
            f"its root, leaf and frame links ({closest(name, sites)}); load it with "
            "--all-links (a config's [figure]: params = { all_links = true }) to make every "
            "link a site"
        )
    return (
        f"figure {figure!r} has no site {name!r}{did_you_mean(name, sites)}; "
        f"valid sites: {closest(name, sites)}"
    )
