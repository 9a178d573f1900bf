"""A global certificate for the minimum-zone circle: no centre in the plane gives a narrower annulus.

The problem: F(c) = max_i |x_i − c| − min_i |x_i − c| over centres c.  The
contact solver (:mod:`.radial`) proves a strict local minimum c* with the
exact rational centre of four contacts, zone w* = R − r (R, r the outer and
inner radii, R² and r² rational) and positive multipliers.  Here
F(c) ≥ w* is proven for *every* c, in three parts whose union is the plane.
Coordinates are taken about c*: y_i = x_i − c*, h = c − c*, so |y_i| ≤ R.

1. **The far region.**  For |h| = ρ > R and û = h/ρ, with t_i = ρ − y_i·û > 0,
   |y_i − h|² = t_i² + |y_i⊥|² (y_i⊥ the part of y_i across û), hence
   0 ≤ |y_i − h| − t_i = |y_i⊥|² / (|y_i − h| + t_i) ≤ R² / (2(ρ − R)).
   So max_i |y_i − h| ≥ ρ − min_i y_i·û and
   min_i |y_i − h| ≤ ρ − max_i y_i·û + R²/(2(ρ − R)), and
   F(c) ≥ W(û) − R²/(2(ρ − R)) ≥ W_min − R²/(2(ρ − R)), with W(û) the width
   of the points across û and W_min their minimum width.  When W_min > w*,
   every centre with ρ > ρ_far = R + R²/(2(W_min − w*)) gives F > w*.
   W_min is bounded below exactly: a strictly convex polygon of data points
   (scipy's hull verified by exact orientation tests, else the exact
   monotone chain of :mod:`.line2d`) and rotating calipers over it in
   integers; the width of a subset never exceeds the set's.  If
   W_min ≤ w* the points are as straight as they are round and no bound of
   this kind exists: the certificate fails and says so.

2. **Around c*.**  For an outer contact a and an inner contact b of the
   proven pattern, g_ab(c) = |x_a − c| − |x_b − c| ≤ F(c) and g_ab(c*) = w*.
   Its gradient at c* is G_ab = y_b/r − y_a/R.  The multipliers (α_a, β_b > 0,
   Σα = Σβ = 1, Σ α_a y_a/R = Σ β_b y_b/r) give Σ α_a β_b G_ab = 0 with
   positive weights, so the G_ab positively span the plane and
   κ = min_{|u|=1} max_ab G_ab·u > 0 (spanning is checked: a cross product
   of two G's proven nonzero).  κ is computed in Arb: on each arc of
   directions where one G_k·u = |G_k| cos(θ − φ_k) is the largest it is
   positive, hence strictly concave in θ, so the least value of the maximum
   is where two are equal, at a unit normal of some G_k − G_l.  The Hessian
   of |x − c| is (I − vvᵀ)/|x − c| (positive semidefinite, norm 1/|x − c|),
   so for |h| ≤ ρ₀ < r the Hessian of g_ab has norm at most
   max(1/(R − ρ₀), 1/(r − ρ₀)) = 1/(r − ρ₀) (the difference of two positive
   semidefinite matrices has norm at most the larger of theirs).  Taylor's
   theorem: F(c) − w* ≥ max_ab g_ab(c) − w* ≥ κ|h| − |h|²/(2(r − ρ₀)), which
   is ≥ 0 for |h| ≤ ρ₀ whenever ρ₀(1 + 2κ) ≤ 2κr; ρ₀ is taken at 0.9 of
   that limit.

3. **Between them, branch and bound.**  The square of half-side ρ_far about
   c* is cut into boxes; a box entirely outside the far radius or inside ρ₀
   is done, any other box B (midpoint m, half-side s, half-diagonal δ) is
   excluded when a lower bound of F over B exceeds w*, else cut in four.
   With a the farthest point from m (a hull vertex: only those can be
   farthest, and any subset gives a lower bound of the maximum) and b the
   nearest (a KD-tree's answer: any point gives an upper bound of the
   minimum), F ≥ g_ab on B and two bounds hold:
   * Lipschitz: g_ab(c) ≥ g_ab(m) − 2δ (each distance is 1-Lipschitz);
   * second order: g_ab(c) ≥ g_ab(m) − s(|∂₁g| + |∂₂g|) − M δ²/2 with the
     gradient at m and M = max(1/(d_a(m) − δ), 1/(d_b(m) − δ)) bounding the
     Hessian's norm over B (as in part 2), used when both denominators are
     positive.  This one is sharp far away, where u_a and u_b nearly agree.
   A box midpoint whose float64 F is below w* by more than the rounding
   margin shows a better centre: the certificate fails at once.  A box that stays undecided when it has shrunk to 10⁻⁹ of the region, or
   more boxes than the budget, make the certificate fail: a second centre as
   good as c* (a tie, or another local minimum within rounding of w*) is
   never certified global by luck.

Rounding.  The y_i are the exact rationals x_i − c* rounded once to float64
(error ≤ 2⁻⁵²R per point), so F computed on them differs from the exact F by
at most 2·2⁻⁵²R (F is 1-Lipschitz in every point).  Every distance is
computed from float64 box coordinates (exact numbers: the boxes are whatever
those floats describe) with relative error below 4u (u = 2⁻⁵³), so below 4uS
with S = R + √2·ρ_far bounding every distance; the bounds above add a few
such errors and terms rounded up by factors 1 + 10⁻¹².  A box is excluded
only if its float64 bound exceeds w*'s upper bound (from its Arb ball) by
2·2⁻⁵²R + 64uS, more than all those errors together.  R, r, w* and κ come
from Arb balls as outward-rounded floats.  No float64 comparison without
that margin decides anything.

References
----------
seed 002_* §5.1 (the circle, its centre and radius); the far-region bound
uses the minimum width of the points, computed as in :mod:`.line2d`.
"""
from __future__ import annotations

import math

import numpy as np
from flint import arb
from scipy.spatial import ConvexHull, QhullError, cKDTree

from ...numerics.arith import arb_precision
from . import line2d
from ._delaunay2d import scaled_integers

__all__ = ["global_certificate", "minimum_width_lower", "BOX_BUDGET"]

BOX_BUDGET = 400_000        # boxes the branch and bound may evaluate
_U = 2.0 ** -53
_SHRINK = 1e-9              # the smallest box, relative to the region, before the proof gives up


def _down(v: float) -> float:
    return float(np.nextafter(np.nextafter(v, -np.inf), -np.inf))


def _up(v: float) -> float:
    return float(np.nextafter(np.nextafter(v, np.inf), np.inf))


def _lo(a) -> float:
    """A float64 lower bound of an Arb ball."""
    return _down(float(a.lower()))


def _hi(a) -> float:
    return _up(float(a.upper()))


def minimum_width_lower(Q) -> float | None:
    """A float64 lower bound of the rational points' minimum width, or None if they are collinear.

    Exact: a strictly convex polygon of data points (Qhull's proposal checked by
    exact orientation tests, else the exact monotone chain) and its minimum
    width by rotating calipers in integers; a subset's width never exceeds the
    set's, so the value bounds the data's from below.
    """
    Z, L = scaled_integers(Q)
    N = [tuple(int(v) for v in row) for row in Z.tolist()]
    cycle = None
    try:
        hull = ConvexHull(np.array([[float(v) for v in p] for p in N]))
        prop = [int(i) for i in hull.vertices]
        if line2d.strictly_convex(N, prop):
            cycle = prop
    except (QhullError, ValueError):
        cycle = None
    if cycle is None:
        cycle = line2d.exact_hull(N)
        if len(cycle) < 3 or not line2d.strictly_convex(N, cycle):
            return None
    cand = line2d.calipers(N, cycle)
    with arb_precision(128):
        low = min(float((arb(int(f)) / arb(int(e)).sqrt()).lower()) for f, e, _, _ in cand)
    return _down(low / L) if low > 0 else 0.0


def _kappa(Yq, R, r, outer, inner):
    """A float64 lower bound of κ = min_u max_ab G_ab·u (part 2 of the module text), all in Arb; 0 if unproven.

    h(u) = max_k G_k·u is positive everywhere when the G_k span the plane and
    a positive combination of them vanishes (the multipliers' identity; the
    caller has proven the multipliers positive).  Then on each arc of
    directions where one G_k is the maximum, G_k·u = |G_k| cos(θ − φ_k) is
    positive and so strictly concave in θ: its least value is at an end of
    the arc, a direction where two of them are equal, u ⟂ G_k − G_l.  So κ is
    the least h over the two unit normals of every difference G_k − G_l.
    """
    G = [[arb(Yq[b][k]) / r - arb(Yq[a][k]) / R for k in range(2)] for a in outer for b in inner]
    if not any(abs(g[0] * h[1] - g[1] * h[0]) > 0 for g in G for h in G):
        return 0.0                     # not proven to span the plane
    best = None
    for k in range(len(G)):
        for j in range(k + 1, len(G)):
            e = [G[k][0] - G[j][0], G[k][1] - G[j][1]]
            n2 = e[0] * e[0] + e[1] * e[1]
            if not n2 > 0:
                if e[0] == 0 and e[1] == 0:
                    continue               # the same function: no break between them
                return 0.0
            nrm = n2.sqrt()
            for sgn in (1, -1):
                u = [-sgn * e[1] / nrm, sgn * e[0] / nrm]
                h = None
                for g in G:
                    v = g[0] * u[0] + g[1] * u[1]
                    h = v if h is None or float(v.lower()) > float(h.lower()) else h
                low = _lo(h)
                best = low if best is None else min(best, low)
    return best if best is not None else 0.0


def _branch_and_bound(y, hull_idx, rho_far, rho0, w_lo, w_up, R_up, budget):
    """Exclude every box of the annulus ρ₀ < |h| ≤ ρ_far; (None, boxes) or (failure sentence, boxes)."""
    n = len(y)
    tree = cKDTree(y)
    H = y[hull_idx]
    S = R_up + math.sqrt(2) * rho_far
    e_pt = 2.0 ** -52 * R_up
    thr = _up(w_up + 2 * e_pt + 64 * _U * S)
    g = 8
    s = rho_far / g
    ticks = (np.arange(g) - (g - 1) / 2) * (2 * s)
    mx, my = [a.ravel() for a in np.meshgrid(ticks, ticks)]
    boxes = 0
    chunk = max(1, 4_000_000 // max(len(H), 1))
    while len(mx):
        # outside the far radius, or inside the ball about c*: done without evaluating
        nx, ny = np.maximum(np.abs(mx) - s, 0), np.maximum(np.abs(my) - s, 0)
        near = np.sqrt(nx * nx + ny * ny) * (1 - 1e-12)
        fx, fy = np.abs(mx) + s, np.abs(my) + s
        far = np.sqrt(fx * fx + fy * fy) * (1 + 1e-12)
        live = (near <= rho_far) & (far > rho0)
        mx, my = mx[live], my[live]
        if not len(mx):
            break
        boxes += len(mx)
        if boxes > budget:
            return (f"the branch and bound over the centres between {rho0:.3g} and {rho_far:.3g} from the proven "
                    f"centre needed more than {budget} boxes"), boxes
        if s < _SHRINK * rho_far:
            k = int(np.argmin(np.hypot(mx, my)))
            return (f"a box of centres {math.hypot(mx[k], my[k]):.3g} from the proven centre could not be excluded "
                    f"(a second centre about as good: a tie or another local minimum)"), boxes
        delta = s * math.sqrt(2) * (1 + 1e-12)
        undecided = np.zeros(len(mx), dtype=bool)
        for lo in range(0, len(mx), chunk):
            sl = slice(lo, lo + chunk)
            m = np.column_stack([mx[sl], my[sl]])
            _, b = tree.query(m)
            DA = np.sqrt(((H[None, :, :] - m[:, None, :]) ** 2).sum(axis=2))
            ia = DA.argmax(axis=1)
            ya, yb = H[ia], y[b]
            va, vb = ya - m, yb - m
            da = np.sqrt((va ** 2).sum(axis=1))
            db = np.sqrt((vb ** 2).sum(axis=1))
            F = da - db
            lb = F - 2 * delta
            lo_a = da - delta - 16 * _U * S
            lo_b = db - delta - 16 * _U * S
            ok = (lo_a > 0) & (lo_b > 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                grad = vb / db[:, None] - va / da[:, None]
                M = np.maximum(1 / lo_a, 1 / lo_b) * (1 + 1e-12)
                lb2 = F - s * np.abs(grad).sum(axis=1) * (1 + 1e-12) - M * delta * delta / 2 * (1 + 1e-12)
            lb = np.where(ok, np.maximum(lb, lb2), lb)
            undecided[sl] = ~(lb > thr)
            better = np.nonzero(F < w_lo - 64 * _U * S)[0]
            if len(better):
                k = int(better[0])
                return (f"a centre {math.hypot(m[k, 0], m[k, 1]):.3g} from the proven one gives a narrower zone "
                        f"({F[k]:.6g} in float64), so the proven minimum is not the global one"), boxes
        mx, my = mx[undecided], my[undecided]
        s /= 2
        mx = np.concatenate([mx - s, mx + s, mx - s, mx + s])
        my = np.concatenate([my - s, my - s, my + s, my + s])
    return None, boxes


def global_certificate(Q, c, R2, r2, outer, inner, *, budget: int = BOX_BUDGET):
    """Prove F(c) ≥ w* for every centre c (module text); returns (failure or None, sentence or None, figures).

    ``Q`` the exact points, ``c`` the proven rational centre, ``R2``/``r2`` the
    squared radii, ``outer``/``inner`` the certifying contacts' indices.
    """
    with arb_precision(128):
        R, r = arb(R2).sqrt(), arb(r2).sqrt()
        w = R - r
        R_up, r_lo, w_lo, w_up = _hi(R), _lo(r), _lo(w), _hi(w)
        Yq = [[p[k] - c[k] for k in range(2)] for p in Q]
        kappa = _kappa(Yq, R, r, outer, inner)
    figures = {"kappa": kappa}
    W = minimum_width_lower(Q)
    if W is None or not W > w_up:
        return ("the points' minimum width does not exceed the zone (they are as straight as they are round), "
                "so no far centre can be ruled out", None, figures)
    if not kappa > 0:
        return ("the active contact pairs' gradients were not proven to span the plane positively by a margin",
                None, figures)
    gap = _down(W - w_up)
    rho_far = _up(_up(R_up + _up(R_up * R_up) / _down(2 * gap)) * (1 + 1e-12))
    rho0 = _down(0.9 * 2 * kappa * r_lo / (1 + 2 * kappa) * (1 - 1e-12))
    figures.update(width=W, rho_far=rho_far, rho0=rho0)
    y = np.array([[int(v.p) / int(v.q) for v in row] for row in Yq], dtype=float)
    try:
        hull_idx = ConvexHull(y).vertices
    except QhullError:
        hull_idx = np.arange(len(y))
    failure, boxes = _branch_and_bound(y, hull_idx, rho_far, rho0, w_lo, w_up, R_up, budget)
    figures["boxes"] = boxes
    if failure is not None:
        return failure, None, figures
    sentence = (f"global: every centre farther than {rho_far:.3g} from this one gives a wider zone (the points' "
                f"minimum width, at least {W:.3g} by an exact hull and rotating calipers, exceeds the zone), every "
                f"centre within {rho0:.3g} of it does too (the contact pairs' distance differences rise at least "
                f"{kappa:.3g} per unit of distance, faster than their curvature bends them), and {boxes} boxes "
                f"of centres between were each excluded by a lower bound above the zone (float64 with proven "
                f"rounding bounds)")
    return None, sentence, figures
