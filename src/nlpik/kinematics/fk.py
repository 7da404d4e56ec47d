"""Forward kinematics: the one definition, numeric and symbolic.

``forward_frames(figure, q)`` builds the world frame (R, p) of every link and site by the chain
of products T_world_child = T_world_parent · T_parent_joint · T_motion(θ_joint).  With q a CasADi
symbol it yields expressions (from which goals, gradients and Hessians are built); compiled once
per figure into named ``casadi.Function`` objects it is the numeric FK.  There is no second FK.

T_motion is a product of axis rotations (revolute), a translation (prismatic) or exp([v]×) of a
ball joint's rotation vector.  A figure with mimic joints has its full joint vector φ = E θ + c
(:attr:`~nlpik.figure.figure.Figure.coupling`) expanded inside the same graph, so the FK, its
Jacobians and Hessians take θ and the coupling is differentiated through.

The 9D end effector of a site (Zhao & Badler; the seed) is e(θ) = (p, x̂, ŷ): the position and
the first two columns of the site's rotation matrix, two orthogonal unit axes.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import BufferedFunction
from nlpik.errors import FigureError
from nlpik.figure.figure import Figure
from nlpik.kinematics.axes import JointAxes, build_joint_axes
from nlpik.kinematics.com import com_function
from nlpik.spatial.quaternion import quat_to_matrix
from nlpik.spatial.symbolic import axis_angle_matrix_sym, rotvec_matrix_sym


@dataclass(frozen=True)
class Frames:
    """Symbolic world frames: ``links[name] = (R, p)`` and ``sites[name] = (R, p)``.

    ``before[name] = (R, p)`` is a joint's frame before its own motion (parent · T_parent_joint).
    ``coords[k] = (type, w, o)`` says what coordinate k does, in world coordinates: a revolute
    coordinate turns everything its joint carries about the axis w through the point o
    (∂R/∂θ_k = [w]× R, ∂p/∂θ_k = w × (p − o) for every frame it carries); a prismatic one slides
    it along w (o is None); a ball joint's three coordinates have w = o = None (a rotation vector
    is no fixed axis).  Without mimic joints, coordinate k is entry k of q.
    """

    links: dict
    sites: dict
    before: dict = field(default_factory=dict)
    coords: list = field(default_factory=list)


def forward_frames(figure: Figure, q) -> Frames:
    """World frames of every link and site of ``figure`` at joint vector ``q``
    (SX or MX, (dof, 1))."""
    links: dict = {}
    before: dict = {}
    coords: list = []
    k = 0
    if figure.mimics:
        q = expand_sym(figure, q)
    for j in figure.joints:
        R0 = quat_to_matrix(j.origin_quat)
        p0 = np.asarray(j.origin_xyz).reshape(3, 1)
        if j.parent is None:
            R, p = ca.SX(R0) if isinstance(q, ca.SX) else ca.MX(R0), ca.DM(p0)
        else:
            Rp, pp = links[j.parent]
            R, p = ca.mtimes(Rp, ca.DM(R0)), pp + ca.mtimes(Rp, ca.DM(p0))
        before[j.name] = (R, p)
        if j.type == "revolute":
            for a in j.axes:
                # R · Rot(a, θ) turns about R a, which its own turn leaves where it is
                coords.append(("revolute", ca.mtimes(R, ca.DM(np.array(a).reshape(3, 1))), p))
                R = ca.mtimes(R, axis_angle_matrix_sym(np.array(a), q[k]))
                k += 1
        elif j.type == "prismatic":
            t = 0
            for a in j.axes:
                a = ca.DM(np.array(a).reshape(3, 1))
                coords.append(("prismatic", ca.mtimes(R, a), None))
                t = t + a * q[k]
                k += 1
            p = p + ca.mtimes(R, t)
        elif j.type == "ball":
            coords += [("ball", None, None)] * 3
            R = ca.mtimes(R, rotvec_matrix_sym(q[k : k + 3]))
            k += 3
        links[j.name] = (R, p)
    sites: dict = {}
    for s in figure.sites:
        Rs, ps = ca.DM(quat_to_matrix(s.quat)), ca.DM(np.asarray(s.xyz).reshape(3, 1))
        if s.parent is None:
            sites[s.name] = (Rs, ps)
        else:
            Rp, pp = links[s.parent]
            sites[s.name] = (ca.mtimes(Rp, Rs), pp + ca.mtimes(Rp, ps))
    return Frames(links, sites, before, coords)


def expand_sym(figure: Figure, q):
    """The full joint vector φ (full_dof, 1) of a symbolic θ.

    θ's entries, with each mimic joint's coordinate multiplier · θ_source + offset in its place.
    """
    out = []
    for j in figure.joints:
        if j.name in figure.mimics:
            src, a, b = figure.mimics[j.name]
            out.append(a * q[src] + b)
        else:
            sl = figure.dof_slice(j.name)
            out += [q[i] for i in range(sl.start, sl.stop)]
    return ca.vertcat(*out) if out else q


def end_effector_9d(R, p):
    """The 9×1 end-effector expression e = (p, R[:, 0], R[:, 1])."""
    return ca.vertcat(p, R[:, 0], R[:, 1])


class Kinematics:
    """Compiled FK of one figure: named CasADi Functions and numpy-facing helpers.

    It owns every compiled object of its figure's kinematics (the SX graph, its Functions, their
    buffers, the joint axes); the figure itself holds none, so figures pickle.  A Kinematics
    pickles as its figure and is rebuilt on the other side.  Get the shared one of a figure with
    :func:`kinematics`.  Shapes: ``q`` is ``(dof,)`` or a batch ``(N, dof)``; positions come back
    as ``(..., 3)``, rotations ``(..., 3, 3)`` [m].  Its buffers make one instance unsafe to share
    between threads.
    """

    def __init__(self, figure: Figure) -> None:
        self.figure = figure
        self.q = ca.SX.sym("q", figure.dof)
        frames = forward_frames(figure, self.q)
        self.frames = frames
        S = figure.sites
        P = ca.horzcat(*[frames.sites[s.name][1] for s in S]) if S else ca.SX(3, 0)
        R = ca.horzcat(*[frames.sites[s.name][0] for s in S]) if S else ca.SX(3, 0)
        self.sites_fn = ca.Function(
            "fk_sites", [self.q], [ca.densify(P), ca.densify(R)], ["q"], ["p", "R"]
        )
        L = figure.joints
        PL = ca.horzcat(*[frames.links[j.name][1] for j in L])
        RL = ca.horzcat(*[frames.links[j.name][0] for j in L])
        self.links_fn = ca.Function(
            "fk_links", [self.q], [ca.densify(PL), ca.densify(RL)], ["q"], ["p", "R"]
        )
        self._site_fns: dict[str, ca.Function] = {}
        self._maps: dict[tuple[str, int], ca.Function] = {}
        self._buffered: dict[str, BufferedFunction] = {}
        self._joint_axes: JointAxes | None = None
        self._com_fn: ca.Function | None = None

    def __reduce__(self):
        return (Kinematics, (self.figure,))

    def joint_axes(self) -> JointAxes:
        """World axes and origins of every coordinate (:class:`~nlpik.kinematics.axes.JointAxes`),
        built on first use."""
        if self._joint_axes is None:
            self._joint_axes = build_joint_axes(self)
        return self._joint_axes

    # ---- symbolic --------------------------------------------------------------------------
    def site_sym(self, site: str, q) -> tuple:
        """(R, p) of ``site`` as expressions of a caller's symbol ``q`` (SX or MX)."""
        self.figure.site(site)
        R, p, _ = self.site_function(site)(q)
        return R, p

    def site_function(self, site: str) -> ca.Function:
        """``Function('fk_<site>', [q], [R, p, e9])`` for one site, cached."""
        if site not in self._site_fns:
            self.figure.site(site)
            R, p = self.frames.sites[site]
            self._site_fns[site] = ca.Function(
                f"fk_{site}",
                [self.q],
                [ca.densify(R), ca.densify(p), ca.densify(end_effector_9d(R, p))],
                ["q"],
                ["R", "p", "e"],
            )
        return self._site_fns[site]

    def com_function(self) -> ca.Function:
        """``Function('com', [q], [c])``, the centre of mass [m] (:mod:`nlpik.kinematics.com`);
        an error for a figure without masses."""
        if self._com_fn is None:
            self._com_fn = com_function(self.figure, self.q, self.frames.links)
        return self._com_fn

    def com_sym(self, q):
        """The centre of mass (3×1) as an expression of a caller's symbol ``q``."""
        return self.com_function()(q)

    # ---- numeric ---------------------------------------------------------------------------
    def com(self, q) -> np.ndarray:
        """The figure's centre of mass [m], ``(3,)`` or ``(N, 3)`` for a batch ``(N, dof)``."""
        (c,), batched = self._eval(self.com_function(), q, "com")
        return c.T if batched else c.ravel()

    def _eval(self, fn: ca.Function, q, key: str):
        q = self.figure.check_q(q)
        if q.ndim == 1:  # the buffered call path (no DM conversion); copies, as buffers are reused
            if key not in self._buffered:
                self._buffered[key] = BufferedFunction(fn)
            return [o.copy() for o in self._buffered[key](q)], False
        n = q.shape[0]
        mkey = (key, n)
        if mkey not in self._maps:
            if len(self._maps) >= 16:  # batch sizes vary in loops: keep the cache bounded
                self._maps.pop(next(iter(self._maps)))
            self._maps[mkey] = fn.map(n, "thread", 2) if n > 1 else fn
        return [np.asarray(o) for o in self._maps[mkey].call([q.T])], True

    def sites(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(..., S, 3)`` and rotations ``(..., S, 3, 3)`` of all sites, in figure
        order."""
        (P, R), batched = self._eval(self.sites_fn, q, "sites")
        return _unpack(P, R, len(self.figure.sites), batched)

    def links(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(..., J, 3)`` and rotations ``(..., J, 3, 3)`` of all link (joint) frames."""
        (P, R), batched = self._eval(self.links_fn, q, "links")
        return _unpack(P, R, len(self.figure.joints), batched)

    def pose(self, q, site: str) -> np.ndarray:
        """Homogeneous T_world_site, ``(4, 4)`` or ``(N, 4, 4)``."""
        (R, p, _), batched = self._eval(self.site_function(site), q, "site:" + site)
        if not batched:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p.ravel()
            return T
        n = p.shape[1]
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, :3] = R.reshape(3, n, 3).transpose(1, 0, 2)
        T[:, :3, 3] = p.T
        return T

    def end_effector(self, q, site: str) -> np.ndarray:
        """The 9D end effector e(θ) = (position, x-axis, y-axis), ``(9,)`` or ``(N, 9)``."""
        (_, _, e), batched = self._eval(self.site_function(site), q, "site:" + site)
        return e.T if batched else e.ravel()

    def jacobian(self, q, site: str) -> np.ndarray:
        """∂e/∂θ of the 9D end effector by CasADi AD, ``(9, dof)`` or ``(N, 9, dof)``; rows 0–2 are
        the position Jacobian."""
        key = "jac:" + site
        if key not in self._site_fns:
            f = self.site_function(site)
            e = f(self.q)[2]
            self._site_fns[key] = ca.Function(
                f"jac_{site}", [self.q], [ca.densify(ca.jacobian(e, self.q))]
            )
        (J,), batched = self._eval(self._site_fns[key], q, key)
        if not batched:
            return J
        return J.reshape(9, -1, self.figure.dof).transpose(1, 0, 2)


def _unpack(P: np.ndarray, R: np.ndarray, n: int, batched: bool):
    if not batched:
        return P.T.copy(), R.reshape(3, n, 3).transpose(1, 0, 2).copy()
    N = P.shape[1] // n
    pos = P.reshape(3, N, n).transpose(1, 2, 0)
    rot = R.reshape(3, N, n, 3).transpose(1, 2, 0, 3)
    return pos, rot


_SHARED: dict[tuple[int, int], Kinematics] = {}


def kinematics(figure: Figure) -> Kinematics:
    """The compiled :class:`Kinematics` of ``figure``, built once per figure and thread.

    The cache lives here, keyed by the figure object's identity and the calling thread, and drops
    a figure's entry when the figure is garbage-collected; nothing is stored on the figure.
    """
    if not isinstance(figure, Figure):
        raise FigureError(f"kinematics() needs a Figure; got {type(figure).__name__}")
    key = (id(figure), threading.get_ident())
    kin = _SHARED.get(key)
    if kin is None or kin.figure is not figure:
        kin = Kinematics(figure)
        _SHARED[key] = kin
        weakref.finalize(figure, _SHARED.pop, key, None)
    return kin
