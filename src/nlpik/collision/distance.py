"""Exact distances between the collision primitives, one formula for CasADi and numpy.

**Segment–segment.**  The closest points of segments P(s) = p₁ + s d₁ and Q(t) = p₂ + t d₂,
s, t ∈ [0, 1], are either both interior — the stationary point of |P(s) − Q(t)|², which exists
when the segments are not parallel — or one of them is an end point.  So the squared distance is
the least of five candidates: the interior one (only where its s, t lie in [0, 1] and the
segments are far from parallel: d₁ × d₂ not below 1e-6 of |d₁||d₂|) and the four distances of an
end point to the other segment.  This is exact for every pair, parallel and degenerate (a sphere
is a segment of no length) included, and differentiable wherever the closest points are unique;
near parallel the end-point candidates take over from the ill-conditioned interior one, whose
error there is below 1e-12 relative (second order in the angle).  A capsule's distance is
√(d²) − r₁ − r₂, the square root smoothed as √(d² + ε²) − ε with ε = 1e-10 m so that it has a
gradient where two axes cross (then it is 0 − r₁ − r₂: the depth of the deepest overlap).

**Capsule–half-space.**  The half-space {x : n·x ≤ o} (n a unit normal): the signed distance of
a point is n·x − o, linear, so the capsule's is min over its two ends − r.

**Capsule–box.**  Apart, the distance is the least of the box's distance field f(x) =
|max(|x| − h, 0)| along the segment.  f is convex, and along the segment it is piecewise either
the square root of a quadratic (outside) or linear (inside), so its minimum is at an end, where a
piece changes (the segment crossing a face plane xᵢ = ±hᵢ, a coordinate plane xᵢ = 0, or two
inner depths being equal) or at the stationary point of an outer piece (for each set of clamped
axes and their signs): 49 candidates.  Where the segment enters the box, the signed distance is
minus the penetration depth — the shortest translation that separates them — which is the
distance from the origin to the boundary of the zonotope box − segment: the least, over its six
facet normals n (the box's three axes and each axis × the segment's direction), of
Σᵢ hᵢ|n·uᵢ| + |n·d|/2 − |n·z₀| (uᵢ the box axes, d the segment, z₀ the zonotope's centre).  The
two agree (0) where they meet; the capsule's radius is subtracted from either.

Every function takes the segment ends (3×1 SX columns, or numpy arrays ``(..., 3)`` batched over
leading axes) and returns distances [m]; negative is penetration depth.
"""

from __future__ import annotations

import itertools

from nlpik.collision.ops import ops_for

#: Smoothing of the square root where two axes meet [m].
EPS = 1e-10
#: Below this |d₁ × d₂|² / (|d₁|² |d₂|²) the segments count as parallel (angle 1e-6 rad).
PARALLEL = 1e-12
_TINY = 1e-300


def point_segment_sq(p, a, d, ops):
    """|p − (a + t d)|² at the closest t ∈ [0, 1] (d = b − a; a point segment allowed)."""
    dd = ops.dot(d, d)
    t = ops.clip(ops.dot(p - a, d) / ops.maximum(dd, _TINY), 0.0, 1.0)
    e = p - a - ops.scale(t, d)
    return ops.dot(e, e)


def segment_segment_sq(p1, q1, p2, q2, ops=None):
    """The squared distance between segments p₁q₁ and p₂q₂ (module docstring)."""
    ops = ops or ops_for(p1)
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, b = ops.dot(d1, d1), ops.dot(d2, d2), ops.dot(d1, d2)
    c, f = ops.dot(d1, r), ops.dot(d2, r)
    denom = a * e - b * b
    general = denom > PARALLEL * a * e
    safe = ops.where(general, denom, 1.0)
    s = (b * f - c * e) / safe
    t = (a * f - b * c) / safe
    both = ops.logic_and
    inside = both(both(general, both(s >= 0, s <= 1)), both(t >= 0, t <= 1))
    gap = r + ops.scale(s, d1) - ops.scale(t, d2)
    big = (ops.dot(r, r) + a + e) * 4.0 + 1.0  # more than any end-point candidate
    best = ops.where(inside, ops.dot(gap, gap), big)
    for cand in (
        point_segment_sq(p1, p2, d2, ops),
        point_segment_sq(q1, p2, d2, ops),
        point_segment_sq(p2, p1, d1, ops),
        point_segment_sq(q2, p1, d1, ops),
    ):
        best = ops.minimum(best, cand)
    return best


def smooth_sqrt(sq, ops):
    """√(sq + ε²) − ε: the distance from its square, with a gradient at 0."""
    return ops.sqrt(sq + EPS * EPS) - EPS


def capsule_capsule(a1, b1, r1, a2, b2, r2, ops=None):
    """Signed distance between the capsules (a₁b₁, r₁) and (a₂b₂, r₂) [m]."""
    ops = ops or ops_for(a1)
    return smooth_sqrt(segment_segment_sq(a1, b1, a2, b2, ops), ops) - r1 - r2


def capsule_halfspace(a, b, r, normal, offset, ops=None):
    """Signed distance of the capsule (ab, r) from the solid half-space {x : n·x ≤ offset}."""
    ops = ops or ops_for(a)
    return ops.minimum(ops.dot(normal, a), ops.dot(normal, b)) - offset - r


def box_sdf(x, half, ops):
    """The signed distance of points x (in the box frame) from the box of half-extents ``half``."""
    comps = [ops.abs(ops.component(x, i)) - half[i] for i in range(3)]
    outside = smooth_sqrt(sum(ops.maximum(c, 0.0) ** 2 for c in comps), ops)
    inner = ops.minimum(ops.maximum(ops.maximum(comps[0], comps[1]), comps[2]), 0.0)
    return outside + inner


def capsule_box(a, b, r, center, R, half, ops=None):
    """Signed distance of the capsule (ab, r) from the box at ``center`` turned by R (3×3, box
    axes as columns) with half-extents ``half`` (3 numbers) [m]."""
    ops = ops or ops_for(a)
    Rt = ops.transpose(R)
    la, lb = ops.matvec(Rt, a - center), ops.matvec(Rt, b - center)
    d = lb - la
    A = [ops.component(la, i) for i in range(3)]
    D = [ops.component(d, i) for i in range(3)]
    ts = [0.0, 1.0]

    def solve(num, den):
        ok = ops.abs(den) > 1e-14
        return ops.where(ok, num / ops.where(ok, den, 1.0), 0.0)

    for i in range(3):
        ts += [solve(h - A[i], D[i]) for h in (half[i], -half[i])]  # face planes
        ts.append(solve(-A[i], D[i]))  # coordinate planes
    for axes in (s for k in (1, 2, 3) for s in itertools.combinations(range(3), k)):
        for signs in itertools.product((1.0, -1.0), repeat=len(axes)):
            num = sum(D[i] * (A[i] - g * half[i]) for i, g in zip(axes, signs, strict=True))
            ts.append(solve(-num, sum(D[i] * D[i] for i in axes)))  # outer stationary points
    for i, j in itertools.combinations(range(3), 2):
        for gi, gj in itertools.product((1.0, -1.0), repeat=2):
            # gi·x_i − h_i = gj·x_j − h_j along the segment: equal inner depths
            ts.append(solve(half[i] - half[j] - gi * A[i] + gj * A[j], gi * D[i] - gj * D[j]))
    best = None
    for t in ts:
        t = ops.clip(t, 0.0, 1.0) if not isinstance(t, float) else t
        f = box_sdf(la + ops.scale(t, d), half, ops)
        best = f if best is None else ops.minimum(best, f)
    return ops.where(best > 0, best, -_zonotope_depth(la, d, half, ops)) - r


def _zonotope_depth(la, d, half, ops):
    """The penetration depth of the segment la + t d (box frame) into the box (module docstring);
    meaningful where the segment meets the box."""
    z0 = -(la + ops.scale(0.5, d))  # the centre of box − segment
    axes = [ops.stack([1.0 if k == i else 0.0 for k in range(3)]) for i in range(3)]
    normals = [(n, None) for n in axes]
    for u in axes:
        n = ops.cross(u, d)
        length = ops.sqrt(ops.dot(n, n))
        ok = length > 1e-12
        normals.append((ops.scale(1.0 / ops.where(ok, length, 1.0), n), ok))
    depth = None
    for n, ok in normals:
        comps = [ops.component(n, i) for i in range(3)]
        reach = sum(h * ops.abs(c) for h, c in zip(half, comps, strict=True))
        face = reach + 0.5 * ops.abs(ops.dot(n, d)) - ops.abs(ops.dot(n, z0))
        if ok is not None:
            face = ops.where(ok, face, 1e300)
        depth = face if depth is None else ops.minimum(depth, face)
    return depth
