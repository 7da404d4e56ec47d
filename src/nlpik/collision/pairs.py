"""Which of a figure's capsules may collide with each other: every pair but a parent's and its
child's, less an exclusion list.

Capsules belong to *bodies*: the link frames joined by fixed joints are one rigid body, named by
the moving joint at its root (or the world).  Two capsules on one body never move apart, and a
body's capsules touch its parent's at the joint between them — so those pairs are left out.  The
parent of a body is the nearest body above it that carries capsules: an MJCF body turned by three
hinges has two capsule-less frames between it and its parent, which do not count.  Capsules fixed
in the world pair with every moving capsule; two world capsules never pair.  The exclusion list
names pairs of capsules to leave out as well (a name alone leaves out every pair of that capsule).
"""

from __future__ import annotations

from nlpik.errors import GoalError, closest, did_you_mean
from nlpik.figure.figure import Figure


def body_of(figure: Figure, joint: str | None) -> str | None:
    """The rigid body a link frame belongs to: its nearest non-fixed joint at or above it."""
    while joint is not None and figure.joint(joint).type == "fixed":
        joint = figure.joint(joint).parent
    return joint


def self_pairs(
    figure: Figure,
    exclude: tuple = (),
    pairs: tuple[tuple[str, str], ...] | None = None,
) -> list[tuple[int, int]]:
    """Index pairs (i, j), i < j, into ``figure.shapes`` of the capsules that may collide.

    Args:
        figure: the figure with its capsules (:attr:`~nlpik.figure.figure.Figure.shapes`).
        exclude: pairs of capsule names to leave out, or single names (all pairs of that one).
        pairs: the pairs to take instead of the default (all but same-body and parent–child).
    """
    index = {s.name: i for i, s in enumerate(figure.shapes)}

    def lookup(name: str) -> int:
        if name not in index:
            raise GoalError(
                f"figure {figure.name!r} has no capsule {name!r}{did_you_mean(name, index)}; "
                f"valid: {closest(name, index)}"
            )
        return index[name]

    if pairs is not None:
        chosen = {tuple(sorted((lookup(a), lookup(b)))) for a, b in pairs}
        if any(i == j for i, j in chosen):
            raise GoalError("a collision pair must name two different capsules")
    else:
        chosen = set(_default_pairs(figure))
    drop_one = {lookup(e) for e in exclude if isinstance(e, str)}
    drop_pair = {
        tuple(sorted((lookup(a), lookup(b))))
        for e in exclude
        if not isinstance(e, str)
        for a, b in [e]
    }
    return sorted(
        p for p in chosen if p not in drop_pair and p[0] not in drop_one and p[1] not in drop_one
    )


def _default_pairs(figure: Figure) -> list[tuple[int, int]]:
    shapes = figure.shapes
    body = [body_of(figure, s.parent) for s in shapes]
    carrying = set(body)
    parent = {b: _carrying_parent(figure, b, carrying) for b in carrying if b is not None}
    out = []
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            bi, bj = body[i], body[j]
            if bi == bj or (bi is not None and parent[bi] == bj):
                continue
            if bj is not None and parent[bj] == bi:
                continue
            out.append((i, j))
    return out


def _carrying_parent(figure: Figure, b: str, carrying: set) -> str | None:
    """The nearest body above body ``b`` that carries capsules (None: the world)."""
    up = body_of(figure, figure.joint(b).parent)
    while up is not None and up not in carrying:
        up = body_of(figure, figure.joint(up).parent)
    return up
