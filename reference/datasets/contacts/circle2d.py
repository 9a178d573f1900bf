"""Circles in the plane built around a known contact-determined optimum.

The contact points are placed on the boundaries and rounded to the published
decimals first; the optimum is then computed from the rounded contacts in
exact rational arithmetic (the centre is the intersection of their bisectors),
so the truth is exact for the published points, independently of any search.
Every other point is drawn, rounded, and kept only if it lies strictly inside
(exact test) by a margin; the pattern is one whose optimality conditions hold
with strictly positive multipliers:

* ``minimum_zone`` — two outer and two inner contacts, interlaced around the
  centre (the chords between them cross: positive multipliers);
* ``minimum_circumscribed`` — three contacts with the centre inside their
  triangle, or the two ends of an arc shorter than a half circle (the centre
  at their midpoint);
* ``maximum_inscribed`` — three contacts with the centre inside their triangle.

Finally the criterion's solver re-certifies the published points and must
find the same contacts and values (:class:`~reference.errors.GenerationError`
otherwise).

References
----------
seed 002_* §5.1 (the circle); seed 000_* §1 (distances to a sphere, in 2D).
"""
from __future__ import annotations

import math

import numpy as np
from flint import arb
from mpmath import mp

from ...errors import GenerationError, InputError
from ...fitting.minimax.exact import Publisher, barycentric, circumcentre, sq_dist
from .common import Construction

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "construct_minimum_circumscribed",
           "construct_maximum_inscribed"]

TRUTH_DIGITS = 34           # the truth is written with 40 significant digits
_ATTEMPTS = 20


def _q(s):
    from flint import fmpq
    from decimal import Decimal

    return fmpq(*Decimal(s).as_integer_ratio())


def _fmt(v, decimals):
    s = f"{v:.{decimals}f}"
    return "0." + "0" * decimals if s.lstrip("-").strip("0.") == "" else s


def _loguniform(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _design(rng, level, criterion):
    """(centre, radius, relative zone, arc start, arc span in degrees, near tie?)."""
    if level == "lower":
        R0, pos, rel, span = _loguniform(rng, 10, 100), rng.uniform(0, 100), _loguniform(rng, 1e-5, 1e-3), 360.0
        tie = False
    elif level == "average":
        R0, pos, rel = _loguniform(rng, 1, 500), rng.uniform(0, 1000), _loguniform(rng, 1e-4, 1e-2)
        span = 360.0 if rng.random() < 0.3 else rng.uniform(90, 360)
        tie = False
    elif level == "higher":
        R0, pos = _loguniform(rng, 1, 500), rng.uniform(500, 1000)
        tie = rng.random() < 0.5
        if tie:         # few points, a point all but on a boundary
            rel, span = _loguniform(rng, 1e-3, 3e-2), rng.uniform(200, 360)
        else:           # short arcs, small zones
            rel, span = _loguniform(rng, 1e-6, 1e-4), _loguniform(rng, 5, 30)
    else:
        raise InputError(f"unknown difficulty {level!r}; known: lower, average, higher")
    if criterion == "maximum_inscribed":
        span = max(span, rng.uniform(200, 240))          # the centre inside the contacts' triangle
    phi = rng.uniform(0, 2 * math.pi)
    c = np.array([pos * math.cos(phi), pos * math.sin(phi)])
    return c, R0, rel, rng.uniform(0, 360), span, tie


def _point(c, rho, theta_deg, decimals):
    t = math.radians(theta_deg)
    return [_fmt(c[0] + rho * math.cos(t), decimals), _fmt(c[1] + rho * math.sin(t), decimals)]


def _spread(rng, a0, span, k, jitter):
    """k angles across the arc, each jittered by up to ``jitter`` of its share."""
    share = span / k if span < 360 else 360.0 / k
    return [a0 + share * (j + 0.5) + rng.uniform(-jitter, jitter) * share for j in range(k)]


def _fill(rng, n, c, a0, span, lo, hi, decimals, keep):
    """Up to n points at angles in the arc and radii in [lo, hi], rounded, kept where keep(q) holds exactly."""
    out = []
    for _ in range(40 * n):
        if len(out) == n:
            break
        p = _point(c, rng.uniform(lo, hi), a0 + rng.uniform(0, span), decimals)
        if keep([_q(v) for v in p]):
            out.append(p)
    return out


def _assemble(rng, contacts, others):
    """Shuffle the points; return them and the contacts' new indices (ascending)."""
    pts = list(contacts) + list(others)
    perm = rng.permutation(len(pts))
    new = [pts[i] for i in perm]
    where = {int(old): k for k, old in enumerate(perm)}
    return new, sorted(where[i] for i in range(len(contacts)))


def _truth(extent, centre, radius_ball, zone_ball=None):
    pub = Publisher(TRUTH_DIGITS, extent)
    t = {"center": [pub.rational(v, position=True)[0] for v in centre], "radius": pub.ball(radius_ball)[0]}
    if zone_ball is not None:
        t["zone"] = pub.ball(zone_ball)[0]
    return t


def _extent(points):
    x = np.array([[float(v) for v in p] for p in points])
    return float(np.max(np.abs(x - x.mean(axis=0))))


def _recertify(criterion, points, truth, contacts, feature="circle2d"):
    """Does the criterion's solver find the constructed contacts and values on the published points?"""
    from ...fitting.minimax import SOLVERS

    sol = SOLVERS[(feature, criterion)](points, digits=30)
    if sorted(sol.contacts) != sorted(contacts):
        return False
    for k, v in truth.items():
        got = sol.parameters[k]
        vals, gots, bnds = (v, got, sol.bounds[k]) if isinstance(v, list) else ([v], [got], [sol.bounds[k]])
        with mp.workdps(60):
            for a, b, e in zip(vals, gots, bnds):
                # the truth's own rounding (40 digits) plus the solver's verified bound
                if abs(mp.mpf(a) - mp.mpf(b)) > mp.mpf(e) + abs(mp.mpf(a)) * mp.mpf(10) ** -38 + mp.mpf(10) ** -60:
                    return False
    return True


def construct_minimum_zone(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Two outer and two inner contacts interlaced around the centre, the rest strictly inside the zone."""
    from ...fitting.minimax.radial import exact_centre as _exact_centre, zone_multipliers as _zone_multipliers

    for _ in range(_ATTEMPTS):
        c0, R0, rel, a0, span, tie = _design(rng, level, "minimum_zone")
        w = rel * R0
        ang = _spread(rng, a0, span, 4, 0.2)
        first_outer = rng.random() < 0.5
        rad = [R0 + w / 2 if (j % 2 == 0) == first_outer else R0 - w / 2 for j in range(4)]
        cps = [_point(c0, rho, a, decimals) for rho, a in zip(rad, ang)]
        Q = [[_q(v) for v in p] for p in cps]
        outer = [j for j in range(4) if rad[j] > R0]
        inner = [j for j in range(4) if rad[j] < R0]
        c = _exact_centre(Q, outer, inner)
        if c is None:
            continue
        R2, r2 = sq_dist(Q[outer[0]], c), sq_dist(Q[inner[0]], c)
        if not R2 > r2:
            continue
        mult = _zone_multipliers(Q, c, R2, r2, outer, inner, 256)
        if mult is None or not all(m > 0 for m in mult):
            continue
        Rf, rf = math.sqrt(float(R2)), math.sqrt(float(r2))
        wf = Rf - rf
        m = 0.02 * wf
        cf = np.array([float(v) for v in c])

        def keep(q):
            return r2 < sq_dist(q, c) < R2
        n_other = max(n_points - 4, 0)
        others = _fill(rng, n_other, cf, a0, span, rf + m, Rf - m, decimals, keep)
        if tie and others:
            # one point all but on the outer boundary: a near tie for the exchange to resolve
            m_tie = max(1e-4 * wf, 3 * 10.0 ** -decimals)
            near = _fill(rng, 1, cf, a0, span, Rf - m_tie, Rf - m_tie, decimals, keep)
            others = others[:-1] + near
        if len(others) < n_other:
            continue
        points, idx = _assemble(rng, cps, others)
        truth = _truth(_extent(points), c, lambda: (arb(R2).sqrt() + arb(r2).sqrt()) / 2,
                       lambda: arb(R2 - r2) / (arb(R2).sqrt() + arb(r2).sqrt()))
        if not _recertify("minimum_zone", points, truth, idx):
            continue
        return Construction(points=tuple(points), truth=truth, contacts=tuple(idx),
                            description=(f"{len(points)} points on a {span:.0f}° arc of a circle of radius {R0:.4g} "
                                         f"with a zone of {wf:.3g}: two outer and two inner contacts interlaced"
                                         + (", one point nearly tied" if tie else "")))
    raise GenerationError("no minimum-zone circle construction was re-certified in the attempts allowed")


def _triangle_construction(rng, level, n_points, decimals, criterion):
    inscribed = criterion == "maximum_inscribed"
    for _ in range(_ATTEMPTS):
        c0, R0, rel, a0, span, tie = _design(rng, level, criterion)
        w = max(rel * R0, 1e3 * 10.0 ** -decimals)
        if not inscribed and span < 180:
            # an arc shorter than a half circle: its two ends are a diameter of the circumscribed circle
            ends = [_point(c0, R0, a0, decimals), _point(c0, R0, a0 + span, decimals)]
            Q = [[_q(v) for v in p] for p in ends]
            c = [(Q[0][k] + Q[1][k]) / 2 for k in range(2)]
            cps = ends
        else:
            if span >= 360:
                ang = _spread(rng, a0, 360.0, 3, 0.25)
            else:
                ang = [a0, a0 + span / 2 + rng.uniform(-0.1, 0.1) * span, a0 + span]
            cps = [_point(c0, R0, a, decimals) for a in ang]
            Q = [[_q(v) for v in p] for p in cps]
            c = circumcentre(Q)
            if c is None:
                continue
            lam = barycentric(c, Q)
            if lam is None or not all(v > 0 for v in lam):
                continue
        r2 = sq_dist(Q[0], c)
        rf = math.sqrt(float(r2))
        cf = np.array([float(v) for v in c])
        m = 0.02 * w

        def keep(q):
            d2 = sq_dist(q, c)
            return d2 > r2 if inscribed else d2 < r2
        n_other = max(n_points - len(cps), 0)
        if inscribed:
            lo, hi = rf + m, rf + w
        else:
            lo, hi = rf - w, rf - m
        if not inscribed and span < 180:
            # the rest on the arc itself (inside the diametral circle), rounded and kept where exactly inside
            others = _fill(rng, n_other, c0, a0, span, R0 - w, R0 - m, decimals, keep)
        else:
            others = _fill(rng, n_other, cf, a0, span, lo, hi, decimals, keep)
        if tie and others:
            m_tie = max(1e-4 * w, 3 * 10.0 ** -decimals)
            near = _fill(rng, 1, cf, a0, span, (rf + m_tie) if inscribed else (rf - m_tie),
                         (rf + m_tie) if inscribed else (rf - m_tie), decimals, keep)
            others = others[:-1] + near
        if len(others) < n_other:
            continue
        points, idx = _assemble(rng, cps, others)
        truth = _truth(_extent(points), c, lambda: arb(r2).sqrt())
        if not _recertify(criterion, points, truth, idx):
            continue
        kind = "inscribed" if inscribed else "circumscribed"
        return Construction(points=tuple(points), truth=truth, contacts=tuple(idx),
                            description=(f"{len(points)} points on a {span:.0f}° arc about a {kind} circle of radius "
                                         f"{rf:.4g} with {len(cps)} contacts around its centre"
                                         + (", one point nearly tied" if tie else "")))
    raise GenerationError(f"no {criterion} circle construction was re-certified in the attempts allowed")


def construct_minimum_circumscribed(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Three contacts around the centre (or an arc's two ends), the rest strictly inside."""
    return _triangle_construction(rng, level, n_points, decimals, "minimum_circumscribed")


def construct_maximum_inscribed(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Three contacts around the centre, the rest strictly outside the inscribed circle."""
    return _triangle_construction(rng, level, n_points, decimals, "maximum_inscribed")


CONSTRUCTIONS = {
    "minimum_zone": construct_minimum_zone,
    "minimum_circumscribed": construct_minimum_circumscribed,
    "maximum_inscribed": construct_maximum_inscribed,
}
