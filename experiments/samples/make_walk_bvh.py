"""Write ``src/nlpik/data/walk.bvh``: a one-second synthetic walk cycle for nlpik's samples.

The skeleton (centimetres, y up, facing +z, the figure's left on +x) has a 6-channel root
(Hips) and 3-channel joints: spine, chest, neck, head, shoulders, arms, forearms, hands,
thighs, shins, feet and toes.  The motion is a hand-tuned sum of sinusoids over one gait
cycle (30 frames at 30 fps): hips travel forward at 1.2 m/s with a small bob and sway, legs
swing in opposite phase with knee flexion in swing, arms swing against the legs.  It is
plausible-looking test data, not captured motion.

Run from the repository root:  python experiments/samples/make_walk_bvh.py
"""

from __future__ import annotations

import math
from pathlib import Path

ROOT_CHANNELS = "Xposition Yposition Zposition Zrotation Xrotation Yrotation"
JOINT_CHANNELS = "Zrotation Xrotation Yrotation"

# (name, parent, offset [cm], end-site offset or None), parents before children.
SKELETON = [
    ("Hips", None, (0.0, 0.0, 0.0), None),
    ("Spine", "Hips", (0.0, 10.0, 0.0), None),
    ("Chest", "Spine", (0.0, 15.0, 0.0), None),
    ("Neck", "Chest", (0.0, 20.0, 0.0), None),
    ("Head", "Neck", (0.0, 10.0, 1.0), (0.0, 18.0, 0.0)),
]
for side, s in (("Left", 1.0), ("Right", -1.0)):
    SKELETON += [
        (f"{side}Shoulder", "Chest", (s * 4.0, 17.0, 0.0), None),
        (f"{side}Arm", f"{side}Shoulder", (s * 13.0, 0.0, 0.0), None),
        (f"{side}ForeArm", f"{side}Arm", (0.0, -29.0, 0.0), None),
        (f"{side}Hand", f"{side}ForeArm", (0.0, -26.0, 0.0), (0.0, -18.0, 0.0)),
        (f"{side}UpLeg", "Hips", (s * 9.0, -6.0, 0.0), None),
        (f"{side}Leg", f"{side}UpLeg", (0.0, -42.0, 0.0), None),
        (f"{side}Foot", f"{side}Leg", (0.0, -41.0, 0.0), None),
        (f"{side}Toe", f"{side}Foot", (0.0, -4.0, 13.0), (0.0, 0.0, 5.0)),
    ]

N_FRAMES = 30
FRAME_TIME = 1.0 / 30.0
SPEED = 120.0  # cm/s


def pose(t: float) -> dict[str, tuple[float, ...]]:
    """Channel values at time t [s]: root (x, y, z, rz, rx, ry), joints (rz, rx, ry) [cm, deg]."""
    phi = 2.0 * math.pi * t / (N_FRAMES * FRAME_TIME)
    s = math.sin(phi)
    out: dict[str, tuple[float, ...]] = {
        "Hips": (1.5 * s, 92.5 + 1.5 * math.cos(2 * phi), SPEED * t, 2.0 * s, 3.0, 4.0 * s),
        "Spine": (-1.0 * s, 2.0, -3.0 * s),
        "Chest": (-1.0 * s, 1.0, -3.0 * s),
        "Neck": (0.5 * s, -2.0, 2.0 * s),
        "Head": (0.5 * s, -3.0, 1.0 * s),
    }
    for side, sign, ph in (("Left", 1.0, 0.0), ("Right", -1.0, math.pi)):
        ls, lc = math.sin(phi + ph), math.cos(phi + ph)
        # Rx(θ) turns the downward limb (0, -1, 0) to (0, -cos θ, -sin θ): θ < 0 swings it forward.
        hip = -5.0 - 22.0 * ls
        knee = 8.0 + 27.0 * max(0.0, lc) ** 2  # flexed in swing, as the thigh comes through
        ankle = -4.0 + 8.0 * ls
        out.update(
            {
                f"{side}UpLeg": (sign * 2.0, hip, sign * 3.0 * ls),
                f"{side}Leg": (0.0, knee, 0.0),
                f"{side}Foot": (0.0, ankle, 0.0),
                f"{side}Toe": (0.0, 10.0 * max(0.0, -lc), 0.0),
                f"{side}Shoulder": (sign * 2.0 * ls, 0.0, 0.0),
                f"{side}Arm": (sign * 6.0, 16.0 * ls, 0.0),
                f"{side}ForeArm": (0.0, -18.0 - 8.0 * max(0.0, -ls), 0.0),
                f"{side}Hand": (sign * 3.0, -5.0, 0.0),
            }
        )
    return out


def bvh_text() -> str:
    children: dict[str | None, list[tuple]] = {}
    for entry in SKELETON:
        children.setdefault(entry[1], []).append(entry)
    lines = ["HIERARCHY"]

    def emit(entry: tuple, depth: int) -> None:
        name, parent, offset, end = entry
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]:.4f} {offset[1]:.4f} {offset[2]:.4f}")
        lines.append(
            f"{pad}  CHANNELS {'6 ' + ROOT_CHANNELS if parent is None else '3 ' + JOINT_CHANNELS}"
        )
        for child in children.get(name, []):
            emit(child, depth + 1)
        if end is not None:
            lines.extend(
                [
                    f"{pad}  End Site",
                    f"{pad}  {{",
                    f"{pad}    OFFSET {end[0]:.4f} {end[1]:.4f} {end[2]:.4f}",
                    f"{pad}  }}",
                ]
            )
        lines.append(pad + "}")

    emit(children[None][0], 0)
    lines += ["MOTION", f"Frames: {N_FRAMES}", f"Frame Time: {FRAME_TIME:.7f}"]
    order = []  # DFS order, as written above

    def walk(name: str) -> None:
        order.append(name)
        for child in children.get(name, []):
            walk(child[0])

    walk("Hips")
    for i in range(N_FRAMES):
        values = pose(i * FRAME_TIME)
        lines.append(" ".join(f"{v:.4f}" for name in order for v in values[name]))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    out = Path(__file__).resolve().parents[2] / "src" / "nlpik" / "data" / "walk.bvh"
    out.write_text(bvh_text())
    print(f"wrote {out}")
