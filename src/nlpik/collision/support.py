"""The signed distance of a point from the convex hull of points on the ground: the support
polygon of a standing figure, one formula for CasADi and numpy.

Points are world 3-vectors; only x and y count (world z is up).  For points p₁ … p_N an ordered
pair (i, j) is an *edge* of the hull, counter-clockwise, when every other point lies on the left
of pᵢ → pⱼ or on its line.  Then, with the point c:

* outside, or on a degenerate hull (N ≤ 2, or all points on one line): the signed distance is the
  least distance from c to an edge segment, ≥ 0;
* strictly inside (left of every edge): minus that least distance, which for a convex polygon is
  the depth of c below its boundary.

It is continuous everywhere and differentiable but where two edges are equally near; no hull is
ever built, so it runs symbolically on moving contact sites and its value follows them exactly
(the set of edges changes only where points are collinear, where the distances agree).  One site
gives the distance from that point.  A margin m asks for the distance ≤ −m: at least m inside.
"""

from __future__ import annotations

from nlpik.collision.distance import point_segment_sq, smooth_sqrt
from nlpik.collision.ops import ops_for

#: An edge accepts points this far on its right, relative to the lengths involved (round-off).
COLLINEAR = 1e-12


def _ground(v, ops):
    return ops.stack([ops.component(v, 0), ops.component(v, 1), 0.0 * ops.component(v, 2)])


def _cross_z(a, b, ops):
    return ops.component(a, 0) * ops.component(b, 1) - ops.component(a, 1) * ops.component(b, 0)


def support_distance(c, points: list, ops=None):
    """The signed distance [m] of c's ground projection from the hull of ``points``' projections
    (module docstring): < 0 inside."""
    ops = ops or ops_for(c)
    c = _ground(c, ops)
    pts = [_ground(p, ops) for p in points]
    if len(pts) == 1:
        e = c - pts[0]
        return smooth_sqrt(ops.dot(e, e), ops)
    best = None
    inside = None
    for i, pi in enumerate(pts):
        for j, pj in enumerate(pts):
            if i == j:
                continue
            e = pj - pi
            length = ops.sqrt(ops.dot(e, e))
            edge = None
            for k, pk in enumerate(pts):
                if k in (i, j):
                    continue
                u = pk - pi
                ok = _cross_z(e, u, ops) >= -COLLINEAR * length * ops.sqrt(ops.dot(u, u))
                edge = ok if edge is None else ops.logic_and(edge, ok)
            sq = point_segment_sq(c, pi, e, ops)
            left = _cross_z(e, c - pi, ops) > 0
            if edge is None:  # two points: both directions are edges
                cand, strictly = sq, left
            else:
                cand = ops.where(edge, sq, 1e300)
                strictly = ops.where(edge, left, True)  # a non-edge does not bound
            best = cand if best is None else ops.minimum(best, cand)
            inside = strictly if inside is None else ops.logic_and(inside, strictly)
    d = smooth_sqrt(best, ops)
    return ops.where(inside, -d, d)
