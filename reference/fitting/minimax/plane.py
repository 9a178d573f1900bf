"""Minimum-zone (Chebyshev) plane — flatness — with a global certificate.

The minimum zone of a point set in space is the thinnest slab between two
parallel planes containing every point: the set's *minimum width*.  For a
convex polytope the minimum width is attained in a direction normal to a facet
(the facet on one plane, a vertex on the other: a *face–vertex* pair) or normal
to two non-parallel edges (an *edge–edge* pair), the two being antipodal:
supported by parallel planes on opposite sides (Houle & Toussaint, "Computing
the width of a set", IEEE PAMI 10 (1988) 761–765).

How the answer is proven (exact integers throughout, see
:mod:`reference.fitting.minimax._flat`):

1. scipy's ConvexHull (Qhull, float64) proposes triangles.  They are accepted
   as the boundary of the hull of the proposed vertices H only if (a) every
   point of H lies on the inner side of every triangle's plane (exact
   orientation tests; float64 intervals decide the clear cases, the rest are
   decided in Python integers), and (b) the oriented triangles close up: every
   directed edge occurs once and its reverse once.  A closed surface made of
   pieces of the hull's boundary is the whole boundary, so every facet plane
   and every edge direction of conv(H) is among the triangles'.
2. Candidates: every triangle's normal (its width is the largest depth of H
   below it), and every pair of triangle edges that is antipodal — each edge
   supported, in the direction of their cross product, by the planes of its two
   adjacent triangles (on a convex polytope a locally supporting edge is a
   supporting edge).  Interval arithmetic (:mod:`reference.numerics.fastiv`)
   discards the clear cases; every candidate that could be the minimum is then
   evaluated exactly, its width over all of H recomputed in integers.
3. Every point is checked to lie in the slab.  H consists of data points, so
   the width of conv(H) is at most the data's minimum width; a slab of that
   width containing every point proves equality, whatever the float proposal.
4. A minimum width reached in two different directions means the zone is not
   unique: refused, never decided by luck.

The plane published is the slab's middle plane: ``point`` is the foot of the
frame origin (an exact rational), ``normal`` the unit normal (largest
component positive) and ``zone`` the slab's full width, both enclosed with arb.
"""
from __future__ import annotations

import numpy as np
from flint import arb, fmpq, fmpz

from reference.errors import DegenerateDataError, InputError
from reference.fitting.minimax import _flat
from reference.fitting.minimax.common import ContactSolution
from reference.numerics.fastiv import FIV, fiv

__all__ = ["SOLVERS", "solve_minimum_zone"]


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _crs(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _obj(rows):
    return np.array(rows, dtype=object).reshape(len(rows), 3)


def _fiv_rows(rows) -> FIV:
    return fiv(_obj(rows))


def _dots(NF: FIV, VF: FIV) -> FIV:
    """Interval matrix of n_i · v_j (rows of NF against rows of VF)."""
    out = NF[:, 0][:, None] * VF[:, 0][None, :]
    out = out + NF[:, 1][:, None] * VF[:, 1][None, :]
    return out + NF[:, 2][:, None] * VF[:, 2][None, :]


def _flat_case(ip):
    """None, or (normal, p0) when all points are coplanar; refuses coincident or collinear points."""
    N = ip.N
    p0 = N[0]
    q = next((p for p in N if p != p0), None)
    if q is None:
        raise DegenerateDataError("all points coincide, so they do not determine a plane")
    d = _sub(q, p0)
    nrm = None
    for p in N:
        c = _crs(d, _sub(p, p0))
        if c != (0, 0, 0):
            nrm = c
            break
    if nrm is None:
        raise DegenerateDataError("the points are collinear, so they do not determine a plane")
    if all(_dot(nrm, _sub(p, p0)) == 0 for p in N):
        return nrm, p0
    return None


def _verified_hull(ip):
    """(vertex indices H, oriented triangles) proven to bound conv(H); None if the proposal fails."""
    from scipy.spatial import ConvexHull

    try:
        hull = ConvexHull(ip.floats)
    except Exception:
        return None
    N = ip.N
    H = sorted({int(i) for i in hull.simplices.ravel()})
    tris = [tuple(int(i) for i in t) for t in hull.simplices]
    nrm = []
    for a, b, c in tris:
        n = _crs(_sub(N[b], N[a]), _sub(N[c], N[a]))
        if n == (0, 0, 0):
            return None
        nrm.append(n)
    VF = _fiv_rows([N[i] for i in H])
    NF = _fiv_rows(nrm)
    off = fiv(np.array([_dot(n, N[t[0]]) for n, t in zip(nrm, tris)], dtype=object))
    D = _dots(NF, VF) - off[:, None]             # n_t · (v − a_t) for every triangle t and vertex v
    pos = D.lo > 0
    neg = D.hi < 0
    unsure = ~(pos | neg)
    sign = np.zeros(D.shape, dtype=np.int8)
    sign[pos], sign[neg] = 1, -1
    for t, j in zip(*np.nonzero(unsure)):
        val = _dot(nrm[t], _sub(N[H[j]], N[tris[t][0]]))
        sign[t, j] = (val > 0) - (val < 0)
    oriented = []
    depth_rows = []
    for t in range(len(tris)):
        s = sign[t]
        if np.all(s <= 0):
            oriented.append(tris[t])
        elif np.all(s >= 0):
            a, b, c = tris[t]
            oriented.append((a, c, b))
            nrm[t] = tuple(-x for x in nrm[t])
        else:
            return None
        depth_rows.append(t)
    directed = {}
    for a, b, c in oriented:
        for e in ((a, b), (b, c), (c, a)):
            if e in directed:
                return None
            directed[e] = (a, b, c)
    for (a, b) in directed:
        if (b, a) not in directed:
            return None
    return H, oriented, nrm, directed


def _candidates(ip, H, tris, nrm, directed):
    """Interval widths² of every face–vertex and antipodal edge–edge candidate, with what each is."""
    N = ip.N
    VF = _fiv_rows([N[i] for i in H])
    cands = []   # (lo, hi, kind, data)
    # face–vertex: depth = max over H of −n·(v − a), width² = depth² / |n|²
    NF = _fiv_rows(nrm)
    off = fiv(np.array([_dot(n, N[t[0]]) for n, t in zip(nrm, tris)], dtype=object))
    D = off[:, None] - _dots(NF, VF)
    dlo, dhi = D.lo.max(axis=1), D.hi.max(axis=1)
    depth = FIV(np.maximum(dlo, 0.0), dhi)
    nn = NF[:, 0] * NF[:, 0] + NF[:, 1] * NF[:, 1] + NF[:, 2] * NF[:, 2]
    w2 = depth * depth / nn
    for t in range(len(tris)):
        cands.append((float(w2.lo[t]), float(w2.hi[t]), "face", t))
    # edge–edge: each undirected edge with the third vertices of its two triangles
    edges = []
    for (a, b), tri in directed.items():
        if a < b:
            c1 = next(x for x in tri if x not in (a, b))
            tri2 = directed[(b, a)]
            c2 = next(x for x in tri2 if x not in (a, b))
            edges.append((a, b, c1, c2))
    E = len(edges)
    ends = np.array([e[:2] for e in edges], dtype=np.int64).reshape(E, 2)
    A = _fiv_rows([N[e[0]] for e in edges])
    Dd = _fiv_rows([_sub(N[e[1]], N[e[0]]) for e in edges])
    G1 = _fiv_rows([_sub(N[e[2]], N[e[0]]) for e in edges])
    G2 = _fiv_rows([_sub(N[e[3]], N[e[0]]) for e in edges])
    chunk = max(1, 200000 // max(E, 1))
    for i0 in range(0, E, chunk):
        I = np.arange(i0, min(E, i0 + chunk))
        ii, jj = np.meshgrid(I, np.arange(E), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        keep = ii < jj
        ii, jj = ii[keep], jj[keep]
        if ii.size == 0:
            continue
        d1, d2 = Dd[ii], Dd[jj]
        n0 = d1[:, 1] * d2[:, 2] - d1[:, 2] * d2[:, 1]
        n1 = d1[:, 2] * d2[:, 0] - d1[:, 0] * d2[:, 2]
        n2 = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]

        def dot(g):
            return n0 * g[:, 0] + n1 * g[:, 1] + n2 * g[:, 2]

        t11, t12, t21, t22 = dot(G1[ii]), dot(G2[ii]), dot(G1[jj]), dot(G2[jj])
        # sign +: edge 1 on top (t1* ≤ 0), edge 2 at the bottom (t2* ≥ 0); sign −: the reverse
        def maybe_le0(x):
            return x.lo <= 0

        def maybe_ge0(x):
            return x.hi >= 0

        plus = maybe_le0(t11) & maybe_le0(t12) & maybe_ge0(t21) & maybe_ge0(t22)
        minus = maybe_ge0(t11) & maybe_ge0(t12) & maybe_le0(t21) & maybe_le0(t22)
        # proven antipodal: every test decided with its sign
        sure_plus = (t11.hi <= 0) & (t12.hi <= 0) & (t21.lo >= 0) & (t22.lo >= 0)
        sure_minus = (t11.lo >= 0) & (t12.lo >= 0) & (t21.hi <= 0) & (t22.hi <= 0)
        zero = (n0.lo <= 0) & (n0.hi >= 0) & (n1.lo <= 0) & (n1.hi >= 0) & (n2.lo <= 0) & (n2.hi >= 0)
        # two edges with a common end cannot be antipodal: both supporting planes would pass
        # through that end, so every point would lie in one plane (excluded above)
        shared = ((ends[ii, 0] == ends[jj, 0]) | (ends[ii, 0] == ends[jj, 1])
                  | (ends[ii, 1] == ends[jj, 0]) | (ends[ii, 1] == ends[jj, 1]))
        live = (plus | minus) & ~shared
        gap = A[ii] - A[jj]
        num = dot(gap)
        nn2 = n0 * n0 + n1 * n1 + n2 * n2
        with np.errstate(all="ignore"):
            w2e = (num * num) / nn2
        # the line distance bounds the width in that direction from below; it *is* the width
        # (an upper bound too) only where the pair is proven antipodal
        lo_ = np.where(zero, 0.0, w2e.lo)
        hi_ = np.where((sure_plus | sure_minus) & ~zero, w2e.hi, np.inf)
        for k in np.nonzero(live)[0]:
            cands.append((float(lo_[k]), float(hi_[k]), "edge", (int(ii[k]), int(jj[k]))))
    return cands, edges


def _exact_width(N, H, n):
    vals = [_dot(n, N[i]) for i in H]
    return min(vals), max(vals)


def _parallel(a, b) -> bool:
    return _crs(a, b) == (0, 0, 0)


def _exact_antipodal(N, e1, e2, n) -> bool:
    """Edge e1 supported from above and e2 from below in direction n (or the reverse)."""
    a1, b1, c11, c12 = e1
    a2, b2, c21, c22 = e2
    t = [_dot(n, _sub(N[c11], N[a1])), _dot(n, _sub(N[c12], N[a1])),
         _dot(n, _sub(N[c21], N[a2])), _dot(n, _sub(N[c22], N[a2]))]
    return (t[0] <= 0 and t[1] <= 0 and t[2] >= 0 and t[3] >= 0) or (
        t[0] >= 0 and t[1] >= 0 and t[2] <= 0 and t[3] <= 0)


def _inside_triangle(N, tri, n, p) -> str:
    a, b, c = (N[i] for i in tri)
    s = [_dot(n, _crs(_sub(y, x), _sub(p, x))) for x, y in ((a, b), (b, c), (c, a))]
    if all(v > 0 for v in s) or all(v < 0 for v in s):
        return "inside"
    if all(v >= 0 for v in s) or all(v <= 0 for v in s):
        return "on the boundary of"
    return "outside"


def _crossing(N, e1, e2, n) -> str:
    """Whether the projections of two edges along n cross (exact orientation tests in the plane)."""
    def side(a, b, p):
        v = _dot(n, _crs(_sub(N[b], N[a]), _sub(N[p], N[a])))
        return (v > 0) - (v < 0)

    s1 = side(e1[0], e1[1], e2[0]) * side(e1[0], e1[1], e2[1])
    s2 = side(e2[0], e2[1], e1[0]) * side(e2[0], e2[1], e1[1])
    if s1 < 0 and s2 < 0:
        return "cross"
    return "touch" if s1 <= 0 and s2 <= 0 else "do not meet"


def solve_minimum_zone(points, *, digits: int = 30) -> ContactSolution:
    """The thinnest slab containing every point, certified globally (see the module text)."""
    ip = _flat.integer_points(points, 3, "plane", 3)
    N = ip.N
    flat = _flat_case(ip)
    if flat is not None:
        n, p0 = flat
        lo = hi = _dot(n, p0)
        return _publish(ip, n, lo, hi, digits, tuple(range(len(N))), None,
                        "Global: all points are coplanar (exact orientation tests), so the zone has width 0.")
    hull = _verified_hull(ip)
    if hull is None:
        raise InputError("the convex hull of these points could not be verified exactly (its facets are too "
                         "nearly coplanar for the float64 proposal), so fitref cannot certify their minimum zone")
    H, tris, nrm, directed = hull
    cands, edges = _candidates(ip, H, tris, nrm, directed)
    best_hi = min(c[1] for c in cands)
    close = [c for c in cands if c[0] <= best_hi]
    exact = []   # (width² as fmpq, n, lo, hi, kind, data)
    for lo_, hi_, kind, data in close:
        if kind == "face":
            n = nrm[data]
        else:
            e1, e2 = edges[data[0]], edges[data[1]]
            n = _crs(_sub(N[e1[1]], N[e1[0]]), _sub(N[e2[1]], N[e2[0]]))
            if n == (0, 0, 0) or not _exact_antipodal(N, e1, e2, n):
                continue
        lo, hi = _exact_width(N, H, n)
        exact.append((fmpq((hi - lo) ** 2, _dot(n, n)), n, lo, hi, kind, data))
    w2 = min(x[0] for x in exact)
    winners = [x for x in exact if x[0] == w2]
    _, n, lo, hi, kind, data = winners[0]
    for x in winners[1:]:
        if not _parallel(x[1], n):
            raise DegenerateDataError("the minimum zone is not unique: two different directions give the same "
                                      "smallest width")
    arr = _flat.int_array(N, 3 * 8 * ip.extent ** 3 + 8)
    s = arr @ np.array(n, dtype=arr.dtype)
    if s.min() < lo or s.max() > hi:
        raise InputError("the convex hull of these points could not be verified exactly (a point lies outside "
                         "the float64 proposal's hull), so fitref cannot certify their minimum zone")
    s_list = [int(x) for x in s]
    contacts = tuple(i for i, x in enumerate(s_list) if x == lo or x == hi)
    inner = [min(x - lo, hi - x) for x in s_list if lo < x < hi]
    top = sum(1 for x in s_list if x == hi)
    bottom = sum(1 for x in s_list if x == lo)
    if kind == "face":
        tri = tris[data]
        # the vertex on the other plane: the one deepest below the facet
        far = [i for i in H if _dot(n, N[i]) == lo]
        where = _inside_triangle(N, tri, n, N[far[0]]) if far else "outside"
        pattern = (f"a face–vertex antipodal pair: the hull facet through points {tri[0]}, {tri[1]}, {tri[2]} and "
                   f"the opposite vertex {far[0]}, which projects {where} that triangle")
    else:
        e1, e2 = edges[data[0]], edges[data[1]]
        pattern = (f"an edge–edge antipodal pair: the hull edges {e1[0]}–{e1[1]} and {e2[0]}–{e2[1]}, on opposite "
                   f"planes, whose projections {_crossing(N, e1, e2, n)}")
    cert = (f"Global: the convex hull (Qhull's {len(tris)} triangles on {len(H)} vertices, verified by exact "
            f"orientation tests to close up around every vertex) has its minimum width at {pattern}; "
            f"{bottom} and {top} points lie on the two planes and every point lies in the zone (exact integer test).")
    return _publish(ip, n, lo, hi, digits, contacts, min(inner) if inner else None, cert)


def _publish(ip, n, lo, hi, digits, contacts, margin_num, certificate) -> ContactSolution:
    if _flat.canonical_sign(n) != tuple(n):
        n, lo, hi = _flat.canonical_sign(n), -hi, -lo
    sig = digits + 6
    nn = _dot(n, n)
    with _flat.with_precision(digits):
        mid = fmpq(lo + hi, 2)
        foot = [mid * x / nn for x in n]
        point = _flat.position(ip, foot)
        pub_p = _flat.publish_rational(point, _flat.position_scale(ip, point), sig)
        pub_n = _flat.publish_arb(_flat.unit(n), fmpq(1), sig)
        scale10 = arb(fmpq(10) ** ip.k)
        root = arb(fmpz(nn)).sqrt()
        zone = arb(fmpz(hi - lo)) / root / scale10
        pub_z = _flat.publish_arb([zone], _flat._fmpq_of_arb(zone.mid()) if hi != lo else fmpq(1), sig)
        margin = "0" if margin_num is None else _flat.lower_decimal(arb(fmpz(margin_num)) / root / scale10)
    return ContactSolution(
        feature="plane",
        criterion="minimum_zone",
        parameters={"point": pub_p.text, "normal": pub_n.text, "zone": pub_z.text[0]},
        bounds={"point": pub_p.bound, "normal": pub_n.bound, "zone": pub_z.bound[0]},
        optimality="global",
        contacts=tuple(contacts),
        multipliers=(),
        margin=margin,
        certificate=certificate,
    )


SOLVERS = {"minimum_zone": solve_minimum_zone}
