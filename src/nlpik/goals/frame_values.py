"""Numeric frames at a joint vector (or a batch of them): what a goal's error measures read.

Most goal kinds judge their site's frame alone (:meth:`~nlpik.goals.base.Goal.errors`).  Kinds
that need more — another site's frame (relative goals), the link frames their capsules hang from
(collision), the centre of mass (centre-of-mass and support goals) — read it from a
:class:`FrameValues` in :meth:`~nlpik.goals.base.Goal.errors_in`, which computes the link frames
and the centre of mass on first use through the figure's compiled kinematics (the one FK).
Shapes: with ``q`` of shape ``(dof,)`` frames are ``(3, 3)`` and ``(3,)``; with ``(n, dof)``
they gain a leading axis of n.
"""

from __future__ import annotations

import numpy as np

from nlpik.kinematics.fk import kinematics


class FrameValues:
    """Site frames (given), link frames and the centre of mass (computed on demand) at ``q``.

    Args:
        figure: the figure.
        q: ``(dof,)`` or a batch ``(n, dof)``.
        site_R: every site's rotation, ``(S, 3, 3)`` or ``(n, S, 3, 3)``, figure order.
        site_p: every site's position, ``(S, 3)`` or ``(n, S, 3)``.
        kin: the figure's :class:`~nlpik.kinematics.fk.Kinematics` (default: the shared one).
    """

    def __init__(self, figure, q, site_R, site_p, kin=None) -> None:
        self.figure = figure
        self.kin = kin if kin is not None else kinematics(figure)
        self.q = q
        self.site_R = site_R
        self.site_p = site_p
        self._links: tuple[np.ndarray, np.ndarray] | None = None
        self._com: np.ndarray | None = None

    @property
    def batched(self) -> bool:
        """Whether ``q`` is a batch ``(n, dof)``."""
        return self.q.ndim == 2

    def row(self, i: int) -> FrameValues:
        """The frames of row i of a batch."""
        return FrameValues(self.figure, self.q[i], self.site_R[i], self.site_p[i], self.kin)

    def site(self, name: str | None) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(R, p) of site ``name``; (None, None) for no site."""
        if name is None:
            return None, None
        i = self.figure.site_index[name]
        return self.site_R[..., i, :, :], self.site_p[..., i, :]

    def link(self, joint: str | None) -> tuple[np.ndarray, np.ndarray]:
        """(R, p) of the link frame of ``joint`` (identity and 0 for the world, None)."""
        if joint is None:
            lead = self.q.shape[:-1]
            return np.broadcast_to(np.eye(3), (*lead, 3, 3)), np.zeros((*lead, 3))
        if self._links is None:
            P, R = self.kin.links(self.q)
            self._links = (R, P)
        i = self.figure.joint_index[joint]
        return self._links[0][..., i, :, :], self._links[1][..., i, :]

    def com(self) -> np.ndarray:
        """The centre of mass [m], ``(3,)`` or ``(n, 3)``."""
        if self._com is None:
            self._com = self.kin.com(self.q)
        return self._com


def frames_at(figure, q: np.ndarray) -> FrameValues:
    """The frames of ``figure`` at ``q`` (``(dof,)`` or ``(n, dof)``), its sites computed now."""
    kin = kinematics(figure)
    P, R = kin.sites(q)
    return FrameValues(figure, np.asarray(q, dtype=float), R, P, kin)
