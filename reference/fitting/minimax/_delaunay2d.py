"""Exact verification of a planar Delaunay triangulation and a global bound on the largest empty circle.

The largest circle with its centre in the convex hull H of the points and no
point inside it (Shamos; Toussaint) has its centre at a vertex of the
nearest-point Voronoi diagram inside H or where a Voronoi edge crosses the
boundary of H: inside one Voronoi cell ∩ H (a convex polygon) the distance to
the cell's site is convex, so its maximum is at a vertex of that polygon, and
the hull's own vertices are data points (distance 0).  The Voronoi diagram is
the dual of a Delaunay triangulation, which scipy (Qhull) computes in float64;
here it is checked in exact integer arithmetic:

* every triangle has positive orientation and every directed edge is used at
  most once, so the triangles form an oriented 2-chain;
* the unpaired edges (the chain's boundary) form one closed convex loop with
  winding number one, every point lies on or inside it and is a vertex (or an
  exact duplicate of one): the number of triangles covering a point is the
  winding number of the boundary about it, so the triangles tile H;
* every interior edge is locally Delaunay by the exact in-circle predicate
  (``≤ 0``: cocircular quadruples are accepted, both diagonals being Delaunay),
  and locally Delaunay everywhere implies that no circumcircle contains a
  point strictly inside (the Delaunay lemma).

Then every candidate value is bounded: a circumcentre's value is the
triangle's squared circumradius R², and along a Voronoi edge (a segment
between two circumcentres, or a ray from one for a hull edge) the squared
distance to its two sites is convex, so its values within H are at most the
values at the ends of the edge clipped to H.  Only edges next to a triangle
with R² above the proven radius need clipping, done in exact rationals.

References
----------
seed 002_* §5.1 (circles, their centre and radius); seed 000_* §1 (the
distance to a circle as the 2D section of a sphere's).
"""
from __future__ import annotations

import math

import numpy as np
from flint import fmpq

from .exact import circumcentre, sq_dist

__all__ = ["verified_delaunay", "global_bound", "scaled_integers"]

# the exact clipping work (Voronoi edges × hull edges) the global bound may spend
CLIP_BUDGET = 400_000


def scaled_integers(Q):
    """The points as Python integers after scaling by the common denominator L (a similarity)."""
    L = 1
    for row in Q:
        for v in row:
            L = math.lcm(L, int(v.q))
    ints = [[int(v.p) * (L // int(v.q)) for v in row] for row in Q]
    return np.array(ints, dtype=object), L


def _orient(a, b, c):
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])


def verified_delaunay(Q, tri):
    """Check scipy's triangulation ``tri`` of the rationals ``Q`` exactly.

    Returns ``(triangles, boundary)`` — the triangles as positively oriented
    index triples and the hull as its counter-clockwise loop of indices — or
    a string saying which check failed.
    """
    n = len(Q)
    Z, L = scaled_integers(Q)
    S = np.array(tri.simplices, dtype=np.int64)
    if len(S) == 0:
        return "the triangulation is empty"
    o = _orient(Z[S[:, 0]], Z[S[:, 1]], Z[S[:, 2]])
    if any(v == 0 for v in o):
        return "a triangle of the triangulation is degenerate in exact arithmetic"
    neg = np.array([v < 0 for v in o])
    S[neg, 1], S[neg, 2] = S[neg, 2].copy(), S[neg, 1].copy()
    # every point a vertex, or an exact duplicate of one
    used = np.zeros(n, dtype=bool)
    used[S.ravel()] = True
    if not used.all():
        vertices = {tuple(Z[j].tolist()) for j in np.nonzero(used)[0]}
        for i in np.nonzero(~used)[0]:
            if tuple(Z[i].tolist()) not in vertices:
                return f"point {int(i) + 1} is not a vertex of the triangulation"
    # directed edges: each at most once; paired ones interior, unpaired ones the boundary
    owner = {}
    for t, (a, b, c) in enumerate(S.tolist()):
        for e in ((a, b), (b, c), (c, a)):
            if e in owner:
                return "an edge is used twice with the same orientation"
            owner[e] = t
    boundary = {e for e in owner if (e[1], e[0]) not in owner}
    nxt = {}
    for a, b in boundary:
        if a in nxt:
            return "the triangulation's boundary is not a simple loop"
        nxt[a] = b
    start = next(iter(nxt))
    loop = [start]
    while True:
        v = nxt.get(loop[-1])
        if v is None:
            return "the triangulation's boundary is not a closed loop"
        if v == start:
            break
        loop.append(v)
        if len(loop) > len(nxt):
            return "the triangulation's boundary is not a closed loop"
    if len(loop) != len(boundary):
        return "the triangulation's boundary has more than one loop"
    # convex, winding once: left (or straight, never reversing) turns, and the edge directions
    # pass once from the lower half-turn into the upper one
    P = Z[loop]
    D = np.roll(P, -1, axis=0) - P
    D1 = np.roll(D, -1, axis=0)
    turn = D[:, 0] * D1[:, 1] - D[:, 1] * D1[:, 0]
    dot = D[:, 0] * D1[:, 0] + D[:, 1] * D1[:, 1]
    for tv, dv in zip(turn, dot):
        if tv < 0 or (tv == 0 and dv <= 0):
            return "the triangulation's boundary is not convex"

    def half(d):
        return 0 if (d[1] > 0 or (d[1] == 0 and d[0] > 0)) else 1
    halves = [half(d) for d in D]
    windings = sum(1 for k in range(len(halves)) if halves[k] == 1 and halves[(k + 1) % len(halves)] == 0)
    if windings != 1:
        return "the triangulation's boundary winds more than once"
    # locally Delaunay: for the triangle (a, b, c) and the one across (b, a), its apex d is not inside
    rows = []
    for (a, b), t in owner.items():
        if a < b and (b, a) in owner:
            u = owner[(b, a)]
            c = [v for v in S[t].tolist() if v not in (a, b)][0]
            d = [v for v in S[u].tolist() if v not in (a, b)][0]
            rows.append((a, b, c, d))
    if rows:
        R = np.array(rows, dtype=np.int64)
        A, B, C, Dd = (Z[R[:, k]] - Z[R[:, 3]] for k in range(4))
        la, lb, lc = ((M ** 2).sum(axis=1) for M in (A, B, C))
        det = (A[:, 0] * (B[:, 1] * lc - lb * C[:, 1]) - A[:, 1] * (B[:, 0] * lc - lb * C[:, 0])
               + la * (B[:, 0] * C[:, 1] - B[:, 1] * C[:, 0]))
        if any(v > 0 for v in det):
            return "an interior edge is not locally Delaunay (exact in-circle test)"
    return S, loop, Z, L, owner


def global_bound(Q, verified, r2):
    """Prove that no empty circle centred in the hull has squared radius above ``r2`` (an fmpq).

    ``verified`` is :func:`verified_delaunay`'s tuple.  Returns None when
    proven, else a string saying why not (a larger candidate, or the exact
    work over budget).
    """
    S, loop, Z, L, owner = verified
    a, b, c = Z[S[:, 0]], Z[S[:, 1]], Z[S[:, 2]]
    ab2 = ((b - a) ** 2).sum(axis=1)
    bc2 = ((c - b) ** 2).sum(axis=1)
    ca2 = ((a - c) ** 2).sum(axis=1)
    cr = _orient(a, b, c)
    # R² = |ab|²|bc|²|ca|² / (4 cr²) in scaled units; compare with r2 · L²
    P, Qd = int(r2.p), int(r2.q)
    big = [t for t, v in enumerate(ab2 * bc2 * ca2 * Qd - 4 * cr * cr * P * L * L) if v > 0]
    if not big:
        return None
    edges = set()
    for t in big:
        i, j, k = S[t].tolist()
        for e in ((i, j), (j, k), (k, i)):
            edges.add(e if (e[1], e[0]) not in owner or e[0] < e[1] else (e[1], e[0]))
    hull = [(Q[loop[k]], Q[loop[(k + 1) % len(loop)]]) for k in range(len(loop))]
    if len(edges) * len(hull) > CLIP_BUDGET:
        return (f"the exact clipping of {len(edges)} Voronoi edges against {len(hull)} hull edges "
                f"exceeds the budget")
    centres = {}

    def centre(t):
        if t not in centres:
            centres[t] = circumcentre([Q[v] for v in S[t].tolist()])
        return centres[t]

    for (p, q) in edges:
        t = owner[(p, q)]
        x0 = centre(t)
        if (q, p) in owner:
            x1 = centre(owner[(q, p)])
            d = [x1[0] - x0[0], x1[1] - x0[1]]
            s_lo, s_hi = fmpq(0), fmpq(1)
        else:  # a hull edge p → q (interior on the left): the ray goes to the right
            e = [Q[q][0] - Q[p][0], Q[q][1] - Q[p][1]]
            d = [e[1], -e[0]]
            s_lo, s_hi = fmpq(0), None
        empty = False
        for A, B in hull:
            ex, ey = B[0] - A[0], B[1] - A[1]
            g0 = ex * (x0[1] - A[1]) - ey * (x0[0] - A[0])
            gd = ex * d[1] - ey * d[0]
            if gd == 0:
                if g0 < 0:
                    empty = True
                    break
                continue
            s = -g0 / gd
            if gd > 0:
                s_lo = max(s_lo, s)
            else:
                s_hi = s if s_hi is None else min(s_hi, s)
            if s_hi is not None and s_lo > s_hi:
                empty = True
                break
        if empty:
            continue
        if s_hi is None:
            return "a Voronoi ray stays inside the hull (impossible for a bounded hull)"
        for s in (s_lo, s_hi):
            x = [x0[0] + s * d[0], x0[1] + s * d[1]]
            if sq_dist(Q[p], x) > r2:
                return (f"a Voronoi candidate inside the hull (on the edge of points {p + 1} and {q + 1}) "
                        f"is larger than the proven circle")
    return None
