"""An nlpik figure as a URDF the peer libraries load (pinocchio, pink, ikpy, MuJoCo, drake).

Every nlpik joint of k axes becomes k single-axis URDF joints ``NAME__0 .. NAME__{k-1}`` (one
axis each, the first carrying the joint's origin, the others at the identity, so the product is
nlpik's R_origin · Rot(a₀, θ₀) · Rot(a₁, θ₁) ...); a one-axis joint keeps its name.  Every site
becomes a link of its own name on a fixed joint, so each library can address it as a frame or
body.  Links get a small inertia (MuJoCo refuses massless moving bodies) and a ``<mujoco>``
block keeps fixed-joint bodies (the sites) instead of fusing them into their parents.
:func:`export` also returns the URDF joint name of every nlpik coordinate, so a joint vector can
be mapped between nlpik's order and each library's.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from nlpik.figure.figure import Figure
from nlpik.spatial.quaternion import quat_to_matrix

ROOT = "world"
INERTIAL = (
    '<inertial><mass value="0.1"/><origin xyz="0 0 0"/>'
    '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) < 1e-10:
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _origin(xyz, quat) -> str:
    r = rpy(quat_to_matrix(np.asarray(quat, dtype=float)))
    return '<origin xyz="{} {} {}" rpy="{} {} {}"/>'.format(*(repr(float(v)) for v in (*xyz, *r)))


def _joint(name, kind, parent, child, origin, axis=None, lo=None, hi=None) -> str:
    out = [
        f'<joint name={quoteattr(name)} type="{kind}">',
        f"<parent link={quoteattr(parent)}/>",
        f"<child link={quoteattr(child)}/>",
        origin,
    ]
    if axis is not None:
        out.append('<axis xyz="{} {} {}"/>'.format(*(repr(float(a)) for a in axis)))
        out.append(f'<limit lower="{lo!r}" upper="{hi!r}" effort="100" velocity="10"/>')
    out.append("</joint>")
    return "".join(out)


def export(figure: Figure) -> tuple[str, list[str]]:
    """(URDF text, URDF joint name of each nlpik coordinate in nlpik's order)."""
    links, joints, names = [ROOT], [], []
    link_of = {}  # nlpik joint -> URDF link it moves
    identity = (1.0, 0.0, 0.0, 0.0)
    for j in figure.joints:
        parent = ROOT if j.parent is None else link_of[j.parent]
        origin = _origin(j.origin_xyz, j.origin_quat)
        if j.type == "fixed":
            links.append(j.name)
            joints.append(_joint(j.name, "fixed", parent, j.name, origin))
            link_of[j.name] = j.name
            continue
        k = len(j.axes)
        for i, axis in enumerate(j.axes):
            jname = j.name if k == 1 else f"{j.name}__{i}"
            child = j.name if i == k - 1 else f"{j.name}__link{i}"
            lo, hi = float(j.lower[i]), float(j.upper[i])
            if not (math.isfinite(lo) and math.isfinite(hi)):
                lo, hi = -math.pi, math.pi  # URDF continuous joints are (cos, sin) in pinocchio
            links.append(child)
            joints.append(
                _joint(
                    jname,
                    j.type,
                    parent,
                    child,
                    origin if i == 0 else _origin((0, 0, 0), identity),
                    axis,
                    lo,
                    hi,
                )
            )
            names.append(jname)
            parent = child
        link_of[j.name] = j.name
    for s in figure.sites:
        if s.name in link_of:  # a site named like a joint's link (URDF imports): the link itself
            continue
        parent = ROOT if s.parent is None else link_of[s.parent]
        links.append(s.name)
        joints.append(_joint(f"{s.name}__site", "fixed", parent, s.name, _origin(s.xyz, s.quat)))
    body = [
        f"<robot name={quoteattr(figure.name)}>",
        '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true"/>'
        "</mujoco>",
    ]
    body += [
        f"<link name={quoteattr(name)}>{INERTIAL if name != ROOT else ''}</link>" for name in links
    ]
    body += joints
    body.append("</robot>")
    return "\n".join(body) + "\n", names
