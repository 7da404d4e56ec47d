"""Goal targets for experiments: reachable goals from seeded random poses, and unreachable ones.

A *template* lists goal kinds on sites (``[{"kind": "pose", "site": "left_hand"}, ...]`` or
``"pose:left_hand"`` strings, with an optional ``weight`` and the kind's own
:attr:`~nlpik.goals.base.Goal.template_keys` such as ``axis`` for aim).  Reachable goals are the
FK of a random joint vector within the limits, so an exact solution exists; unreachable goals are
placed beyond the figure's reach, or made to conflict (one site pulled to two places).  Each goal
kind draws its own target (:meth:`~nlpik.goals.base.Goal.reachable`, ``beyond``, ``conflict``);
the same template, figure and seed give the same goals.

Example — build once, then re-target the built problem for new goals of the same structure::

    problem = build_problem(fig, random_reachable_goals(fig, ["pose:right_hand"], 0)[0])
    for seed in range(100):
        goals, _ = random_reachable_goals(fig, ["pose:right_hand"], seed)
        result = solve(problem, p=problem.pack(goals))
"""

from __future__ import annotations

import numpy as np

from nlpik.errors import GoalError, choices, did_you_mean
from nlpik.figure.figure import Figure
from nlpik.goals.base import Goal
from nlpik.goals.registry import GOAL_KINDS, goal_kind
from nlpik.kinematics.fk import kinematics


def goal_structure(template) -> list[dict]:
    """Validate a template (list of dicts or ``"kind:site"`` strings) and return it as dicts."""
    out = []
    for i, item in enumerate(template):
        if isinstance(item, str):
            kind, _, site = item.partition(":")
            d = {"kind": kind} | ({"site": site} if site else {})
        else:
            d = dict(item)
        kind = d.get("kind")
        if kind not in GOAL_KINDS:
            raise GoalError(
                f"goal template [{i}]: unknown kind {kind!r}; valid: {choices(GOAL_KINDS)}"
                f"{did_you_mean(kind, GOAL_KINDS)}"
            )
        cls = GOAL_KINDS[kind]
        if cls.takes_site() and not d.get("site"):
            raise GoalError(f"goal template [{i}]: a {d['kind']} goal needs a site")
        out.append(d)
    if not out:
        raise GoalError("goal template is empty; give at least one goal kind and site")
    return out


def random_reachable_goals(
    figure: Figure, template, rng=None, q: np.ndarray | None = None
) -> tuple[list[Goal], np.ndarray]:
    """Goals satisfied exactly by a random joint vector within the limits: (goals, that θ).

    ``rng`` is a seed or ``numpy.random.Generator``; record the seed to reproduce a target.
    ``q`` fixes the joint vector instead of drawing it.
    """
    template = goal_structure(template)
    rng = np.random.default_rng(rng)
    q = figure.random_q(rng) if q is None else figure.check_q(q)
    P, R = kinematics(figure).sites(q)
    goals = []
    for d in template:
        cls = goal_kind(d["kind"])
        site = d.get("site")
        frame = (None, None)
        if site is not None:
            i = figure.site_index.get(site)
            if i is None:
                raise GoalError(f"goal template: {figure.no_site(site)}")
            frame = (R[i], P[i])
        options = {k: v for k, v in d.items() if k not in ("kind", "site", "weight")}
        goals.append(
            cls.reachable(figure, site, *frame, rng, float(d.get("weight", 1.0)), q=q, **options)
        )
    return goals, q


def reach(figure: Figure, site: str) -> tuple[np.ndarray, float]:
    """(world position of the chain's first moving joint at rest, an upper bound on the distance
    [m] from it to ``site``): the sum of the fixed offsets along the chain."""
    chain = figure.chain_to(site)
    moving = [n for n in chain if figure.joint(n).type != "fixed"]
    P, _ = kinematics(figure).links(figure.rest)
    if not moving:
        return P[figure.joint_index[chain[-1]]] if chain else np.zeros(3), 0.0
    start = chain.index(moving[0])
    total = sum(np.linalg.norm(figure.joint(n).origin_xyz) for n in chain[start + 1 :])
    total += sum(
        abs(u)
        for n in chain[start:]
        if figure.joint(n).type == "prismatic"
        for u in np.maximum(np.abs(figure.joint(n).lower), np.abs(figure.joint(n).upper))
    )
    total += float(np.linalg.norm(figure.site(site).xyz))
    return P[figure.joint_index[moving[0]]], float(total)


def unreachable_goals(
    figure: Figure, template, rng=None, mode: str = "beyond", factor: float = 1.5
) -> list[Goal]:
    """Goals with no exact solution.

    ``mode="beyond"``: every goal with a place in space (:meth:`~nlpik.goals.base.Goal.has_place`:
    position and pose targets, the nearest point of a line or plane, a half-space's allowed side, a
    box) is put ``factor`` (> 1) × the chain's reach away from its first moving joint (see
    :func:`reach`).  Aim, orientation and posture goals stay as a random pose gives them; a
    template with none of the former is an error.

    ``mode="conflict"``: every goal is paired with a second goal on the same site (goals 2i and
    2i+1) that no pose meets together with it (:meth:`~nlpik.goals.base.Goal.conflict`: points,
    frames and lines of two random poses; the parallel plane, the opposite half-space or a
    disjoint box a gap away; a perpendicular axis aimed at the same target).
    """
    if mode not in ("beyond", "conflict"):
        raise GoalError(f"unreachable_goals: mode must be 'beyond' or 'conflict'; got {mode!r}")
    if not factor > 1:
        raise GoalError(
            f"unreachable_goals: factor must be > 1 (a multiple of the reach); got {factor!r}"
        )
    rng = np.random.default_rng(rng)
    goals, _ = random_reachable_goals(figure, template, rng)
    if mode == "conflict":
        more, _ = random_reachable_goals(figure, template, rng)
        return [g for a, b in zip(goals, more, strict=True) for g in (a, a.conflict(b))]
    out = []
    moved = False
    for g in goals:
        if g.has_place():
            base, r = reach(figure, g.site)
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            far = base + factor * max(r, 1e-3) * d  # every reachable point is nearer the base
            g = g.beyond(base, far, d, rng)
            moved = True
        out.append(g)
    if not moved:
        placed = [k for k, cls in GOAL_KINDS.items() if cls.has_place()]
        raise GoalError(
            "unreachable_goals(mode='beyond'): no goal of the template has a place in space to "
            f"move out of reach ({', '.join(placed)}); use mode='conflict'"
        )
    return out
