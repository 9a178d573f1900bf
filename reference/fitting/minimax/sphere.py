"""Spheres by the contact-based criteria, certified in exact arithmetic.

* ``minimum_circumscribed`` — Welzl's algorithm on rationals, with the
  convex problem's optimality conditions proven exactly; global
  (:func:`reference.fitting.minimax.exact.circumscribed`).
* ``minimum_zone`` — two concentric spheres of least radial separation:
  sequential linear programming from several starts, an exchange over the
  near-active points' 1+4, 2+3, 3+2 and 4+1 contact patterns, and the winner's
  optimality conditions proven (:mod:`reference.fitting.minimax.radial`); local.

* ``maximum_inscribed`` — the largest sphere with no point inside it and its
  centre in the points' convex hull.  Its centre is a vertex of the
  nearest-point Voronoi diagram (a Delaunay circumcentre) inside the hull, or
  lies on the hull's boundary (a Voronoi edge crossing a hull facet, a Voronoi
  face crossing a hull edge).  The search evaluates in float64 every
  circumcentre inside the hull, every crossing of a Voronoi edge with a
  facet, and a dense sampling of each hull edge; the best circumcentre is
  proven exactly (empty sphere, four contacts with positive barycentric
  weights: a strict local maximum inside the hull).  When the search's best
  lies on the hull's boundary the fit refuses (that case is not certified).
  Stated ``local``.

References
----------
seed 000_* §1 (the sphere and the orthogonal distance to it); seed 002_* §5.3
(spheres fitted to points).
"""
from __future__ import annotations

import numpy as np
from flint import arb
from scipy.spatial import ConvexHull, Delaunay, QhullError

from ...errors import CertificationError, DegenerateDataError
from ...numerics.arith import arb_precision
from .common import ContactSolution
from .exact import Publisher, circumcentre, circumscribed, inscribed_support, lower_str, q_str, read_points
from .radial import concentric_zone

__all__ = ["SOLVERS", "minimum_circumscribed", "maximum_inscribed", "minimum_zone"]

_COPLANAR = "the points are coplanar, so no sphere is defined"


def minimum_circumscribed(points, *, digits: int = 30) -> ContactSolution:
    """The smallest sphere containing every point (exact, global)."""
    return circumscribed(points, dim=3, feature="sphere", digits=digits)


def minimum_zone(points, *, digits: int = 30, seed: int = 0) -> ContactSolution:
    """The narrowest shell (two concentric spheres) containing every point; a certified strict local minimum."""
    return concentric_zone(points, dim=3, feature="sphere", digits=digits, seed=seed, degenerate=_COPLANAR)


def _nearest(x, c):
    """Float64 distance from each row of ``c`` to its nearest point of ``x`` (in chunks)."""
    out = np.empty(len(c))
    step = max(1, 2_000_000 // max(len(x), 1))
    for lo in range(0, len(c), step):
        d = c[lo:lo + step, None, :] - x[None, :, :]
        out[lo:lo + step] = np.sqrt((d * d).sum(axis=2)).min(axis=1)
    return out


def _search(x):
    """Float64 candidates: (circumcentre values and tetrahedra, best first), the best boundary value."""
    try:
        hull, tri = ConvexHull(x), Delaunay(x)
    except QhullError:
        raise DegenerateDataError(_COPLANAR) from None
    eq = hull.equations
    scale = max(1.0, float(np.max(np.abs(x))))
    tol = 1e-12 * scale
    A = x[tri.simplices]
    M = 2 * (A[:, 1:] - A[:, :1])                               # (m, 3, 3)
    rhs = (A[:, 1:] ** 2).sum(2) - (A[:, :1] ** 2).sum(2)
    det = np.linalg.det(M)
    good = np.abs(det) > 1e-300
    cc = np.full((len(A), 3), np.nan)
    cc[good] = np.linalg.solve(M[good], rhs[good][..., None])[..., 0]
    ok = np.isfinite(cc).all(1)
    inside = ok.copy()
    inside[ok] = ((cc[ok] @ eq[:, :3].T + eq[:, 3]) <= tol).all(1)
    R = np.where(ok, np.sqrt(((cc - A[:, 0]) ** 2).sum(1)), np.nan)
    order = [int(t) for t in np.argsort(-np.where(inside, R, -np.inf)) if inside[t]]
    vertices = [(float(R[t]), tuple(int(v) for v in tri.simplices[t])) for t in order]
    # boundary: Voronoi edges (between adjacent tetrahedra; rays out of hull facets) crossing the hull
    starts, dirs, smax = [], [], []
    for t in range(len(A)):
        if not ok[t]:
            continue
        for j in range(4):
            u = tri.neighbors[t, j]
            if u != -1 and (u < t or not ok[u] or (inside[t] and inside[u])):
                continue
            if u == -1:
                f = [v for k, v in enumerate(tri.simplices[t]) if k != j]
                nrm = np.cross(x[f[1]] - x[f[0]], x[f[2]] - x[f[0]])
                if nrm @ (x[tri.simplices[t, j]] - x[f[0]]) > 0:
                    nrm = -nrm
                starts.append(cc[t]), dirs.append(nrm / np.linalg.norm(nrm) * scale), smax.append(np.inf)
            else:
                starts.append(cc[t]), dirs.append(cc[u] - cc[t]), smax.append(1.0)
    boundary = 0.0
    if starts:
        X0, D, S1 = np.array(starts), np.array(dirs), np.array(smax)
        g0 = X0 @ eq[:, :3].T + eq[:, 3]
        gd = D @ eq[:, :3].T
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -g0 / gd
            s_in = np.maximum(np.where(gd < 0, s, -np.inf).max(1), 0.0)
            s_out = np.minimum(np.where(gd > 0, s, np.inf).min(1), S1)
        live = (s_in <= s_out) & ~((gd == 0) & (g0 > tol)).any(1) & np.isfinite(s_out)
        ends = np.concatenate([X0[live] + s_in[live, None] * D[live], X0[live] + s_out[live, None] * D[live]])
        if len(ends):
            boundary = max(boundary, float(_nearest(x, ends).max()))
    # hull edges, densely sampled (the Voronoi faces crossing them)
    edges = {tuple(sorted((int(f[a]), int(f[b])))) for f in hull.simplices for a, b in ((0, 1), (1, 2), (0, 2))}
    ts = np.linspace(0, 1, 65)[1:-1]
    for lo in range(0, len(edges), 256):
        E = np.array(sorted(edges)[lo:lo + 256])
        P = (x[E[:, 0], None, :] * (1 - ts)[None, :, None] + x[E[:, 1], None, :] * ts[None, :, None]).reshape(-1, 3)
        boundary = max(boundary, float(_nearest(x, P).max()))
    return vertices, boundary


def _prove(pts, tet):
    """Exact certificate of an inscribed sphere through four points: None if it fails."""
    return inscribed_support(pts.q, tet, 10)


def maximum_inscribed(points, *, digits: int = 30) -> ContactSolution:
    """The largest sphere with its centre inside the points' convex hull and no point inside it (local)."""
    pts = read_points(points, 3, 4, "sphere")
    vertices, boundary = _search(pts.x)
    best = None
    for k, (value, tet) in enumerate(vertices[:24]):
        if best is not None and value < best[0] * (1 - 1e-9):
            break
        got = _prove(pts, tet)
        if got is not None and (best is None or got["r2"] > best[1]["r2"]):
            best = (value, got)
    if boundary > (0.0 if best is None else best[0] * (1 + 1e-9)):
        raise CertificationError("the largest empty sphere has its centre on the hull's boundary, "
                                 "which fitref does not certify for spheres")
    if best is None:
        raise CertificationError("no inscribed sphere among the Delaunay circumcentres could be proven optimal")
    got = best[1]
    pub = Publisher(digits, pts.extent)
    centre = [pub.rational(v, position=True) for v in got["c"]]
    radius = pub.sqrt(got["r2"])
    rest = [v for v in got["d2"] if v != got["r2"]]
    margin = "0"
    if rest:
        with arb_precision(pub.bits):
            margin = lower_str(arb(min(rest)).sqrt() - arb(got["r2"]).sqrt())
    on = got["on"]
    positive = [i for i in on if got["lam"][i] > 0]
    warnings = []
    if len(on) > len(positive):
        warnings.append(f"{len(on)} points lie exactly on the inscribed sphere; "
                        f"{len(on) - len(positive)} of them carry multiplier 0")
    return ContactSolution(
        feature="sphere", criterion="maximum_inscribed",
        parameters={"center": [s for s, _ in centre], "radius": radius[0]},
        bounds={"center": [b for _, b in centre], "radius": radius[1]},
        optimality="local", contacts=tuple(on),
        multipliers=tuple(q_str(got["lam"][i]) for i in on),
        margin=margin,
        certificate=(f"exact: no point lies inside the sphere, and the centre is a convex combination with "
                     f"positive weights (exact) of the contacts {positive}, so it lies inside the hull: a strict "
                     f"local maximum; the search compared in float64 every Delaunay circumcentre inside the hull, "
                     f"every crossing of a Voronoi edge with the hull's boundary and a sampling of the hull's "
                     f"edges, and proved the best exactly"),
        warnings=tuple(warnings),
    )


SOLVERS = {
    "minimum_zone": minimum_zone,
    "minimum_circumscribed": minimum_circumscribed,
    "maximum_inscribed": maximum_inscribed,
}
