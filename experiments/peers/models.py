"""The race's models, targets, start and success test, shared by every library.

A model: an nlpik figure exported to URDF (:mod:`urdf_export`), its goal frames (one 6D pose per
frame), tolerances, the time budget of the restarts protocol and the number of targets.  Targets
are the FK of seeded uniform random joint vectors within the limits (so every one is reachable);
the start is the middle of every joint's range (0 where unlimited), the same for every library.

Success (:meth:`Model.check`) is judged with pinocchio's FK of the returned joints — not nlpik's
— against every goal frame: position error ≤ ``tol_pos`` [m] and rotation angle ≤ ``tol_rot``
[rad], and every joint within its limits (1e-6 slack, as nlpik's judge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from urdf_export import export

from nlpik.figure import builtin_figure
from nlpik.goals import PoseGoal
from nlpik.kinematics import kinematics
from nlpik.problem import build_problem

#: Beyond this many DoF the success test uses MuJoCo's FK (pinocchio's Data needs nv³ memory).
PINOCCHIO_MAX_DOF = 100
HUMANOID_FRAMES = ("left_hand", "right_hand", "left_foot", "right_foot", "head_top")


@dataclass
class Model:
    """One model of the race (see the module docstring)."""

    name: str
    figure_spec: str
    frames: tuple[str, ...]
    tol_pos: float
    tol_rot: float
    budget: float  # restarts protocol: wall-clock budget per target [s]
    cap: float  # one-start protocol: wall-clock cap per target [s]
    n_targets: int
    seed: int
    figure: object = field(init=False)
    urdf: str = field(init=False)
    joint_names: list[str] = field(init=False)

    def __post_init__(self) -> None:
        """Export the URDF, draw the targets, build nlpik's problem, check the two FKs agree."""
        self.figure = builtin_figure(self.figure_spec)
        self.urdf, self.joint_names = export(self.figure)
        if self.figure.dof <= PINOCCHIO_MAX_DOF:
            import pinocchio as pin

            self.pin = pin
            self.pm = pin.buildModelFromXML(self.urdf)
            self.pd = self.pm.createData()
            joints = self.pm.joints
            self.idx = np.array([joints[self.pm.getJointId(n)].idx_q for n in self.joint_names])
            self.fids = [self.pm.getFrameId(f) for f in self.frames]
        else:  # pinocchio's Data holds nv³ tensors: > 8 GB at 1000 DoF
            import mujoco

            self.mj = mujoco
            self.mm = mujoco.MjModel.from_xml_string(self.urdf)
            self.md = mujoco.MjData(self.mm)
            obj = mujoco.mjtObj
            self.adr = np.array(
                [
                    self.mm.jnt_qposadr[mujoco.mj_name2id(self.mm, obj.mjOBJ_JOINT, n)]
                    for n in self.joint_names
                ]
            )
            self.bids = [mujoco.mj_name2id(self.mm, obj.mjOBJ_BODY, f) for f in self.frames]
        self.lo, self.hi = self.figure.lower, self.figure.upper
        self.start = np.where(
            np.isfinite(self.lo) & np.isfinite(self.hi), (self.lo + self.hi) / 2, 0.0
        )
        self.targets, self.q_true = self._targets()
        self.goal_T = None
        goals = [
            PoseGoal.from_matrix(f, T) for f, T in zip(self.frames, self.targets[0], strict=True)
        ]
        self.problem = build_problem(
            self.figure, goals, tolerances={"position": self.tol_pos, "orientation": self.tol_rot}
        )
        self._check_fk()

    def _targets(self):
        rng = np.random.default_rng(self.seed)
        kin = kinematics(self.figure)
        out, qs = [], []
        for _ in range(self.n_targets):
            q = self.figure.random_q(rng)
            out.append([kin.pose(q, f) for f in self.frames])
            qs.append(q)
        return out, qs

    def _check_fk(self) -> None:
        """Nlpik's FK and pinocchio's (from the exported URDF) agree: the same kinematics."""
        kin = kinematics(self.figure)
        for q in self.q_true[:5]:
            for f, T in zip(self.frames, self.fk(q), strict=True):
                if not np.allclose(T, kin.pose(q, f), atol=1e-9):
                    raise RuntimeError(
                        f"{self.name}: the URDF's FK differs from nlpik's at frame {f}"
                    )

    def pack(self, targets) -> np.ndarray:
        """Nlpik's parameter vector for these target poses."""
        return self.problem.pack(
            [PoseGoal.from_matrix(f, T) for f, T in zip(self.frames, targets, strict=True)]
        )

    def fk(self, q: np.ndarray) -> list[np.ndarray]:
        """World poses (4×4) of the goal frames at nlpik-ordered joints q.

        By pinocchio, or by MuJoCo beyond :data:`PINOCCHIO_MAX_DOF`.
        """
        if self.figure.dof > PINOCCHIO_MAX_DOF:
            d = self.md
            d.qpos[self.adr] = q
            self.mj.mj_kinematics(self.mm, d)
            out = []
            for b in self.bids:
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = d.xmat[b].reshape(3, 3), d.xpos[b]
                out.append(T)
            return out
        pin = self.pin
        qp = np.zeros(self.pm.nq)
        qp[self.idx] = q
        pin.framesForwardKinematics(self.pm, self.pd, qp)
        return [self.pd.oMf[i].homogeneous for i in self.fids]

    def errors(self, q, targets) -> tuple[float, float, float]:
        """(largest position error [m], largest rotation angle [rad], largest limit violation)."""
        q = np.asarray(q, dtype=float)
        if q.shape != self.lo.shape or not np.all(np.isfinite(q)):
            return math.inf, math.inf, math.inf
        pe = re = 0.0
        for T, G in zip(self.fk(q), targets, strict=True):
            pe = max(pe, float(np.linalg.norm(T[:3, 3] - G[:3, 3])))
            re = max(re, _angle(G[:3, :3].T @ T[:3, :3]))
        viol = float(max(0.0, np.max(self.lo - q), np.max(q - self.hi)))
        return pe, re, viol

    def check(self, q, targets) -> bool:
        """The shared success test."""
        pe, re, viol = self.errors(q, targets)
        return pe <= self.tol_pos and re <= self.tol_rot and viol <= 1e-6

    def met(self, q) -> bool:
        """The success test against the current targets (for the peers' own stopping rules)."""
        return self.check(q, self.goal_T)


def _angle(R: np.ndarray) -> float:
    s = 0.5 * math.sqrt(
        (R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2 + (R[1, 0] - R[0, 1]) ** 2
    )
    return math.atan2(s, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0)


def models(quick: bool = False, names=None):
    """The race: Panda, humanoid (50 DoF, five pose goals), chains of 100 and 1000 joints.

    Seeds 20000+ are held out: nothing in nlpik was tuned on them.  The Panda runs twice: at the
    protocol's 1e-4 m / 1e-3 rad and at TRAC-IK's 1e-5 with a 5 ms budget.
    """
    n = 20 if quick else 200
    specs = [
        ("panda", "panda", ("panda_hand_tcp",), 1e-4, 1e-3, 0.005, 0.05, n, 20001),
        ("panda-1e-5", "panda", ("panda_hand_tcp",), 1e-5, 1e-5, 0.005, 0.05, n, 20001),
        ("humanoid", "humanoid", HUMANOID_FRAMES, 1e-4, 1e-3, 0.020, 0.2, n, 20002),
        ("chain-100", "chain-100", ("tip",), 1e-4, 1e-3, 0.020, 0.1, n, 20003),
        ("chain-1000", "chain-1000", ("tip",), 1e-4, 1e-3, 0.050, 0.5, max(n // 4, 10), 20004),
    ]
    for spec in specs:  # built one at a time: a model holds compiled functions
        if names is None or spec[0] in names:
            yield Model(*spec)
