"""The built-in humanoid's body: segment masses from de Leva's table, and capsules on its segments.

Masses and centres of mass are de Leva's adjustment of Zatsiorsky–Seluyanov's segment parameters
for young adult males:

    P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
    Journal of Biomechanics 29(9):1223–1230, 1996, Table 4 (males).

Each segment has a mass as a fraction of the total body mass and its centre of mass at a fraction
of the way along the segment from its proximal end (de Leva's "longitudinal CM position", the
head's measured from the vertex, the trunk's from the cervicale).  The fractions sum to 100 %.
They are placed on the humanoid's own segments (:func:`~nlpik.figure.builtin.humanoid`): the end
points of each segment are the figure's joint centres (the head from the vertex, the ``head_top``
site, to the neck joint; the trunk from the neck joint to the midpoint of the hip joints, split
into de Leva's upper, middle and lower trunk in his proportions 242.1 : 215.5 : 145.7 mm; the foot
from the heel to the toe tip).  The default total mass, 73.0 kg, is the mean of de Leva's male
sample.  The fingers of ``humanoid-hands`` are part of de Leva's hand, carried by the wrist.

The capsules (:class:`~nlpik.figure.shapes.Capsule`) are sized to the segments; their radii are
round figures for an adult of this size, chosen so that no two capsules other than a parent's and
its child's touch in the rest pose (arms hanging, legs straight: the closest pair, a hand and the
pelvis, are about 1 cm apart).
"""

from __future__ import annotations

from nlpik.figure.mass import LinkMass
from nlpik.figure.shapes import Capsule, sphere

#: de Leva (1996), Table 4, males: segment → (mass % of body mass, CM % along the segment).
DE_LEVA_MALE: dict[str, tuple[float, float]] = {
    "head": (6.94, 59.76),  # vertex → cervicale
    "upper_trunk": (15.96, 29.99),  # cervicale → xiphoid
    "middle_trunk": (16.33, 45.02),  # xiphoid → omphalion
    "lower_trunk": (11.17, 61.15),  # omphalion → mid-hip
    "upper_arm": (2.71, 57.72),  # shoulder → elbow joint centre
    "forearm": (1.62, 45.74),  # elbow → wrist joint centre
    "hand": (0.61, 79.00),  # wrist → third metacarpale
    "thigh": (14.16, 40.95),  # hip → knee joint centre
    "shank": (4.33, 44.59),  # knee → lateral malleolus
    "foot": (1.37, 44.15),  # heel → toe tip
}
#: de Leva's male trunk sub-segment lengths [mm]: upper, middle, lower (sum 603.3).
TRUNK_PROPORTIONS = (242.1, 215.5, 145.7)
#: The mean body mass [kg] of de Leva's male sample, the default total mass.
DEFAULT_TOTAL_MASS = 73.0

# Segment end points in the humanoid's rest pose (z up, metres): its joint centres.
_Z = {"pelvis": 1.0, "upper_lumbar": 1.15, "upper_thoracic": 1.35, "neck": 1.59, "head": 1.69}
_HEAD_TOP, _MID_HIP = 1.89, 0.92
_HEEL, _TOE_TIP = (-0.05, 0.0), (0.19, 0.0)  # (x, z) in the world; the ankle is at (0, 0.07)


def _along(fraction: float, start: float, end: float) -> float:
    return start + fraction / 100.0 * (end - start)


def humanoid_masses(sides: tuple[str, ...], total_mass: float) -> tuple[LinkMass, ...]:
    """The humanoid's segment masses [kg] for ``total_mass``, each on the link that carries it."""
    frac = {k: v[0] / 100.0 * total_mass for k, v in DE_LEVA_MALE.items()}
    pct = {k: v[1] for k, v in DE_LEVA_MALE.items()}
    up, mid, low = TRUNK_PROPORTIONS
    L = _Z["neck"] - _MID_HIP
    xyph = _Z["neck"] - L * up / (up + mid + low)
    omph = xyph - L * mid / (up + mid + low)
    out = [
        LinkMass(
            "head",
            "head",
            frac["head"],
            (0, 0, _along(pct["head"], _HEAD_TOP, _Z["neck"]) - _Z["head"]),
        ),
        LinkMass(
            "upper_trunk",
            "upper_thoracic",
            frac["upper_trunk"],
            (0, 0, _along(pct["upper_trunk"], _Z["neck"], xyph) - _Z["upper_thoracic"]),
        ),
        LinkMass(
            "middle_trunk",
            "upper_lumbar",
            frac["middle_trunk"],
            (0, 0, _along(pct["middle_trunk"], xyph, omph) - _Z["upper_lumbar"]),
        ),
        LinkMass(
            "lower_trunk",
            "pelvis_link",
            frac["lower_trunk"],
            (0, 0, _along(pct["lower_trunk"], omph, _MID_HIP) - _Z["pelvis"]),
        ),
    ]
    foot_x = _along(pct["foot"], _HEEL[0], _TOE_TIP[0])
    for side in sides:
        out += [
            LinkMass(
                f"{side}_upper_arm",
                f"{side}_shoulder",
                frac["upper_arm"],
                (0, 0, -_along(pct["upper_arm"], 0, 0.30)),
            ),
            LinkMass(
                f"{side}_forearm",
                f"{side}_elbow",
                frac["forearm"],
                (0, 0, -_along(pct["forearm"], 0, 0.25)),
            ),
            LinkMass(
                f"{side}_hand", f"{side}_wrist", frac["hand"], (0, 0, -_along(pct["hand"], 0, 0.09))
            ),
            LinkMass(
                f"{side}_thigh",
                f"{side}_hip",
                frac["thigh"],
                (0, 0, -_along(pct["thigh"], 0, 0.43)),
            ),
            LinkMass(
                f"{side}_shank",
                f"{side}_knee",
                frac["shank"],
                (0, 0, -_along(pct["shank"], 0, 0.42)),
            ),
            # the foot's CM a third of the ankle height above the sole
            LinkMass(f"{side}_foot", f"{side}_ankle", frac["foot"], (foot_x, 0, -0.07 * 2 / 3)),
        ]
    return tuple(out)


def humanoid_capsules(sides: tuple[str, ...]) -> tuple[Capsule, ...]:
    """Capsules on the humanoid's segments (in each link's frame, metres)."""
    out = [
        Capsule("pelvis", "pelvis_link", (0, -0.06, -0.02), (0, 0.06, -0.02), 0.09),
        Capsule("abdomen", "upper_lumbar", (0, 0, -0.02), (0, 0, 0.05), 0.12),
        Capsule("chest", "upper_thoracic", (0, -0.08, 0.10), (0, 0.08, 0.10), 0.13),
        Capsule("neck", "neck", (0, 0, 0), (0, 0, 0.08), 0.05),
        sphere("head", "head", (0.01, 0, 0.10), 0.10),
    ]
    for side in sides:
        out += [
            Capsule(f"{side}_upper_arm", f"{side}_shoulder", (0, 0, -0.03), (0, 0, -0.27), 0.05),
            Capsule(f"{side}_forearm", f"{side}_elbow", (0, 0, -0.03), (0, 0, -0.22), 0.04),
            Capsule(f"{side}_hand", f"{side}_wrist", (0, 0, -0.02), (0, 0, -0.08), 0.04),
            Capsule(f"{side}_thigh", f"{side}_hip", (0, 0, -0.05), (0, 0, -0.38), 0.07),
            Capsule(f"{side}_shank", f"{side}_knee", (0, 0, -0.04), (0, 0, -0.36), 0.05),
            Capsule(f"{side}_foot", f"{side}_ankle", (-0.04, 0, -0.035), (0.12, 0, -0.035), 0.035),
        ]
    return tuple(out)
