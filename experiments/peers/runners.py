"""One runner per library: set up once per model (untimed), then ``solve(targets, q0, deadline)``.

``targets`` is a list of 4×4 world poses, one per goal frame of the model; ``q0`` and the returned
joints are in nlpik's coordinate order (each runner maps to its library's order by joint name);
``deadline`` is a ``time.perf_counter()`` value the runner's own loop stops at (libraries whose
solve cannot be interrupted — ikpy, drake, IPOPT — get it as their time limit where they have
one).  Each runner returns (q, iterations).  The loops are the libraries' documented ones:
pinocchio's CLIK example (damped least squares on the SE(3) log error, step 0.1, damping
1e-12, joints clipped to the limits), pink and mink (a QP per step with their configuration
limits, solver daqp), ikpy (its scipy optimiser on the whole frame), drake
(``InverseKinematics`` with position and orientation costs, SNOPT), CasADi + IPOPT on the same NLP
nlpik builds, and nlpik's own back ends through ``nlpik.solvers.solve``.
"""

from __future__ import annotations

import math
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


class Runner:
    """Base: ``name``, whether it takes a model, ``setup`` and ``solve``."""

    name = ""
    single_goal_only = False
    max_dof = 10_000

    def takes(self, model) -> bool:
        """Whether this library can solve the model's problem at all."""
        return (
            not self.single_goal_only or len(model.frames) == 1
        ) and model.figure.dof <= self.max_dof

    def setup(self, model) -> None:
        """Load the model (untimed)."""
        self.model = model

    def load(self, targets) -> None:
        """Take the next target poses (untimed: the caller's representation of a target)."""
        self.targets = targets

    def solve(self, targets, q0, deadline):  # pragma: no cover - abstract
        """(q in nlpik order, iterations)."""
        raise NotImplementedError


# ---- pinocchio --------------------------------------------------------------------------------
class PinocchioClik(Runner):
    """Pinocchio's CLIK example loop, stacked over the goal frames, joints clipped to the limits."""

    name = "pinocchio-clik"
    it_max, dt, damp = 1000, 1e-1, 1e-12

    def setup(self, model):
        """Load the model (untimed)."""
        import pinocchio as pin

        super().setup(model)
        self.pin = pin
        self.m = pin.buildModelFromXML(model.urdf)
        self.d = self.m.createData()
        self.idx = np.array([self.m.joints[self.m.getJointId(n)].idx_q for n in model.joint_names])
        self.fids = [self.m.getFrameId(f) for f in model.frames]
        self.lo, self.hi = self.m.lowerPositionLimit.copy(), self.m.upperPositionLimit.copy()
        self.eps = 0.5 * min(model.tol_pos, model.tol_rot)

    def load(self, targets):
        """Take the next target poses (untimed)."""
        self.oMdes = [self.pin.SE3(T[:3, :3], T[:3, 3]) for T in targets]

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        pin = self.pin
        m, d = self.m, self.d
        oMdes = self.oMdes
        q = np.zeros(m.nq)
        q[self.idx] = q0
        k = len(self.fids)
        err = np.zeros(6 * k)
        J = np.zeros((6 * k, m.nv))
        it = 0
        for it in range(1, self.it_max + 1):  # noqa: B007 - the count is returned
            pin.forwardKinematics(m, d, q)
            pin.updateFramePlacements(m, d)
            for i, (fid, des) in enumerate(zip(self.fids, oMdes, strict=True)):
                iMd = d.oMf[fid].actInv(des)
                err[6 * i : 6 * i + 6] = pin.log(iMd).vector
                Ji = pin.computeFrameJacobian(m, d, q, fid)
                J[6 * i : 6 * i + 6] = -pin.Jlog6(iMd.inverse()) @ Ji
            if np.linalg.norm(err) < self.eps or time.perf_counter() > deadline:
                break
            v = -J.T @ np.linalg.solve(J @ J.T + self.damp * np.eye(6 * k), err)
            q = np.clip(pin.integrate(m, q, v * self.dt), self.lo, self.hi)
        return q[self.idx], it


# ---- pink -------------------------------------------------------------------------------------
class Pink(Runner):
    """pink: one QP per step (FrameTasks, configuration and velocity limits), daqp."""

    name = "pink"
    it_max, dt = 200, 1.0

    def setup(self, model):
        """Load the model (untimed)."""
        import pink
        import pinocchio as pin
        from pink.tasks import FrameTask

        super().setup(model)
        self.pin, self.pink = pin, pink
        self.m = pin.buildModelFromXML(model.urdf)
        self.d = self.m.createData()
        self.idx = np.array([self.m.joints[self.m.getJointId(n)].idx_q for n in model.joint_names])
        self.tasks = [FrameTask(f, position_cost=1.0, orientation_cost=1.0) for f in model.frames]
        self.fids = [self.m.getFrameId(f) for f in model.frames]

    def load(self, targets):
        """Take the next target poses (untimed)."""
        for task, T in zip(self.tasks, targets, strict=True):
            task.set_target(self.pin.SE3(T[:3, :3], T[:3, 3]))

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        pink = self.pink
        q = np.zeros(self.m.nq)
        q[self.idx] = q0
        conf = pink.Configuration(self.m, self.d, q)
        it = 0
        for it in range(1, self.it_max + 1):  # noqa: B007 - the count is returned
            if self.model.met(conf.q[self.idx]) or time.perf_counter() > deadline:
                break
            v = pink.solve_ik(conf, self.tasks, self.dt, solver="daqp", safety_break=False)
            conf.integrate_inplace(v, self.dt)
        return conf.q[self.idx].copy(), it


# ---- mink -------------------------------------------------------------------------------------
class Mink(Runner):
    """mink (MuJoCo model from the same URDF): one QP per step, ConfigurationLimit, daqp."""

    name = "mink"
    it_max, dt = 200, 1.0

    def setup(self, model):
        """Load the model (untimed)."""
        import mink
        import mujoco

        super().setup(model)
        self.mink, self.mj = mink, mujoco
        self.m = mujoco.MjModel.from_xml_string(model.urdf)
        self.adr = np.array(
            [
                self.m.jnt_qposadr[mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, n)]
                for n in model.joint_names
            ]
        )
        self.conf = mink.Configuration(self.m)
        self.tasks = [
            mink.FrameTask(f, "body", position_cost=1.0, orientation_cost=1.0) for f in model.frames
        ]
        self.limits = [mink.ConfigurationLimit(self.m)]

    def load(self, targets):
        """Take the next target poses (untimed)."""
        for task, T in zip(self.tasks, targets, strict=True):
            task.set_target(self.mink.SE3.from_matrix(T))

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        mink = self.mink
        q = np.zeros(self.m.nq)
        q[self.adr] = q0
        self.conf.update(q)
        it = 0
        for it in range(1, self.it_max + 1):  # noqa: B007 - the count is returned
            if self.model.met(self.conf.q[self.adr]) or time.perf_counter() > deadline:
                break
            v = mink.solve_ik(self.conf, self.tasks, self.dt, solver="daqp", limits=self.limits)
            self.conf.integrate_inplace(v, self.dt)
        return self.conf.q[self.adr].copy(), it


# ---- ikpy -------------------------------------------------------------------------------------
class Ikpy(Runner):
    """ikpy on a serial chain to the goal frame, position and full orientation."""

    name = "ikpy"
    single_goal_only = True
    max_dof = (
        10  # chain-100: 10–21 s per solve in three probes (all solved), too slow for 200 targets
    )

    def setup(self, model):
        """Load the model (untimed)."""
        from ikpy.chain import Chain

        super().setup(model)
        with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
            # ikpy warns that the fixed links are active in its default mask
            warnings.simplefilter("ignore")
            path = Path(tmp) / "model.urdf"
            path.write_text(model.urdf)
            chain = Chain.from_urdf_file(str(path), base_elements=["world"], symbolic=False)
        names = [lk.name for lk in chain.links]
        mask = [n in set(model.joint_names) for n in names]
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "model.urdf"
            path.write_text(model.urdf)
            self.chain = Chain.from_urdf_file(
                str(path), base_elements=["world"], active_links_mask=mask, symbolic=False
            )
        self.pos = np.array([names.index(n) for n in model.joint_names])
        self.n_links = len(names)

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        full = np.zeros(self.n_links)
        full[self.pos] = q0
        out = self.chain.inverse_kinematics_frame(
            targets[0], initial_position=full, orientation_mode="all"
        )
        return np.asarray(out)[self.pos], 0


# ---- drake ------------------------------------------------------------------------------------
class Drake(Runner):
    """drake's InverseKinematics with position and orientation costs (as in its examples), SNOPT."""

    name = "drake"

    def setup(self, model):
        """Load the model (untimed)."""
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        super().setup(model)
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModelsFromString(model.urdf, "urdf")
        plant.Finalize()
        self.plant = plant
        self.ctx = plant.CreateDefaultContext()
        self.start = np.array([plant.GetJointByName(n).position_start() for n in model.joint_names])
        self.frames = [plant.GetFrameByName(f) for f in model.frames]

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        from pydrake.math import RotationMatrix
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import SnoptSolver

        ik = InverseKinematics(self.plant, self.ctx, with_joint_limits=True)
        W = self.plant.world_frame()
        for f, T in zip(self.frames, targets, strict=True):
            ik.AddPositionCost(W, T[:3, 3], f, np.zeros(3), np.eye(3))
            ik.AddOrientationCost(W, RotationMatrix(T[:3, :3]), f, RotationMatrix(), 1.0)
        prog = ik.get_mutable_prog()
        guess = np.zeros(self.plant.num_positions())
        guess[self.start] = q0
        prog.SetInitialGuess(ik.q(), guess)
        t = time.perf_counter()
        res = SnoptSolver().Solve(prog, guess, None)
        self.solve_only = time.perf_counter() - t
        return np.asarray(res.GetSolution(ik.q()))[self.start], 0


# ---- CasADi + IPOPT, and nlpik ---------------------------------------------------------------
class CasadiIpopt(Runner):
    """IPOPT through casadi.nlpsol on the NLP nlpik builds, called directly.

    No nlpik in the loop; the options are those nlpik's ipopt back end sets.
    """

    name = "casadi-ipopt"

    def setup(self, model):
        """Load the model (untimed)."""
        import casadi as ca

        super().setup(model)
        pr = model.problem
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": 200,
            "ipopt.tol": 1e-10,
            "ipopt.hessian_approximation": "exact",
        }
        self.solver = ca.nlpsol("peers_direct", "ipopt", pr.nlp(), opts)
        self.pr = pr

    def load(self, targets):
        """Take the next target poses (untimed)."""
        self.p = self.model.pack(targets)

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        pr = self.pr
        sol = self.solver(x0=q0, p=self.p, lbx=pr.lbx, ubx=pr.ubx, lbg=pr.lbg, ubg=pr.ubg)
        return np.asarray(sol["x"]).ravel(), int(self.solver.stats().get("iter_count", 0))


class Nlpik(Runner):
    """nlpik through ``nlpik.solvers.solve`` (the judge on recomputed FK included in the time)."""

    def __init__(self, name: str, solver: str, settings: dict) -> None:
        """Bind the buffers."""
        self.name, self.solver, self.settings = name, solver, settings

    def setup(self, model):
        """Load the model (untimed)."""
        from nlpik.solvers import solve

        super().setup(model)
        self._solve = solve
        st = {"history": False, **self.settings}
        self._solve(model.problem, self.solver, st)  # prepare: build or load the compiled artefacts
        self.last = None

    def load(self, targets):
        """Take the next target poses (untimed)."""
        self.p = self.model.pack(targets)

    def solve(self, targets, q0, deadline):
        """(q in nlpik order, iterations) from ``q0`` by ``deadline``."""
        remaining = max(deadline - time.perf_counter(), 1e-4)
        st = {"history": False, **self.settings}
        if self.solver != "ipopt":
            st["time_limit"] = remaining
        res = self._solve(self.model.problem, self.solver, st, q0=q0, p=self.p)
        self.last = res
        return res.q, res.iterations


def runners() -> list[Runner]:
    """Every runner, nlpik's first."""
    return [
        Nlpik("nlpik-auto", "auto", {}),
        Nlpik("nlpik-fastpath-1start", "fastpath", {"restarts": False, "attempt_iter": 100}),
        Nlpik("nlpik-ipopt", "ipopt", {"max_iter": 200}),
        CasadiIpopt(),
        PinocchioClik(),
        Pink(),
        Mink(),
        Ikpy(),
        Drake(),
    ]


def angle(R: np.ndarray) -> float:
    """Rotation angle of R [rad], accurate near 0 (atan2 of the skew part and the trace)."""
    s = 0.5 * math.sqrt(
        (R[2, 1] - R[1, 2]) ** 2 + (R[0, 2] - R[2, 0]) ** 2 + (R[1, 0] - R[0, 1]) ** 2
    )
    return math.atan2(s, (np.trace(R) - 1.0) / 2.0)
