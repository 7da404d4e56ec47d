"""World axes of every joint coordinate, derived from the one FK.

:class:`JointAxes` is what the geometric baselines (CCD, FABRIK) need beside positions: for a
revolute coordinate k, the world direction ω_k of its axis and the point o_k it turns about; for a
prismatic coordinate, its world sliding direction.  Nothing here is a second FK: ω_k comes from
CasADi AD of the one FK's link rotation R (∂R/∂θ_k = [ω_k]× R, so ω_k = ½ Σᵢ Rᵢ × ∂Rᵢ/∂θ_k over the
columns Rᵢ), the sliding direction is ∂p/∂θ_k, and all of it is compiled into one buffered
Function.  Within one sweep a baseline moves the downstream points rigidly (a rotation about
(o_k, ω_k) is exactly what changing θ_k does to everything it carries) and re-evaluates the FK at
the start of the next sweep.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from nlpik.casadi_fast import BufferedFunction
from nlpik.figure.figure import Figure

if TYPE_CHECKING:
    from nlpik.kinematics.fk import Kinematics


@dataclass
class JointAxes:
    """World frames per coordinate from the one FK, and who carries whom.

    ``fn(q) -> [PL (3, J), O (3, dof), W (3, dof), PS (3, S)]``: link positions, the point each
    coordinate turns about (its link origin), its world axis (revolute) or sliding direction
    (prismatic), and site positions.  ``moves_*[k]`` index the links, coordinates and sites whose
    positions coordinate k carries; ``axes_after[k]`` the coordinates whose axes it turns.
    """

    figure: Figure
    fn: BufferedFunction
    revolute: np.ndarray  # (dof,) bool
    owner: np.ndarray  # (dof,) joint index
    moves_links: list[np.ndarray]
    moves_dofs: list[np.ndarray]
    moves_sites: list[np.ndarray]
    axes_after: list[np.ndarray]

    def __call__(self, q: np.ndarray):
        """Copies of (PL, O, W, PS) at joints q."""
        return [a.copy() for a in self.fn(q)]


def build_joint_axes(kin: Kinematics) -> JointAxes:
    """The :class:`JointAxes` of ``kin``'s figure (use :meth:`Kinematics.joint_axes`, which
    builds it once)."""
    figure = kin.figure
    q = kin.q
    L, O, W = [], [], []
    revolute, owner = [], []
    for ji, j in enumerate(figure.joints):
        R, p = kin.frames.links[j.name]
        L.append(p)
        sl = figure.dof_slice(j.name)
        for k in range(sl.start, sl.stop):
            owner.append(ji)
            revolute.append(j.type == "revolute")
            if j.type == "revolute":
                dR = [ca.jacobian(R[:, i], q[k]) for i in range(3)]
                W.append(0.5 * sum(ca.cross(R[:, i], dR[i]) for i in range(3)))
            else:
                W.append(ca.jacobian(p, q[k]))
            O.append(p)
    PS = [kin.frames.sites[s.name][1] for s in figure.sites]
    cat = lambda xs: ca.densify(ca.horzcat(*xs)) if xs else ca.SX(3, 0)
    fn = ca.Function("joint_axes", [q], [cat(L), cat(O), cat(W), cat(PS)], ["q"], ["PL", "O", "W", "PS"])
    # who carries whom: descendants of each joint (topological order: parents first)
    nj = len(figure.joints)
    desc = [set() for _ in range(nj)]
    for ji in reversed(range(nj)):
        par = figure.joints[ji].parent
        if par is not None:
            pi = figure.joint_index[par]
            desc[pi] |= desc[ji] | {ji}
    site_parent = [figure.joint_index[s.parent] if s.parent is not None else -1 for s in figure.sites]
    moves_links, moves_dofs, moves_sites, axes_after = [], [], [], []
    dof_owner = np.array(owner, dtype=int)
    for k in range(figure.dof):
        ji = owner[k]
        carried = desc[ji] | {ji}
        later_own = [i for i in range(k + 1, figure.dof) if dof_owner[i] == ji]
        below = [i for i in range(figure.dof) if dof_owner[i] in desc[ji]]
        links = sorted(desc[ji] | ({ji} if not revolute[k] else set()))
        moves_links.append(np.array(links, dtype=int))
        moves_dofs.append(np.array(below + (later_own if not revolute[k] else []), dtype=int))
        moves_sites.append(np.array([i for i, sp in enumerate(site_parent) if sp in carried], dtype=int))
        axes_after.append(np.array(sorted(later_own + below), dtype=int) if revolute[k] else np.zeros(0, int))
    return JointAxes(figure, BufferedFunction(fn), np.array(revolute, bool), dof_owner,
                     moves_links, moves_dofs, moves_sites, axes_after)
