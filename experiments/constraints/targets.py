"""Target files of the constraints study: goals from random poses at or near the joint limits.

Each pose q draws every coordinate, with probability ``P_NEAR``, within ``NEAR`` × its range of a
randomly chosen limit (exactly on it half of those times), else uniformly within the limits —
so a typical pose has a third of its joints on or next to a limit.  For the goal sets with
linear rows the pose is then made to satisfy them (vertebrae of one group share the value of the
first, which is drawn at or near the row's bound), so every target is exactly reachable under the
constraints; the hard-goal sets take their hard targets from the same pose (the humanoid's
legs, whose feet are the hard goals, drawn in the middle half of their ranges instead).

    python experiments/constraints/targets.py      # rewrites experiments/constraints/targets/*.toml

The files are deterministic (seeded); run.py regenerates them and they are committed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nlpik.figure import builtin_figure
from nlpik.goals import random_reachable_goals
from nlpik.goals.spec import goal_to_dict

HERE = Path(__file__).resolve().parent
P_NEAR, NEAR = 0.35, 0.05
N_TARGETS = 6

SPINE = ("lower_lumbar", "upper_lumbar", "lower_thoracic", "upper_thoracic")
#: The humanoid's linear rows: each of the three spine rotations shared by the four vertebrae, and
#: total forward flexion (sum of the four [0] coordinates) at most 0.8 rad.
HUMANOID_EQUAL = [[f"{v}[{k}]" for v in SPINE] for k in range(3)]
HUMANOID_ROW = {
    "coeffs": {f"{v}[0]": 1.0 for v in SPINE},
    "ub": 0.8,
    "name": "spine flexion <= 0.8 rad",
}
#: chain-30 (±0.3 rad): the first ten joints bend uniformly (yaw joints j0..j8, pitch joints
#: j1..j9), and the outer ten yaw joints j10..j28 turn at most 1.2 rad in all (either way).
CHAIN_EQUAL = [[f"j{i}" for i in range(0, 10, 2)], [f"j{i}" for i in range(1, 10, 2)]]
CHAIN_ROW = {
    "coeffs": {f"j{i}": 1.0 for i in range(10, 30, 2)},
    "lb": -1.2,
    "ub": 1.2,
    "name": "outer yaw |sum j10..j28| <= 1.2 rad",
}
CHAIN_LIMIT = 0.3


def near_limit_q(lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A pose with each coordinate on/near a limit with probability P_NEAR, else uniform."""
    q = rng.uniform(lower, upper)
    near = rng.random(q.size) < P_NEAR
    at = rng.random(q.size) < 0.5
    d = np.where(at, 0.0, rng.uniform(0.0, NEAR, q.size)) * (upper - lower)
    side = rng.random(q.size) < 0.5
    return np.where(near, np.where(side, lower + d, upper - d), q)


def _share(q: np.ndarray, fig, groups, value) -> None:
    for group, v in zip(groups, value, strict=True):
        for name in group:
            q[fig.dof_index[name]] = v


def humanoid_spine_q(fig, rng) -> np.ndarray:
    """A near-limit pose whose spine satisfies HUMANOID_EQUAL and HUMANOID_ROW (flexion at or near
    0.2 rad each)."""
    q = near_limit_q(fig.lower, fig.upper, rng)
    flex = 0.2 if rng.random() < 0.5 else rng.uniform(0.15, 0.2)
    values = [flex]
    for k in (1, 2):
        i = fig.dof_index[f"{SPINE[0]}[{k}]"]
        lo, hi = fig.lower[i], fig.upper[i]
        values.append(near_limit_q(np.array([lo]), np.array([hi]), rng)[0])
    _share(q, fig, HUMANOID_EQUAL, values)
    return q


LEGS = ("hip", "knee", "ankle", "toe")


def humanoid_feet_q(fig, rng) -> np.ndarray:
    """A near-limit pose with the legs drawn in the middle half of their ranges: the feet targets
    (hard) stay inside the legs' workspace, where hard goals are well posed, while the arms and
    spine pull against their limits."""
    q = near_limit_q(fig.lower, fig.upper, rng)
    legs = np.array([any(part in n for part in LEGS) for n in fig.dof_names])
    lo, hi = fig.lower[legs], fig.upper[legs]
    q[legs] = rng.uniform(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo))
    return q


def chain_linear_q(fig, rng) -> np.ndarray:
    """A near-limit pose meeting CHAIN_EQUAL and CHAIN_ROW (the outer yaw sum scaled onto the bound
    if beyond it)."""
    q = near_limit_q(fig.lower, fig.upper, rng)
    _share(q, fig, CHAIN_EQUAL, [q[0], q[1]])
    outer = [fig.dof_index[n] for n in CHAIN_ROW["coeffs"]]
    s = q[outer].sum()
    if abs(s) > 1.2:
        q[outer] *= 1.2 / abs(s)
    return q


def write_targets(path: Path, fig, template, hard, make_q, seed: int, n: int = N_TARGETS) -> None:
    """``n`` targets of ``template`` (goal indices in ``hard`` marked hard) into a [[target]]
    file."""
    lines = [
        (
            f"# {fig.name}: {n} targets from poses at or near the joint limits (seed {seed}); "
            "written by experiments/constraints/targets.py"
        ),
        "",
    ]
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = make_q(fig, rng)
        goals, _ = random_reachable_goals(fig, template, rng, q=q)
        lines.append("[[target]]")
        lines.append("q = [" + ", ".join(f"{v:.6f}" for v in q) + "]")
        for i, g in enumerate(goals):
            lines.append("[[target.goal]]")
            for k, v in goal_to_dict(g, hard=i in hard).items():
                if isinstance(v, list):
                    v = "[" + ", ".join(repr(float(x)) for x in v) + "]"
                elif isinstance(v, str):
                    v = f'"{v}"'
                elif isinstance(v, bool):
                    v = "true" if v else "false"
                lines.append(f"{k} = {v}")
        lines.append("")
    path.write_text("\n".join(lines))


HUMANOID_GOALS = [
    "pose:left_hand",
    "pose:right_hand",
    "position:left_foot",
    "position:right_foot",
    "aim:eyes",
]
CHAIN_GOALS = ["pose:tip", "position:mid"]


def main() -> list[Path]:
    out = HERE / "targets"
    out.mkdir(exist_ok=True)
    hum = builtin_figure("humanoid")
    chain = builtin_figure("chain", n=30, limit=CHAIN_LIMIT)

    def plain(f, rng):
        return near_limit_q(f.lower, f.upper, rng)

    jobs = [
        ("humanoid-near-limits.toml", hum, HUMANOID_GOALS, (), plain, 4000),
        ("humanoid-spine.toml", hum, HUMANOID_GOALS, (), humanoid_spine_q, 4100),
        ("humanoid-feet-hard.toml", hum, HUMANOID_GOALS, (2, 3), humanoid_feet_q, 4200),
        ("chain-near-limits.toml", chain, CHAIN_GOALS, (), plain, 4300),
        ("chain-linear.toml", chain, CHAIN_GOALS, (), chain_linear_q, 4400),
        ("chain-mid-hard.toml", chain, CHAIN_GOALS, (1,), plain, 4500),
    ]
    paths = []
    for name, fig, template, hard, make_q, seed in jobs:
        write_targets(out / name, fig, template, hard, make_q, seed)
        paths.append(out / name)
    return paths


if __name__ == "__main__":
    for p in main():
        print(p)
