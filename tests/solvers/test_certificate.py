"""The fast path's certificate gives the judge's verdict wherever it gives one.

Each goal kind's verdict (``Goal.certificate``) is evaluated on the rows its own residual gives at
a site frame built here — a goal frame turned by a known angle about a known axis
(``scipy.spatial.transform``), or a point moved a known distance — so the expected verdict comes
from the construction, not from the code under test; the judge's own measures (``Goal.errors``,
what ``Problem.assess`` compares with the tolerances) are checked against it too.

- every measure alone, 1 % inside and 1 % outside its tolerance, about axes with n_z = 0 and
  n_z = 1 and with unequal orientation scales (a bound too loose, too strict, or with the two
  scales swapped fails one side);
- a property test: random axes, angles, tolerances, unequal and zero scales, zero weights —
  certificate and judge agree on every sample, and the certificate leaves a sample undecided
  only where its rows cannot tell (a zero weight or scale) or round-off could tip it.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nlpik.goals import (
    AimGoal,
    BoxRegionGoal,
    GoalContext,
    HalfSpaceGoal,
    LineGoal,
    OrientationGoal,
    PlaneGoal,
    PoseGoal,
    PositionGoal,
)
from nlpik.goals.verdict import BAND, MET, UNDECIDED, UNMET
from nlpik.measures import DEFAULT_TOLERANCES, ERROR_UNITS

MEASURES = tuple(ERROR_UNITS)
TOL = {m: DEFAULT_TOLERANCES[m] for m in MEASURES}
Z = np.array([0.0, 0.0, 1.0])
AXES = {
    "n_z=0 (x)": np.array([1.0, 0, 0]),
    "n_z=0 (xy)": np.array([1.0, 1, 0]) / 2**0.5,
    "n_z=1": Z,
}


class Verdict:
    """A goal's certificate as a numeric function of the site frame, its values, weight and
    tolerances (built once per goal structure)."""

    def __init__(self, goal) -> None:
        R, p = ca.SX.sym("R", 3, 3), ca.SX.sym("p", 3)
        v, w = ca.SX.sym("v", goal.n_values), ca.SX.sym("w")
        tol = ca.SX.sym("tol", len(MEASURES))
        ctx = GoalContext(lambda site: (R, p), ca.SX.sym("q", 1))
        r = ca.sqrt(w) * goal.residual(ctx, v)
        cert = goal.certificate(r, v, w, {m: tol[i] for i, m in enumerate(MEASURES)})
        self.fn = ca.Function("verdict", [R, p, v, w, tol], [cert])

    def __call__(self, goal, R, p, tol=TOL) -> int:
        out = self.fn(R, p, goal.values(), goal.weight, [tol[m] for m in MEASURES])
        return int(out)


def judge(goal, R, p, tol=TOL) -> bool:
    """The judge's test: every error measure of the goal within its tolerance."""
    return all(e <= tol[m] for m, e in goal.errors(R, p, np.zeros(1)).items())


def turned(R_goal: np.ndarray, axis, angle: float) -> np.ndarray:
    """The goal frame turned by ``angle`` about the unit ``axis`` of the goal frame."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    return R_goal @ Rotation.from_rotvec(angle * n).as_matrix()


def _frame(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return Rotation.random(random_state=seed).as_matrix(), rng.uniform(-1, 1, 3)


@pytest.mark.parametrize("axis", list(AXES.values()), ids=list(AXES))
@pytest.mark.parametrize("scale", [(1.0, 1.0), (2.0, 0.5), (0.3, 1.7)])
@pytest.mark.parametrize("kind", ["orientation", "pose"])
def test_orientation_alone_inside_and_outside_its_tolerance(kind, scale, axis):
    """0.99·τ/√2 (what the old chord bound allowed about z) and 0.99·τ are met, 1.01·τ is not, about
    every axis and with unequal scales."""
    Rg, pg = _frame(3)
    tau = TOL["orientation"]
    if kind == "pose":
        goal = PoseGoal("s", tuple(pg), tuple(Rg[:, 0]), tuple(Rg[:, 1]), 1.0, scale)
    else:
        goal = OrientationGoal("s", tuple(Rg[:, 0]), tuple(Rg[:, 1]), 1.0, scale)
    cert = Verdict(goal)
    for factor, expected in ((0.99 / 2**0.5, MET), (0.99, MET), (1.01, UNMET)):
        R = turned(Rg, axis, factor * tau)
        assert judge(goal, R, pg) == (expected == MET)
        assert cert(goal, R, pg) == expected, (factor, axis, scale)


@pytest.mark.parametrize("scale", [(1.0, 1.0), (2.0, 0.5)])
def test_pose_position_alone_inside_and_outside_its_tolerance(scale):
    Rg, pg = _frame(4)
    goal = PoseGoal("s", tuple(pg), tuple(Rg[:, 0]), tuple(Rg[:, 1]), 1.0, scale)
    cert = Verdict(goal)
    tau = TOL["position"]
    for d in np.eye(3):
        for factor, expected in ((0.99, MET), (1.01, UNMET)):
            p = pg + factor * tau * d
            assert judge(goal, Rg, p) == (expected == MET)
            assert cert(goal, Rg, p) == expected


def _distance_goals(p0: np.ndarray, u: np.ndarray):
    """(goal, the point at distance 1 outside it along the offset direction) for every kind whose
    measure is a distance; u is a unit direction."""
    e = np.cross(u, [0.3, 0.5, 0.7])
    e /= np.linalg.norm(e)  # perpendicular to u
    return [
        (PositionGoal("s", tuple(p0)), u),
        (LineGoal("s", tuple(p0), tuple(u)), e),
        (PlaneGoal("s", tuple(p0), tuple(u)), u),
        (HalfSpaceGoal("s", tuple(p0), tuple(u)), u),
        (BoxRegionGoal("s", tuple(p0 - 0.1), tuple(p0 + 0.1)), np.array([1.0, 0, 0])),
    ]


def test_distance_measures_alone_inside_and_outside_their_tolerance():
    p0 = np.array([0.2, -0.4, 0.9])
    u = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])
    for goal, out in _distance_goals(p0, u):
        cert = Verdict(goal)
        m = "position" if goal.kind == "position" else "distance"
        base = p0 + (0.1 * out if goal.kind == "box" else 0.0)  # on the box's face
        for factor, expected in ((0.99, MET), (1.01, UNMET)):
            p = base + factor * TOL[m] * out
            assert judge(goal, np.eye(3), p) == (expected == MET), goal.kind
            assert cert(goal, np.eye(3), p) == expected, goal.kind


@pytest.mark.parametrize("axis", [(1.0, 0, 0), (0, 0, 1.0)])
def test_aim_alone_inside_and_outside_its_tolerance(axis):
    R, p = _frame(5)
    a = R @ np.asarray(axis)
    perp = np.cross(a, [0.1, 0.7, -0.2])
    perp /= np.linalg.norm(perp)
    tau = TOL["aim"]
    for factor, expected in ((0.99, MET), (1.01, UNMET)):
        th = factor * tau
        target = p + 0.8 * (math.cos(th) * a + math.sin(th) * perp)
        goal = AimGoal("s", tuple(target), 1.0, axis)
        assert judge(goal, R, p) == (expected == MET)
        assert Verdict(goal)(goal, R, p) == expected


def _near_bound(error: float, tau: float, squared_as: str) -> bool:
    """Whether ``error`` is within the certificate's round-off band of ``tau`` (the band is on
    the squared chord for angles, the squared distance for distances)."""
    if squared_as == "chord":
        a, b = math.sin(min(error, math.pi) / 2) ** 2, math.sin(min(tau, math.pi) / 2) ** 2
    else:
        a, b = error**2, tau**2
    return abs(a - b) <= 2 * BAND * b


def test_certificate_and_judge_agree_on_random_poses():
    """Random axes, angles in [0, π], tolerances from 1e-6 to beyond π, unequal and zero scales,
    zero weights: wherever the certificate decides it agrees with the judge, and it leaves a sample
    undecided only where a weight or scale is 0 or an error is within round-off of its bound."""
    rng = np.random.default_rng(7)
    Rg, pg = _frame(8)
    template = PoseGoal("s", tuple(pg), tuple(Rg[:, 0]), tuple(Rg[:, 1]))
    cert = Verdict(template)
    counts = {MET: 0, UNMET: 0, UNDECIDED: 0}
    for _ in range(3000):
        tol = {
            "position": 10 ** rng.uniform(-6, 0),
            "orientation": float(rng.choice([10 ** rng.uniform(-6, 0.6), 4.0])),
            "aim": 1.0,
            "distance": 1.0,
            **{m: 1.0 for m in ("com", "support", "penetration")},
        }
        scale = tuple(rng.choice([0.0, 1.0, rng.uniform(0.01, 3.0)], size=2, p=[0.1, 0.3, 0.6]))
        weight = float(rng.choice([0.0, 1.0, rng.uniform(0.01, 10.0)], p=[0.1, 0.3, 0.6]))
        R0 = Rotation.random(random_state=rng).as_matrix()
        goal = PoseGoal("s", tuple(pg), tuple(R0[:, 0]), tuple(R0[:, 1]), weight, scale)
        axis = rng.normal(size=3)
        if rng.uniform() < 0.3:  # about the goal's own z axis, or in its xy plane
            axis = Z if rng.uniform() < 0.5 else np.array([*rng.normal(size=2), 0.0])
        angle = rng.uniform(0, min(2 * tol["orientation"], math.pi))
        if rng.uniform() < 0.2:
            angle = rng.uniform(0, math.pi)
        R = turned(R0, axis, angle)
        d = rng.normal(size=3)
        p = pg + rng.uniform(0, 2 * tol["position"]) * d / np.linalg.norm(d)
        v = cert(goal, R, p, tol)
        counts[v] += 1
        errors = goal.errors(R, p, np.zeros(1))
        accepted = judge(goal, R, p, tol)
        assert abs(errors["orientation"] - angle) < 1e-9  # the judge measures what was built
        if v != UNDECIDED:
            assert (v == MET) == accepted, (v, errors, tol, scale, weight)
        else:
            blind = weight == 0 or min(scale) == 0
            near = _near_bound(errors["position"], tol["position"], "distance") or _near_bound(
                errors["orientation"], tol["orientation"], "chord"
            )
            assert blind or near, (errors, tol, scale, weight)
    assert min(counts.values()) > 100  # met, unmet and undecided samples all occur
