"""Target files of the whole-body study: the floating humanoid's right hand reaching across its
body, into it, and far in front of it, with its feet planted — without and with balance and
self-collision constraints, as hard constraints and as soft terms.

Regions of the right hand's target (world frame, the humanoid standing at rest, z up, x forward):

- ``across``: in front of the left half of the torso, x 0.15–0.35, y 0.05–0.30, z 0.85–1.45 m —
  the right arm must cross the body;
- ``into``: inside the torso at rest (the abdomen's and chest's capsules), x −0.05–0.08,
  y −0.08–0.08, z 1.05–1.45 m;
- ``far``: far in front, x 0.55–0.85, y −0.45–0.0, z 0.5–1.3 m — reached by leaning, which moves
  the centre of mass over the toes.

Each goal set (``<variant>-<region>``) holds the same ``N_TARGETS`` seeded targets per region:

- ``free-hard``: both feet's poses at rest as hard goals, the hand's position soft;
- ``wb-hard``: also the support goal (the centre of mass's ground projection 2 cm inside the
  polygon of the heels and toe tips) and the collision goal over ``REACH_PAIRS`` (49 capsule
  pairs: the arms against the body, the other arm and the thighs; the legs against each other),
  both hard;
- ``free-soft``, ``wb-soft``: the same with the feet (weight 10), support and collision (weight
  100) as soft terms, for the back ends that take no hard goals.

    python experiments/whole_body/targets.py     # rewrites experiments/whole_body/targets/*.toml
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from nlpik.figure import humanoid
from nlpik.goals import CollisionGoal, PoseGoal, PositionGoal, SupportGoal
from nlpik.goals.spec import goal_to_dict
from nlpik.kinematics.fk import kinematics
from nlpik.spatial.quaternion import quat_from_matrix

HERE = Path(__file__).resolve().parent
#: Targets per region (WHOLE_BODY_TARGETS=2 for a quick trial run of the whole study).
N_TARGETS = int(os.environ.get("WHOLE_BODY_TARGETS", 16))
#: Where the target files are: beside the config for the study, under runs/ for a trial (so that a
#: trial leaves the study's files as they are; run.py points the config's goal sets there).
DIR = HERE / "targets" if N_TARGETS == 16 else HERE.parents[1] / "runs" / "whole_body_targets"
SEED = 2200
REGIONS = {
    "across": ((0.15, 0.05, 0.85), (0.35, 0.30, 1.45)),
    "into": ((-0.05, -0.08, 1.05), (0.08, 0.08, 1.45)),
    "far": ((0.55, -0.45, 0.50), (0.85, 0.00, 1.30)),
}
CONTACTS = ("left_heel", "left_toe_tip", "right_heel", "right_toe_tip")
MARGIN = 0.02
#: [m] the tolerance of every check on the recomputed geometry (support margin, penetration)
TOL = 1e-6
VARIANTS = ("free-hard", "wb-hard", "free-soft", "wb-soft")
_BODY = ("pelvis", "abdomen", "chest", "head", "neck", "left_thigh", "right_thigh")


def reach_pairs() -> tuple[tuple[str, str], ...]:
    """The 49 capsule pairs a reaching, leaning humanoid can bring together."""
    out: list[tuple[str, str]] = []
    for side in ("right", "left"):
        out += [(f"{side}_{part}", b) for part in ("hand", "forearm") for b in _BODY]
        out += [(f"{side}_upper_arm", b) for b in ("pelvis", "abdomen", "head")]
    out += [(f"right_{a}", f"left_{b}") for a in ("hand", "forearm") for b in ("hand", "forearm")]
    out += [(f"right_{a}", "left_upper_arm") for a in ("hand", "forearm")]
    out += [(f"left_{a}", "right_upper_arm") for a in ("hand", "forearm")]
    out += [
        ("left_thigh", "right_thigh"),
        ("left_shank", "right_shank"),
        ("left_foot", "right_foot"),
        ("left_shank", "right_thigh"),
        ("right_shank", "left_thigh"),
        ("left_foot", "right_shank"),
        ("right_foot", "left_shank"),
    ]
    return tuple(dict.fromkeys(out))


REACH_PAIRS = reach_pairs()


def feet(weight: float = 1.0) -> list[PoseGoal]:
    """Both feet where they stand at rest."""
    fig = humanoid(floating_base=True)
    kin = kinematics(fig)
    out = []
    for s in ("left_foot", "right_foot"):
        T = kin.pose(fig.rest, s)
        q = tuple(quat_from_matrix(T[:3, :3]))
        out.append(PoseGoal.from_quat(s, tuple(T[:3, 3]), q, weight=weight))
    return out


def goal_tables(variant: str, target) -> list[dict]:
    """The goal tables of one target in one variant."""
    hard = variant.endswith("hard")
    tables = [goal_to_dict(PositionGoal("right_hand", tuple(target)))]
    tables += [goal_to_dict(g, hard) for g in feet(1.0 if hard else 10.0)]
    if variant.startswith("wb"):
        w = 1.0 if hard else 100.0
        tables.append(goal_to_dict(SupportGoal(CONTACTS, MARGIN, w), hard))
        tables.append(goal_to_dict(CollisionGoal(0.0, pairs=REACH_PAIRS, weight=w), hard))
    return tables


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(float(v))


def write(variant: str, region: str, targets: np.ndarray) -> Path:
    path = DIR / f"{variant}-{region}.toml"
    lines = [
        f"# whole_body: {variant}, right hand {region} ({len(targets)} targets, seed {SEED});"
        " written by experiments/whole_body/targets.py"
    ]
    for t in targets:
        lines += ["", "[[target]]"]
        for table in goal_tables(variant, t):
            lines.append("[[target.goal]]")
            lines += [f"{k} = {_value(v)}" for k, v in table.items()]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def read_targets(goal_set: str) -> list[list[dict]]:
    """The goal tables of every target of ``goal_set`` (its file in :data:`DIR`)."""
    import tomllib

    return [t["goal"] for t in tomllib.loads((DIR / f"{goal_set}.toml").read_text())["target"]]


def main() -> None:
    for i, (region, (lo, hi)) in enumerate(REGIONS.items()):
        targets = np.random.default_rng(SEED + i).uniform(lo, hi, (N_TARGETS, 3)).round(4)
        for variant in VARIANTS:
            print("wrote", write(variant, region, targets))


if __name__ == "__main__":
    main()
