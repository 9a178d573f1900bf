"""Circles in the plane by the contact-based criteria, certified in exact arithmetic.

Every centre that contacts determine is rational (the intersection of
bisectors, :mod:`reference.fitting.minimax.exact`), so feasibility — every
point inside the zone, on the allowed side of the circle — is decided exactly
on the rational squared distances, and the multipliers of the optimality
conditions are exact rationals (inscribed, circumscribed) or Arb balls
(minimum zone, where the two radii enter through their square roots).

* ``minimum_circumscribed`` — Welzl's algorithm on rationals; global.
* ``maximum_inscribed`` — the centre inside the points' convex hull,
  maximising the distance to the nearest point: the optimum is a vertex of the
  nearest-point Voronoi diagram (a Delaunay circumcentre) or a crossing of a
  Voronoi edge with the hull's boundary.  Delaunay in float64 proposes every
  such candidate; the best is proven exactly (empty circle, the centre inside
  the hull, positive multipliers: a strict local maximum), and then global:
  :mod:`._delaunay2d` verifies the triangulation exactly and bounds every
  Voronoi candidate by the proven radius (``local`` with a warning if not).
* ``minimum_zone`` — two concentric circles of least radial separation:
  sequential linear programming (``scipy.optimize.linprog``) from several
  starts, an exchange over the near-active points' 2+2, 3+1 and 1+3 contact
  patterns, and the winner's conditions proven (interlaced contacts appear
  as positive multipliers; four independent active constraints with positive
  multipliers make it a strict local minimum), and then global:
  :mod:`._annulus2d` shows that no centre in the plane gives a narrower zone
  (the far region by the points' minimum width, a ball about the centre by
  the contacts' slopes, branch and bound between; ``local`` with a warning
  when it cannot).

References
----------
seed 002_* §5.1 (the circle, its centre and radius); seed 000_* §1 (distances
to a sphere, here its 2D section).
"""
from __future__ import annotations

import numpy as np
from flint import arb, fmpq, fmpq_mat
from scipy.spatial import ConvexHull, Delaunay, QhullError

from ...errors import CertificationError, DegenerateDataError
from ...numerics.arith import arb_precision
from .common import ContactSolution
from ._annulus2d import global_certificate
from ._delaunay2d import global_bound, verified_delaunay
from .exact import Publisher, circumcentre, circumscribed, inscribed_support, lower_str, q_str, read_points, sq_dist
from .radial import concentric_zone

__all__ = ["SOLVERS", "minimum_circumscribed", "maximum_inscribed", "minimum_zone"]

_COLLINEAR = "the points are collinear, so no circle is defined"


def minimum_circumscribed(points, *, digits: int = 30) -> ContactSolution:
    """The smallest circle containing every point (exact, global)."""
    return circumscribed(points, dim=2, feature="circle2d", digits=digits)


# --------------------------------------------------------------------------- inscribed

def _hull(x):
    try:
        return ConvexHull(x), Delaunay(x)
    except QhullError:
        raise DegenerateDataError(_COLLINEAR) from None


def _inscribed_candidates(x, hull, tri):
    """Float64 candidates (value, kind, data), best first.

    kind "vertex": data = the Delaunay triangle's vertex indices;
    kind "edge": data = (p, q, hull facet index), the crossing of p and q's
    Voronoi edge with that facet.
    """
    eq = hull.equations                 # n·x + off ≤ 0 inside
    tol = 1e-12 * max(1.0, float(np.max(np.abs(x))))
    A = x[tri.simplices]
    a, b, c = A[:, 0], A[:, 1], A[:, 2]
    ba, ca = b - a, c - a
    d = 2 * (ba[:, 0] * ca[:, 1] - ba[:, 1] * ca[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (ca[:, 1] * (ba ** 2).sum(1) - ba[:, 1] * (ca ** 2).sum(1)) / d
        uy = (ba[:, 0] * (ca ** 2).sum(1) - ca[:, 0] * (ba ** 2).sum(1)) / d
    cc = a + np.column_stack([ux, uy])
    ok = np.isfinite(cc).all(1)
    inside = ok & ((cc @ eq[:, :2].T + eq[:, 2]) <= tol).all(1)
    out = [(float(np.hypot(*(cc[t] - a[t]))), "vertex", tuple(int(v) for v in tri.simplices[t]))
           for t in np.nonzero(inside)[0]]
    # Voronoi edges (dual to Delaunay edges) that cross the hull's boundary
    segs = []
    for t in range(len(tri.simplices)):
        for j in range(3):
            nb = tri.neighbors[t, j]
            if nb != -1 and nb < t:
                continue
            p, q = [int(v) for k, v in enumerate(tri.simplices[t]) if k != j]
            if not ok[t]:
                continue
            if nb == -1:
                e = x[q] - x[p]
                nrm = np.array([e[1], -e[0]])
                if nrm @ (x[tri.simplices[t, j]] - x[p]) > 0:
                    nrm = -nrm
                segs.append((cc[t], nrm / np.linalg.norm(nrm), np.inf, p, q))
            elif ok[nb] and not (inside[t] and inside[nb]):
                segs.append((cc[t], cc[nb] - cc[t], 1.0, p, q))
    if segs:
        X0 = np.array([s[0] for s in segs])
        D = np.array([s[1] for s in segs])
        smax = np.array([s[2] for s in segs])
        chunk = max(1, 4_000_000 // max(len(eq), 1))
        for lo in range(0, len(segs), chunk):
            sl = slice(lo, lo + chunk)
            g0 = X0[sl] @ eq[:, :2].T + eq[:, 2]      # (m, h)
            gd = D[sl] @ eq[:, :2].T
            with np.errstate(divide="ignore", invalid="ignore"):
                s = -g0 / gd
            s_in = np.where(gd < 0, s, -np.inf).max(1)
            s_out = np.where(gd > 0, s, np.inf).min(1)
            f_in = np.where(gd < 0, s, -np.inf).argmax(1)
            f_out = np.where(gd > 0, s, np.inf).argmin(1)
            parallel_out = ((gd == 0) & (g0 > tol)).any(1)
            for k in range(len(s_in)):
                i = lo + k
                lo_s, hi_s = max(s_in[k], 0.0), min(s_out[k], smax[i])
                if parallel_out[k] or lo_s > hi_s:
                    continue
                p, q = segs[i][3], segs[i][4]
                for sv, face, real in ((s_in[k], f_in[k], s_in[k] > 0), (s_out[k], f_out[k], s_out[k] < smax[i])):
                    if real and np.isfinite(sv):
                        pt = X0[i] + sv * D[i]
                        out.append((float(np.hypot(*(pt - x[p]))), "edge", (p, q, int(face))))
    out.sort(key=lambda t: -t[0])
    return out


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _prove_vertex(pts, tri_idx):
    """Exact certificate of an inscribed circle through three points: None if it fails."""
    got = inscribed_support(pts.q, tri_idx, 12)
    return None if got is None else {**got, "face": None}


def _prove_edge(pts, hull, p, q, face):
    """Exact certificate of an inscribed circle touching p and q with its centre on a hull edge."""
    Q = pts.q
    a, b = [int(v) for v in hull.simplices[face]]
    A, B = Q[a], Q[b]
    sides = [_cross(A, B, P) for P in Q]
    if all(s <= 0 for s in sides):
        sign = -1
    elif all(s >= 0 for s in sides):
        sign = 1
    else:
        return None                       # not a hull edge in exact arithmetic
    # c on the line AB and equidistant from p and q: a 2×2 rational system
    P, R = Q[p], Q[q]
    e = [B[0] - A[0], B[1] - A[1]]
    M = fmpq_mat(2, 2, [2 * (R[0] - P[0]), 2 * (R[1] - P[1]), -e[1], e[0]])
    rhs = fmpq_mat(2, 1, [R[0] ** 2 + R[1] ** 2 - P[0] ** 2 - P[1] ** 2, -e[1] * A[0] + e[0] * A[1]])
    try:
        s = M.solve(rhs)
    except ZeroDivisionError:
        return None
    c = [s[0, 0], s[1, 0]]
    t = ((c[0] - A[0]) * e[0] + (c[1] - A[1]) * e[1]) / (e[0] ** 2 + e[1] ** 2)
    if not 0 < t < 1:
        return None
    r2 = sq_dist(P, c)
    d2 = [sq_dist(x, c) for x in Q]
    if any(v < r2 for v in d2):
        return None
    on = [i for i in range(pts.n) if d2[i] == r2]
    # the outward normal: the side the points are not on
    nrm = [e[1], -e[0]] if sign == 1 else [-e[1], e[0]]
    # μ_p (c − p) + μ_q (c − q) = ν' n,  μ_p + μ_q = 1
    K = fmpq_mat(3, 3, [c[0] - P[0], c[0] - R[0], -nrm[0], c[1] - P[1], c[1] - R[1], -nrm[1], 1, 1, 0])
    try:
        m = K.solve(fmpq_mat(3, 1, [0, 0, 1]))
    except ZeroDivisionError:
        return None
    mu = [m[0, 0], m[1, 0], m[2, 0]]
    if not all(v > 0 for v in mu):
        return None
    lam = {i: fmpq(0) for i in on}
    lam[p], lam[q] = mu[0], mu[1]
    return {"c": c, "r2": r2, "d2": d2, "on": on, "lam": lam, "face": (a, b), "nu": mu[2]}


def maximum_inscribed(points, *, digits: int = 30) -> ContactSolution:
    """The largest circle with its centre inside the points' convex hull and no point inside it."""
    pts = read_points(points, 2, 3, "circle")
    hull, tri = _hull(pts.x)
    cands = _inscribed_candidates(pts.x, hull, tri)
    best = None
    tried = 0
    for value, kind, data in cands:
        if best is not None and value < best[0] * (1 - 1e-9):
            break
        if tried >= 24:
            break
        tried += 1
        got = _prove_vertex(pts, data) if kind == "vertex" else _prove_edge(pts, hull, *data)
        if got is not None and (best is None or got["r2"] > best[1]["r2"]):
            best = (value, got)
    if best is None:
        raise CertificationError("no inscribed circle among the Voronoi candidates could be proven optimal")
    got = best[1]
    pub = Publisher(digits, pts.extent)
    centre = [pub.rational(v, position=True) for v in got["c"]]
    radius = pub.sqrt(got["r2"])
    rest = [v for i, v in enumerate(got["d2"]) if v != got["r2"]]
    margin = "0"
    if rest:
        with arb_precision(pub.bits):
            margin = lower_str(arb(min(rest)).sqrt() - arb(got["r2"]).sqrt())
    on = got["on"]
    positive = [i for i in on if got["lam"][i] > 0]
    if got["face"] is None:
        how = (f"the centre is a convex combination with positive weights (exact) of the contacts {positive}, "
               f"so it lies inside the hull")
    else:
        how = (f"the centre lies strictly inside the hull edge {list(got['face'])} (proven exactly a hull edge), "
               f"and the contacts {positive} and that edge carry positive multipliers (exact)")
    warnings = []
    if len(on) > len(positive):
        warnings.append(f"{len(on)} points lie exactly on the inscribed circle; "
                        f"{len(on) - len(positive)} of them carry multiplier 0")
    verified = verified_delaunay(pts.q, tri)
    failure = verified if isinstance(verified, str) else global_bound(pts.q, verified, got["r2"])
    if failure is None:
        optimality = "global"
        search = ("global: the Delaunay triangulation was verified exactly (positive triangles tiling the hull, "
                  "every interior edge locally Delaunay by the exact in-circle test), and no Voronoi vertex "
                  "inside the hull nor crossing of a Voronoi edge with its boundary gives a larger empty circle "
                  "(exact comparison of squared radii)")
    else:
        optimality = "local"
        search = ("a strict local maximum; the search compared every Voronoi candidate (Delaunay circumcentres "
                  "inside the hull and Voronoi edges crossing its boundary) in float64 and proved the best exactly")
        warnings.append(f"the global certificate failed ({failure}); the result is certified local only")
    return ContactSolution(
        feature="circle2d", criterion="maximum_inscribed",
        parameters={"center": [s for s, _ in centre], "radius": radius[0]},
        bounds={"center": [b for _, b in centre], "radius": radius[1]},
        optimality=optimality, contacts=tuple(on),
        multipliers=tuple(q_str(got["lam"][i]) for i in on),
        margin=margin,
        certificate=f"exact: no point lies inside the circle, {how}; {search}",
        warnings=tuple(warnings),
    )


# --------------------------------------------------------------------------- minimum zone

def minimum_zone(points, *, digits: int = 30, seed: int = 0) -> ContactSolution:
    """The narrowest annulus (two concentric circles) containing every point: a certified strict local minimum,
    global when :mod:`._annulus2d` proves that no centre in the plane does better."""
    return concentric_zone(points, dim=2, feature="circle2d", digits=digits, seed=seed, degenerate=_COLLINEAR,
                           global_proof=global_certificate)


SOLVERS = {
    "minimum_zone": minimum_zone,
    "minimum_circumscribed": minimum_circumscribed,
    "maximum_inscribed": maximum_inscribed,
}
