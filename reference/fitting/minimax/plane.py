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
   orientation tests: float64 with a proven error bound decides the clear
   cases, Python integers the rest), and (b) the oriented triangles close up:
   every directed edge occurs once and its reverse once.  A closed surface made
   of pieces of the hull's boundary is the whole boundary, so every facet plane
   and every edge direction of conv(H) is among the triangles'.
2. Candidates: triangle normals (their width is the largest depth below them)
   and pairs of triangle edges that are antipodal — each edge supported, in the
   direction of their cross product, by the planes of its two adjacent
   triangles (on a convex polytope a locally supporting edge is a supporting
   edge).  They are pruned by a cap (:func:`_cap`): every direction farther
   than an angle θ from ±n_f (a good facet normal) is provably wider than the
   width along n_f, so only the facets with normals in the caps, the edges
   whose normal-cone arcs meet them and the vertices of those edges (with the
   two extreme vertices along ±n_f) can take part; a direction's extreme vertex
   lies in that set because the cap meets its normal cone.  Interval
   arithmetic (:mod:`reference.numerics.fastiv`) discards the clear cases;
   every candidate that could be the minimum is then evaluated exactly, its
   width over all of H recomputed in integers.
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

from fractions import Fraction

from reference.errors import CertificationError, DegenerateDataError, InputError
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
    """Integer rows as intervals: exact floats below 2⁵³ (numpy's int64 path), outward above."""
    big = max((abs(x) for r in rows for x in r), default=0)
    if big < 2**53:
        return fiv(np.array(rows, dtype=np.int64).reshape(len(rows), 3))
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


def _floats(rows) -> np.ndarray:
    """Integer rows as float64 with one power-of-two scale (exact scaling: signs and ratios kept),
    each entry correctly rounded (relative error ≤ 2⁻⁵³)."""
    big = max((abs(x) for r in rows for x in r), default=0)
    shift = max(0, big.bit_length() - 900)
    if shift == 0:
        return np.array(rows, dtype=float).reshape(len(rows), -1)
    return np.array([[float(Fraction(x, 1 << shift)) for x in r] for r in rows], dtype=float).reshape(len(rows), -1)


# |fl(n·v − o) − (n·v − o)| ≤ _REL · (|n|·|v| + |o|) + _ABS for integer n, v, o converted as above:
# a dot product of 3 terms and a subtraction in float64 err by at most γ₄ ≈ 4.4e-16 of that sum
# (Higham, Accuracy and Stability, 2nd ed., §3.1), the conversions by 2⁻⁵³ per factor; 1e-13 is
# more than a hundredfold margin.  _ABS covers underflow after the scaling.
_REL, _ABS = 1e-13, 1e-290


def _verified_hull(ip):
    """(vertex indices H, oriented triangles, normals, directed edges) proven to bound conv(H);
    None if the proposal fails."""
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
    offs = [_dot(n, N[t[0]]) for n, t in zip(nrm, tris)]
    sign = _signs_consistent(N, nrm, offs, H, [set(t) for t in tris])
    oriented = []
    for t in range(len(tris)):
        if sign[t] > 0:
            oriented.append(tris[t])
        elif sign[t] < 0:
            a, b, c = tris[t]
            oriented.append((a, c, b))
            nrm[t] = tuple(-x for x in nrm[t])
        else:
            return None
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


def _signs_consistent(N, nrm, offs, H, tris_of):
    """For each triangle t: +1 if every vertex of H satisfies n_t·v ≤ o_t (exactly), −1 if every
    one satisfies ≥, 0 otherwise.

    n_t·v − o_t is of degree 1 in (n_t, o_t) and in (v, o_t): the rows (n_t, o_t) are scaled by one
    power of two and the vertices by another (signs unchanged, conversions correctly rounded);
    float64 with the error bound _REL·(‖n_t‖₁‖v‖_∞ + |o_t|) + _ABS decides the clear entries,
    Python integers the rest (a triangle's own vertices are on its plane by construction)."""
    big_v = max((abs(x) for i in H for x in N[i]), default=0)
    sv = max(0, big_v.bit_length() - 900)
    big_n = max((abs(x) for r in nrm for x in r), default=0)
    big_o = max((abs(o) for o in offs), default=0)
    sn = max(0, max(big_n.bit_length(), big_o.bit_length() - sv) - 900)

    def conv(x, sh):
        return float(Fraction(x, 1 << sh)) if sh else float(x)

    Vf = np.array([[conv(x, sv) for x in N[i]] for i in H], dtype=float).reshape(len(H), 3)
    Nf = np.array([[conv(x, sn) for x in r] for r in nrm], dtype=float).reshape(len(nrm), 3)
    Of = np.array([conv(o, sn + sv) for o in offs], dtype=float)
    vmax = float(np.abs(Vf).max()) if len(H) else 0.0
    bound = _REL * (np.abs(Nf).sum(axis=1) * vmax + np.abs(Of)) + _ABS
    out = np.zeros(len(nrm), dtype=np.int8)
    H_pos = {v: j for j, v in enumerate(H)}
    chunk = max(1, 2_000_000 // max(len(H), 1))
    for r0 in range(0, len(nrm), chunk):
        sl = slice(r0, min(len(nrm), r0 + chunk))
        diff = Nf[sl] @ Vf.T
        diff -= Of[sl][:, None]
        bd = bound[sl]
        hi, lo = diff.max(axis=1), diff.min(axis=1)
        above, below = hi > bd, lo < -bd
        np.abs(diff, out=diff)
        near_mask = diff <= bd[:, None]
        counts = near_mask.sum(axis=1)
        for k in range(diff.shape[0]):
            t = r0 + k
            if above[k] and below[k]:
                continue                      # both sides: not a supporting plane
            # a triangle's own three vertices are always near; the others are decided exactly
            near = np.nonzero(near_mask[k])[0] if counts[k] > 3 else ()
            vals = [_dot(nrm[t], N[H[j]]) - offs[t] for j in near if H[j] not in tris_of[t]]
            if counts[k] <= 3 and any(not near_mask[k][H_pos[v]] for v in tris_of[t]):
                # an own vertex not near its plane: the float evaluation is off, decide all exactly
                vals = [_dot(nrm[t], N[H[j]]) - offs[t] for j in range(len(H))]
            up = above[k] or any(v > 0 for v in vals)
            down = below[k] or any(v < 0 for v in vals)
            out[t] = 0 if (up and down) else (-1 if up else 1)
    return out


def _angle(a, b):
    """Angles between unit rows a and unit vector(s) b (atan2: accurate near 0)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _arc_distance(Na, Nb, c):
    """Angular distance from the unit vector c to the great-circle arcs [Na, Nb] (rows, < π)."""
    g = np.cross(Na, Nb)
    gn = np.linalg.norm(g, axis=1)
    end = np.minimum(_angle(Na, c), _angle(Nb, c))
    out = end.copy()
    ok = gn > 1e-15
    gh = g[ok] / gn[ok][:, None]
    cg = gh @ c
    cp = c[None, :] - cg[:, None] * gh
    inside = (np.sum(np.cross(Na[ok], cp) * gh, axis=1) >= 0) & (np.sum(np.cross(cp, Nb[ok]) * gh, axis=1) >= 0)
    mid = np.arcsin(np.minimum(1.0, np.abs(cg)))
    out[ok] = np.where(inside, np.minimum(mid, end[ok]), end[ok])
    return out


def _unit_rows(rows):
    f = _floats(rows)
    return f / np.linalg.norm(f, axis=1)[:, None]


def _cap(ip, H, nrm, tris):
    """A float direction n_f near the optimum and a cone angle θ outside which (around ±n_f) every
    direction is wider than a proven upper bound of the minimum width, with its proof quantities.

    n_f is the best (in float64) of the 256 facet normals nearest H's principal normal.  The width along n_f, W, is an
    upper bound of the minimum width w*.  For a unit n at angle θ from n_f (θ ≤ π/2), with m the
    unit in-plane direction of its tilt and p, q the points of H extreme along ±m,
    width(n) ≥ n·(p − q) ≥ sin θ · E − W, where E ≤ m·(p − q) is the smallest extent of H's
    projection onto the plane ⟂ n_f (its 2D minimum width).  So width(n) > W ≥ w* once
    sin θ > 2W/E.  E and W are float64 values; θ is taken with a factor 2 of slack on E and on θ,
    far beyond their rounding (relative ~1e-15), and 1e-12 of the extent added to W."""
    N = ip.N
    Vf = _floats([N[i] for i in H])
    Vf = Vf - Vf.mean(axis=0)
    U = _unit_rows(nrm)
    # the facets nearest (±) the principal normal of H: any of them gives a valid cap, a good one a small one
    n_pca = np.linalg.svd(Vf, full_matrices=False)[2][-1]
    near = np.argsort(-np.abs(U @ n_pca))[:256]
    P = U[near] @ Vf.T
    w = P.max(axis=1) - P.min(axis=1)
    k = int(np.argmin(w))
    best_t, best_w = int(near[k]), float(w[k])
    nf = U[best_t]
    basis = np.linalg.svd(nf[None, :])[2][1:]
    proj = Vf @ basis.T
    try:
        from scipy.spatial import ConvexHull

        hv = proj[ConvexHull(proj).vertices]
    except Exception:
        return nf, np.pi, best_t
    E = np.inf
    for i in range(len(hv)):
        e = hv[(i + 1) % len(hv)] - hv[i]
        ne = np.linalg.norm(e)
        if ne == 0:
            continue
        d = np.abs((hv - hv[i]) @ np.array([-e[1], e[0]]) / ne)
        E = min(E, float(d.max()))
    if not np.isfinite(E) or E <= 0:
        return nf, np.pi, best_t
    # float64 slack: relative (a factor 2 on E) and absolute (1e-12 of the extent on W, which rounding
    # of coordinates near the extent could otherwise swamp when the points are nearly coplanar)
    slack = 1e-12 * float(np.abs(Vf).max())
    ratio = 2 * (best_w + slack) / (0.5 * E - slack) if 0.5 * E > slack else 1.0
    theta = np.pi if ratio >= 1 else 2 * float(np.arcsin(ratio)) + 1e-9
    return nf, theta, best_t


def _edges_of(directed):
    """Each undirected edge once: (a, b, c1, c2, t1, t2) with c the third vertex and t the
    triangle on either side."""
    edges = []
    for (a, b), tri in directed.items():
        if a < b:
            tri2 = directed[(b, a)]
            c1 = next(x for x in tri if x not in (a, b))
            c2 = next(x for x in tri2 if x not in (a, b))
            edges.append((a, b, c1, c2, tri, tri2))
    return edges


def _candidates(ip, H, tris, nrm, directed):
    """Interval widths² of the face–vertex and antipodal edge–edge candidates that can be the
    minimum, with what each is (the pruning of :func:`_cap`, see the module text)."""
    N = ip.N
    edges = _edges_of(directed)
    tri_index = {t: k for k, t in enumerate(tris)}
    U = _unit_rows(nrm)
    nf, theta, _ = _cap(ip, H, nrm, tris)
    if theta >= 1.0:
        face_top = face_bot = np.ones(len(tris), dtype=bool)
        edge_top = edge_bot = np.ones(len(edges), dtype=bool)
        v_top = v_bot = list(H)
    else:
        face_top = _angle(U, nf) <= theta
        face_bot = _angle(U, -nf) <= theta
        Na = U[[tri_index[e[4]] for e in edges]]
        Nb = U[[tri_index[e[5]] for e in edges]]
        edge_top = _arc_distance(Na, Nb, nf) <= theta
        edge_bot = _arc_distance(Na, Nb, -nf) <= theta
        Vf = _floats([N[i] for i in H])
        proj = Vf @ nf
        # the vertices that can be extreme in a direction of either cap: the ends of the
        # relevant edges, and the extreme vertex along ±n_f (a cap inside one vertex's normal cone)
        v_top = {H[int(np.argmax(proj))]} | {x for e, k in zip(edges, edge_top) if k for x in e[:2]}
        v_bot = {H[int(np.argmin(proj))]} | {x for e, k in zip(edges, edge_bot) if k for x in e[:2]}
        v_top, v_bot = sorted(v_top), sorted(v_bot)
    cands = []   # (lo, hi, kind, data)
    # face–vertex: depth = max over the opposite cap's vertices of −n·(v − a), width² = depth² / |n|²
    for flags, verts in ((face_top & ~face_bot, v_bot), (face_bot & ~face_top, v_top),
                         (face_top & face_bot, sorted(set(v_top) | set(v_bot)))):
        idx = np.nonzero(flags)[0]
        if idx.size == 0:
            continue
        VF = _fiv_rows([N[i] for i in verts])
        chunk = max(1, 500_000 // max(len(verts), 1))
        for r0 in range(0, idx.size, chunk):
            ids = idx[r0:r0 + chunk]
            NF = _fiv_rows([nrm[t] for t in ids])
            off = fiv(np.array([_dot(nrm[t], N[tris[t][0]]) for t in ids], dtype=object))
            D = off[:, None] - _dots(NF, VF)
            depth = FIV(np.maximum(D.lo.max(axis=1), 0.0), D.hi.max(axis=1))
            nn = NF[:, 0] * NF[:, 0] + NF[:, 1] * NF[:, 1] + NF[:, 2] * NF[:, 2]
            w2 = depth * depth / nn
            for k, t in enumerate(ids):
                cands.append((float(w2.lo[k]), float(w2.hi[k]), "face", int(t)))
    # edge–edge: a top-cap edge against a bottom-cap edge, both orientations tested
    T, B = np.nonzero(edge_top)[0], np.nonzero(edge_bot)[0]
    if T.size and B.size:
        ends = np.array([e[:2] for e in edges], dtype=np.int64).reshape(len(edges), 2)
        A = _fiv_rows([N[e[0]] for e in edges])
        Dd = _fiv_rows([_sub(N[e[1]], N[e[0]]) for e in edges])
        G1 = _fiv_rows([_sub(N[e[2]], N[e[0]]) for e in edges])
        G2 = _fiv_rows([_sub(N[e[3]], N[e[0]]) for e in edges])
        chunk = max(1, 200_000 // B.size)
        for i0 in range(0, T.size, chunk):
            ii, jj = np.meshgrid(T[i0:i0 + chunk], B, indexing="ij")
            ii, jj = ii.ravel(), jj.ravel()
            keep = ii != jj
            ii, jj = ii[keep], jj[keep]
            if ii.size == 0:
                continue
            cands.extend(_edge_pairs(ii, jj, ends, A, Dd, G1, G2))
    return cands, edges


def _edge_pairs(ii, jj, ends, A, Dd, G1, G2):
    """Interval candidates for the edge pairs (ii, jj) that may be antipodal."""
    d1, d2 = Dd[ii], Dd[jj]
    n0 = d1[:, 1] * d2[:, 2] - d1[:, 2] * d2[:, 1]
    n1 = d1[:, 2] * d2[:, 0] - d1[:, 0] * d2[:, 2]
    n2 = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]

    def dot(g):
        return n0 * g[:, 0] + n1 * g[:, 1] + n2 * g[:, 2]

    t11, t12, t21, t22 = dot(G1[ii]), dot(G2[ii]), dot(G1[jj]), dot(G2[jj])
    # sign +: edge 1 on top (t1* ≤ 0), edge 2 at the bottom (t2* ≥ 0); sign −: the reverse
    plus = (t11.lo <= 0) & (t12.lo <= 0) & (t21.hi >= 0) & (t22.hi >= 0)
    minus = (t11.hi >= 0) & (t12.hi >= 0) & (t21.lo <= 0) & (t22.lo <= 0)
    sure = ((t11.hi <= 0) & (t12.hi <= 0) & (t21.lo >= 0) & (t22.lo >= 0)) | (
        (t11.lo >= 0) & (t12.lo >= 0) & (t21.hi <= 0) & (t22.hi <= 0))
    zero = (n0.lo <= 0) & (n0.hi >= 0) & (n1.lo <= 0) & (n1.hi >= 0) & (n2.lo <= 0) & (n2.hi >= 0)
    # two edges with a common end cannot be antipodal: both supporting planes would pass
    # through that end, so every point would lie in one plane (excluded before)
    shared = ((ends[ii, 0] == ends[jj, 0]) | (ends[ii, 0] == ends[jj, 1])
              | (ends[ii, 1] == ends[jj, 0]) | (ends[ii, 1] == ends[jj, 1]))
    live = (plus | minus) & ~shared
    num = dot(A[ii] - A[jj])
    nn2 = n0 * n0 + n1 * n1 + n2 * n2
    with np.errstate(all="ignore"):
        w2e = (num * num) / nn2
    # the line distance bounds the width in that direction from below; it *is* the width
    # (an upper bound too) only where the pair is proven antipodal
    lo_ = np.where(zero, 0.0, w2e.lo)
    hi_ = np.where(sure & ~zero, w2e.hi, np.inf)
    return [(float(lo_[k]), float(hi_[k]), "edge", (int(ii[k]), int(jj[k]))) for k in np.nonzero(live)[0]]


def _exact_width(N, H, n):
    vals = [_dot(n, N[i]) for i in H]
    return min(vals), max(vals)


def _parallel(a, b) -> bool:
    return _crs(a, b) == (0, 0, 0)


def _exact_antipodal(N, e1, e2, n) -> bool:
    """Edge e1 supported from above and e2 from below in direction n (or the reverse)."""
    a1, b1, c11, c12 = e1[:4]
    a2, b2, c21, c22 = e2[:4]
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
                        "exact: all points are coplanar (exact orientation tests), so the zone has width 0.")
    hull = _verified_hull(ip)
    if hull is None:
        raise CertificationError("the convex hull of these points could not be verified exactly (its facets are too "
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
        raise CertificationError("the convex hull of these points could not be verified exactly (a point lies outside "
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
    cert = (f"exact: the convex hull (Qhull's {len(tris)} triangles on {len(H)} vertices, verified by exact "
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
        pub_z = _flat.publish_arb([zone], _flat.fmpq_of_arb(zone.mid()) if hi != lo else fmpq(1), sig)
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
