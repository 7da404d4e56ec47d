"""World axes of every joint coordinate, derived from the one FK.

:class:`JointAxes` is what the geometric baselines (CCD, FABRIK) need beside positions: for a
revolute coordinate k, the world direction ω_k of its axis and the point o_k it turns about; for a
prismatic coordinate, its world sliding direction.  Nothing here is a second FK: ω_k comes from
CasADi AD of the one FK's link rotation R (∂R/∂θ_k = [ω_k]× R, so ω_k = ½ Σᵢ Rᵢ × ∂Rᵢ/∂θ_k over the
columns Rᵢ), the sliding direction is ∂p/∂θ_k, and all of it is compiled into one buffered
Function.  Within one sweep a baseline moves the downstream points rigidly (a rotation about
(o_k, ω_k) is exactly what changing θ_k does to everything it carries) and re-evaluates the FK at
the start of the next sweep.

A ball joint's coordinates are a rotation vector, not angles about axes, so changing one of them
is no rigid turn about a fixed line.  For them ω_k is instead the joint frame's k-th axis before
the joint's motion (fixed to its parent): a turn by φ about (o_k, ω_k) is exactly a change of the
rotation vector, v' = log(Rot(e_k, φ) exp(v)), which :meth:`JointAxes.turn` makes — so a baseline
turns a ball joint about three fixed axes, as it would a 3-axis revolute joint, and none of the
three turns the other two.  Mimic joints move several links per coordinate, so a figure with them
has no JointAxes (the error says what to do).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from nlpik.compiled.buffered import BufferedFunction
from nlpik.errors import FigureError
from nlpik.figure.coordinates import ball_turn
from nlpik.figure.figure import Figure

if TYPE_CHECKING:
    from nlpik.kinematics.fk import Kinematics


@dataclass
class JointAxes:
    """World frames per coordinate from the one FK, and who carries whom.

    ``fn(q) -> [PL (3, J), O (3, dof), W (3, dof), PS (3, S)]``: link positions, the point each
    coordinate turns about (its link origin), its world axis (revolute, ball) or sliding
    direction (prismatic), and site positions.  ``revolute[k]``: coordinate k turns (revolute or
    ball); ``ball[k]``: it is a ball joint's, changed by :meth:`turn`.  ``moves_*[k]`` index the
    links, coordinates and sites whose positions coordinate k carries; ``axes_after[k]`` the
    coordinates whose axes it turns.
    """

    figure: Figure
    fn: BufferedFunction
    revolute: np.ndarray  # (dof,) bool
    owner: np.ndarray  # (dof,) joint index
    moves_links: list[np.ndarray]
    moves_dofs: list[np.ndarray]
    moves_sites: list[np.ndarray]
    axes_after: list[np.ndarray]
    ball: np.ndarray  # (dof,) bool
    ball_axis: np.ndarray  # (dof,) int: the component (0, 1, 2) of a ball coordinate, −1 elsewhere

    def __call__(self, q: np.ndarray):
        """Copies of (PL, O, W, PS) at joints q."""
        return [a.copy() for a in self.fn(q)]

    def turn(self, q, k: int, angle: float) -> None:
        """Turn (or slide) what coordinate k carries by ``angle``, changing ``q`` in place.

        Everything k carries turns by ``angle`` [rad] about (O_k, W_k) — or, for a prismatic k,
        slides by ``angle`` [m] along W_k: q[k] += angle, except for a ball joint, whose three
        coordinates become log(Rot(e, angle) exp(v)) (:func:`~nlpik.figure.coordinates.ball_turn`).
        ``q`` is a list or an array.
        """
        if not self.ball[k]:
            q[k] += angle
            return
        i = int(self.ball_axis[k])
        start = k - i
        v = ball_turn([q[start], q[start + 1], q[start + 2]], i, angle)
        for i in range(3):
            q[start + i] = float(v[i])


def build_joint_axes(kin: Kinematics) -> JointAxes:
    """The :class:`JointAxes` of ``kin``'s figure (use :meth:`Kinematics.joint_axes`, which
    builds it once)."""
    figure = kin.figure
    if figure.mimics:
        coupled = list(figure.mimics.items())[:4]
        pairs = ", ".join(f"{m} follows {figure.dof_names[k]}" for m, (k, _, _) in coupled)
        raise FigureError(
            f"figure {figure.name!r} couples coordinates through mimic joints ({pairs}): one "
            "coordinate moves several joints, so it has no single axis to turn about, and the "
            "geometric baselines (ccd, fabrik) cannot take it; load it with its mimic joints free "
            "(load_urdf(..., mimic=False), nlpik --free-mimic) or use a gradient-based back end"
        )
    q = kin.q
    L, origins, W = [], [], []
    revolute, owner, is_ball, ball_axis = [], [], [], []
    for ji, j in enumerate(figure.joints):
        R, p = kin.frames.links[j.name]
        L.append(p)
        sl = figure.dof_slice(j.name)
        for k in range(sl.start, sl.stop):
            owner.append(ji)
            revolute.append(j.type in ("revolute", "ball"))
            is_ball.append(j.type == "ball")
            ball_axis.append(k - sl.start if j.type == "ball" else -1)
            if j.type == "ball":
                W.append(kin.frames.before[j.name][0][:, k - sl.start])
            elif j.type == "revolute":
                dR = [ca.jacobian(R[:, i], q[k]) for i in range(3)]
                W.append(0.5 * sum(ca.cross(R[:, i], dR[i]) for i in range(3)))
            else:
                W.append(ca.jacobian(p, q[k]))
            origins.append(p)
    PS = [kin.frames.sites[s.name][1] for s in figure.sites]

    def cat(xs):
        return ca.densify(ca.horzcat(*xs)) if xs else ca.SX(3, 0)

    fn = ca.Function(
        "joint_axes", [q], [cat(L), cat(origins), cat(W), cat(PS)], ["q"], ["PL", "O", "W", "PS"]
    )
    # who carries whom: descendants of each joint (topological order: parents first)
    nj = len(figure.joints)
    desc = [set() for _ in range(nj)]
    for ji in reversed(range(nj)):
        par = figure.joints[ji].parent
        if par is not None:
            pi = figure.joint_index[par]
            desc[pi] |= desc[ji] | {ji}
    site_parent = [
        figure.joint_index[s.parent] if s.parent is not None else -1 for s in figure.sites
    ]
    moves_links, moves_dofs, moves_sites, axes_after = [], [], [], []
    dof_owner = np.array(owner, dtype=int)
    for k in range(figure.dof):
        ji = owner[k]
        carried = desc[ji] | {ji}
        # a ball joint's axes are fixed to its parent: its own turns do not move them
        later_own = (
            [] if is_ball[k] else [i for i in range(k + 1, figure.dof) if dof_owner[i] == ji]
        )
        below = [i for i in range(figure.dof) if dof_owner[i] in desc[ji]]
        links = sorted(desc[ji] | ({ji} if not revolute[k] else set()))
        moves_links.append(np.array(links, dtype=int))
        moves_dofs.append(np.array(below + (later_own if not revolute[k] else []), dtype=int))
        moves_sites.append(
            np.array([i for i, sp in enumerate(site_parent) if sp in carried], dtype=int)
        )
        axes_after.append(
            np.array(sorted(later_own + below), dtype=int) if revolute[k] else np.zeros(0, int)
        )
    return JointAxes(
        figure,
        BufferedFunction(fn),
        np.array(revolute, bool),
        dof_owner,
        moves_links,
        moves_dofs,
        moves_sites,
        axes_after,
        np.array(is_ball, bool),
        np.array(ball_axis, dtype=int),
    )
