"""Built-in highly articulated figures: a serial chain (snake), a Jack-like human, an octopus.

Conventions: z up, x forward, y to the figure's left; metres and radians.  Limits are plausible
human ranges (degrees converted to radians), not clinical data.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable

from nlpik.errors import FigureError, choices, did_you_mean
from nlpik.figure.anthropometry import DEFAULT_TOTAL_MASS, humanoid_capsules, humanoid_masses
from nlpik.figure.figure import Figure
from nlpik.figure.joint import Joint, Site, ball, fixed, prismatic, revolute
from nlpik.figure.mass import LinkMass
from nlpik.figure.shapes import Capsule, sphere


def _d(deg: float) -> float:
    return math.radians(deg)


def chain(n: int = 7, length: float = 1.0, limit: float = 2.6, axes: str = "zy") -> Figure:
    """A serial chain of ``n`` revolute joints (a snake), links of ``length / n`` along x.

    Axes cycle through ``axes`` ("zy": yaw, pitch, yaw, ...), so the chain moves in 3D.  Sites:
    ``base`` (world origin), ``mid`` (after joint n//2) and ``tip`` (end of the last link).
    """
    if not isinstance(n, int) or n < 1:
        raise FigureError(f"chain(n): n must be a positive integer; got {n!r}")
    if length <= 0:
        raise FigureError(f"chain(length): must be > 0; got {length}")
    step = length / n
    joints = []
    parent = None
    for i in range(n):
        name = f"j{i}"
        joints.append(
            revolute(
                name,
                parent,
                axes[i % len(axes)],
                xyz=(0.0 if i == 0 else step, 0, 0),
                lower=-limit,
                upper=limit,
            )
        )
        parent = name
    sites = [
        Site("base", None),
        Site("mid", f"j{n // 2}", (step, 0, 0)),
        Site("tip", parent, (step, 0, 0)),
    ]
    names = [j.name for j in joints]
    return Figure(
        f"chain-{n}",
        tuple(joints),
        tuple(sites),
        meta={"builtin": "chain", "n": n},
        masses=rod_masses(names, step),
        shapes=rod_capsules(names, step),
    )


def rod_masses(links: list[str], step: float, density: float = 1.0) -> tuple[LinkMass, ...]:
    """A uniform rod per link along its x axis: ``density`` [kg/m] × ``step``, CM at mid-link."""
    return tuple(LinkMass(f"{j}_rod", j, density * step, (step / 2, 0, 0)) for j in links)


def rod_capsules(links: list[str], step: float) -> tuple[Capsule, ...]:
    """A capsule per link along its x axis, radius a quarter of the link (at most 5 cm): links two
    apart are half a link apart at rest."""
    r = min(0.25 * step, 0.05)
    return tuple(Capsule(f"{j}_rod", j, (0, 0, 0), (step, 0, 0), r) for j in links)


def _mirror(lo: float, hi: float, s: float) -> tuple[float, float]:
    """Limits of a left-side axis about x or z, mirrored for the right side (s = -1)."""
    return (lo, hi) if s > 0 else (-hi, -lo)


def _side(s: float, side: str, hands: bool) -> tuple[list[Joint], list[Site]]:
    """One arm and one leg; s = +1 for the left (y > 0), -1 for the right."""
    J, S = [], []
    # Arm: clavicle (2), shoulder ball (3), elbow (1), forearm twist (1), wrist (2).
    # About +x a positive angle swings a hanging left limb outward (abduction); mirrored on the
    # right.
    cz, cx = _mirror(_d(-15), _d(15), s), _mirror(_d(-10), _d(30), s)
    J.append(
        revolute(
            f"{side}_clavicle",
            "upper_thoracic",
            "zx",
            xyz=(0, s * 0.03, 0.20),
            lower=(cz[0], cx[0]),
            upper=(cz[1], cx[1]),
        )
    )
    ax, az = _mirror(_d(-30), _d(180), s), _mirror(_d(-90), _d(90), s)
    J.append(
        revolute(
            f"{side}_shoulder",
            f"{side}_clavicle",
            "yxz",
            xyz=(0, s * 0.17, 0.0),
            lower=(_d(-180), ax[0], az[0]),
            upper=(_d(60), ax[1], az[1]),
        )
    )
    J.append(
        revolute(
            f"{side}_elbow", f"{side}_shoulder", "y", xyz=(0, 0, -0.30), lower=_d(-150), upper=0.0
        )
    )
    J.append(
        revolute(
            f"{side}_forearm", f"{side}_elbow", "z", xyz=(0, 0, -0.12), lower=_d(-90), upper=_d(90)
        )
    )
    wx = _mirror(_d(-30), _d(30), s)
    J.append(
        revolute(
            f"{side}_wrist",
            f"{side}_forearm",
            "yx",
            xyz=(0, 0, -0.13),
            lower=(_d(-80), wx[0]),
            upper=(_d(70), wx[1]),
        )
    )
    S.append(Site(f"{side}_hand", f"{side}_wrist", (0, 0, -0.08)))
    if hands:
        J2, S2 = _hand(s, side)
        J += J2
        S += S2
    # Leg: hip ball (3), knee (1), ankle (2), toe (1).
    hx, hz = _mirror(_d(-20), _d(45), s), _mirror(_d(-45), _d(45), s)
    J.append(
        revolute(
            f"{side}_hip",
            "pelvis_link",
            "yxz",
            xyz=(0, s * 0.09, -0.08),
            lower=(_d(-120), hx[0], hz[0]),
            upper=(_d(30), hx[1], hz[1]),
        )
    )
    J.append(
        revolute(f"{side}_knee", f"{side}_hip", "y", xyz=(0, 0, -0.43), lower=0.0, upper=_d(150))
    )
    ax2 = _mirror(_d(-20), _d(20), s)
    J.append(
        revolute(
            f"{side}_ankle",
            f"{side}_knee",
            "yx",
            xyz=(0, 0, -0.42),
            lower=(_d(-45), ax2[0]),
            upper=(_d(30), ax2[1]),
        )
    )
    J.append(
        revolute(
            f"{side}_toe", f"{side}_ankle", "y", xyz=(0.14, 0, -0.07), lower=_d(-40), upper=_d(70)
        )
    )
    S.append(Site(f"{side}_foot", f"{side}_ankle", (0.05, 0, -0.07)))
    S.append(Site(f"{side}_toe_tip", f"{side}_toe", (0.05, 0, 0)))
    # the back of the sole: with the toe tips, the corners of a support polygon
    S.append(Site(f"{side}_heel", f"{side}_ankle", (-0.05, 0, -0.07)))
    return J, S


_FINGERS = (
    ("index", 0.025, 0.045, 0.025, 0.02),
    ("middle", 0.008, 0.05, 0.03, 0.02),
    ("ring", -0.008, 0.045, 0.028, 0.02),
    ("pinky", -0.024, 0.035, 0.02, 0.018),
)


def _hand(s: float, side: str) -> tuple[list[Joint], list[Site]]:
    """Five fingers: thumb CMC (2), MCP, IP (4 DoF); the others MCP (2), PIP, DIP (4 DoF each)."""
    J, S = [], []
    w = f"{side}_wrist"
    tx = _mirror(_d(-20), _d(50), s)
    J.append(
        revolute(
            f"{side}_thumb_cmc",
            w,
            "xy",
            xyz=(0.02, s * 0.02, -0.03),
            lower=(tx[0], _d(-40)),
            upper=(tx[1], _d(20)),
        )
    )
    J.append(
        revolute(
            f"{side}_thumb_mcp",
            f"{side}_thumb_cmc",
            "y",
            xyz=(0.0, 0, -0.04),
            lower=_d(-60),
            upper=_d(10),
        )
    )
    J.append(
        revolute(
            f"{side}_thumb_ip",
            f"{side}_thumb_mcp",
            "y",
            xyz=(0, 0, -0.03),
            lower=_d(-80),
            upper=_d(10),
        )
    )
    S.append(Site(f"{side}_thumb_tip", f"{side}_thumb_ip", (0, 0, -0.025)))
    for finger, dy, l1, l2, l3 in _FINGERS:
        base = f"{side}_{finger}"
        J.append(
            revolute(
                f"{base}_mcp",
                w,
                "yx",
                xyz=(0, s * dy, -0.09),
                lower=(_d(-90), _d(-15)),
                upper=(_d(20), _d(15)),
            )
        )
        J.append(
            revolute(f"{base}_pip", f"{base}_mcp", "y", xyz=(0, 0, -l1), lower=_d(-110), upper=0.0)
        )
        J.append(
            revolute(f"{base}_dip", f"{base}_pip", "y", xyz=(0, 0, -l2), lower=_d(-80), upper=0.0)
        )
        S.append(Site(f"{base}_tip", f"{base}_dip", (0, 0, -l3)))
    return J, S


def humanoid(
    hands: bool = False,
    root: str = "fixed",
    floating_base: bool = False,
    total_mass: float = DEFAULT_TOTAL_MASS,
) -> Figure:
    """A Jack-like human: segmented spine, neck, head with eyes, arms, legs; 50 DoF (90 with hands).

    Spine: four vertebra groups (lower/upper lumbar, lower/upper thoracic) of 3 DoF each;
    neck (3) and head (3) with ``eyes`` (x axis = gaze direction) and ``head_top`` sites;
    per side: clavicle (2), shoulder ball (3), elbow, forearm twist, wrist (2), hip ball (3),
    knee, ankle (2), toe, with ``<side>_heel`` and ``<side>_toe_tip`` sites at the sole's back and
    front (the corners of a support polygon).  ``hands=True`` adds five 4-DoF fingers per hand
    (fingertip sites).
    ``root="floating"`` (or ``floating_base=True``) prepends a 6-DoF free base at the pelvis:
    ``root_xyz``, 3 translations (±2 m about the rest position), and ``root_rot``, a ball joint
    whose rotation vector turns the whole body about the pelvis without gimbal lock.  The
    standing rest pose has the pelvis 1.0 m above the world origin.  Its segment masses are de
    Leva's (1996) fractions of ``total_mass`` [kg] (default 73 kg), and its segments carry
    capsules for collision avoidance (:mod:`nlpik.figure.anthropometry`).
    """
    if floating_base:
        root = "floating"
    if root not in ("fixed", "floating"):
        raise FigureError(f"humanoid(root): valid values are 'fixed' and 'floating'; got {root!r}")
    if not (isinstance(total_mass, (int, float)) and 0 < total_mass < math.inf):
        raise FigureError(f"humanoid(total_mass): must be a number > 0 [kg]; got {total_mass!r}")
    J: list[Joint] = []
    if root == "floating":
        J.append(prismatic("root_xyz", None, "xyz", xyz=(0, 0, 1.0), lower=-2.0, upper=2.0))
        J.append(ball("root_rot", "root_xyz"))
        J.append(fixed("pelvis_link", "root_rot"))
    else:
        J.append(fixed("pelvis_link", None, xyz=(0, 0, 1.0)))
    spine = [
        ("lower_lumbar", 0.05),
        ("upper_lumbar", 0.10),
        ("lower_thoracic", 0.10),
        ("upper_thoracic", 0.10),
    ]
    parent = "pelvis_link"
    for name, dz in spine:
        # flexion (y), lateral bend (x), axial twist (z); a few degrees per group, as in Jack.
        J.append(
            revolute(
                name,
                parent,
                "yxz",
                xyz=(0, 0, dz),
                lower=(_d(-15), _d(-10), _d(-12)),
                upper=(_d(25), _d(10), _d(12)),
            )
        )
        parent = name
    J.append(
        revolute(
            "neck",
            "upper_thoracic",
            "yxz",
            xyz=(0, 0, 0.24),
            lower=(_d(-40), _d(-35), _d(-60)),
            upper=(_d(45), _d(35), _d(60)),
        )
    )
    J.append(
        revolute(
            "head",
            "neck",
            "yxz",
            xyz=(0, 0, 0.10),
            lower=(_d(-25), _d(-15), _d(-20)),
            upper=(_d(25), _d(15), _d(20)),
        )
    )
    S = [
        Site("pelvis", "pelvis_link"),
        Site("chest", "upper_thoracic", (0.08, 0, 0.12)),
        Site("head_top", "head", (0, 0, 0.20)),
        Site("eyes", "head", (0.09, 0, 0.10)),
    ]
    for sign, side in ((1.0, "left"), (-1.0, "right")):
        j, s = _side(sign, side, hands)
        J += j
        S += s
    name = ("humanoid-hands" if hands else "humanoid") + ("-floating" if root == "floating" else "")
    meta = {"builtin": "humanoid", "hands": hands, "root": root, "total_mass": float(total_mass)}
    if root == "floating":
        meta["floating_base"] = True
    sides = ("left", "right")
    return Figure(
        name,
        tuple(J),
        tuple(S),
        meta=meta,
        masses=humanoid_masses(sides, float(total_mass)),
        shapes=humanoid_capsules(sides),
    )


def octopus(arms: int = 8, links: int = 12, arm_length: float = 0.9) -> Figure:
    """A branching figure: ``arms`` arms of ``links`` 1-DoF links (alternating axes) round a body.

    Sites: ``body`` and ``arm{i}_tip`` (plus ``arm{i}_mid``).  DoF = arms × links.
    """
    if arms < 1 or links < 1:
        raise FigureError(f"octopus: arms and links must be >= 1; got arms={arms}, links={links}")
    J: list[Joint] = [fixed("body_link", None, xyz=(0, 0, 0.5))]
    S = [Site("body", "body_link")]
    step = arm_length / links
    for a in range(arms):
        ang = 2 * math.pi * a / arms
        yaw = (math.cos(ang / 2), 0.0, 0.0, math.sin(ang / 2))
        parent = "body_link"
        for k in range(links):
            name = f"arm{a}_{k}"
            xyz = (0.15 * math.cos(ang), 0.15 * math.sin(ang), 0.0) if k == 0 else (step, 0, 0)
            J.append(
                revolute(
                    name,
                    parent,
                    "zy"[k % 2],
                    xyz=xyz,
                    quat=yaw if k == 0 else (1, 0, 0, 0),
                    lower=_d(-60),
                    upper=_d(60),
                )
            )
            parent = name
            if k == links // 2:
                S.append(Site(f"arm{a}_mid", name, (step, 0, 0)))
        S.append(Site(f"arm{a}_tip", parent, (step, 0, 0)))
    arm_links = [j.name for j in J[1:]]
    return Figure(
        f"octopus-{arms}x{links}",
        tuple(J),
        tuple(S),
        meta={"builtin": "octopus", "arms": arms, "links": links},
        masses=(LinkMass("body", "body_link", 1.0), *rod_masses(arm_links, step)),
        shapes=(sphere("body", "body_link", (0, 0, 0), 0.12), *rod_capsules(arm_links, step)),
    )


def panda(all_links: bool = False) -> Figure:
    """The 7-DoF Franka Emika Panda arm, from the shipped URDF (published DH parameters); its
    sites are the URDF's default ones (``all_links=True``: every link)."""
    from nlpik.figure.io import sample_path
    from nlpik.figure.urdf import load_urdf

    return load_urdf(sample_path("panda.urdf"), all_links=all_links)


BUILTIN_FIGURES: dict[str, Callable[..., Figure]] = {
    "chain": chain,
    "humanoid": humanoid,
    "humanoid-hands": lambda **kw: humanoid(hands=True, **kw),
    "octopus": octopus,
    "panda": panda,
}

_NAME = re.compile(r"^(?P<base>[a-z-]+?)(?:-(?P<n>\d+)(?:x(?P<m>\d+))?)?$")


def builtin_figure(spec: str, **params) -> Figure:
    """A built-in figure by name: ``chain-30``, ``humanoid``, ``humanoid-hands``, ``octopus-8x12``,
    ``panda``.

    Keyword ``params`` go to the builder (``builtin_figure("chain", n=30, length=2.0)``);
    ``floating_base=True`` puts any of them on a free root (the humanoid's own, at the pelvis;
    the others through :func:`~nlpik.figure.floating.with_floating_base`, at the world origin).
    """
    m = _NAME.match(spec.strip().lower())
    base = m.group("base") if m else spec
    if base not in BUILTIN_FIGURES:
        raise FigureError(
            f"unknown built-in figure {spec!r}{did_you_mean(base, BUILTIN_FIGURES)}; valid: "
            f"{choices(BUILTIN_FIGURES)} (chain-N for N joints, octopus-AxL for A arms of L "
            "links), or a .urdf/.xml (MJCF)/.bvh/.toml file"
        )
    if m and m.group("n"):
        if base == "chain":
            params.setdefault("n", int(m.group("n")))
        elif base == "octopus":
            params.setdefault("arms", int(m.group("n")))
            if m.group("m"):
                params.setdefault("links", int(m.group("m")))
        else:
            raise FigureError(f"figure {base!r} takes no size suffix; got {spec!r}")
    floating = params.pop("floating_base", False)
    mimic = params.pop("mimic", True)  # no built-in figure has mimic joints: either value does
    for key, value in (("floating_base", floating), ("mimic", mimic)):
        if not isinstance(value, bool):
            raise FigureError(f"{key} must be true or false; got {value!r}")
    if "all_links" in params and base != "panda":
        raise FigureError(
            f"built-in figure {base!r} takes no all_links (--all-links): that is an option of "
            "URDF figures (files and the built-in 'panda')"
        )
    if floating and base in ("humanoid", "humanoid-hands"):
        params["floating_base"] = True
    try:
        figure = BUILTIN_FIGURES[base](**params)
    except TypeError as exc:
        raise FigureError(f"bad parameters for built-in figure {base!r}: {exc}") from None
    if floating and not figure.meta.get("floating_base"):
        from nlpik.figure.floating import with_floating_base

        figure = with_floating_base(figure)
    return figure
