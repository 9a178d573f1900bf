"""Spheres built around a known contact-determined optimum (the circle2d method in 3D).

The contacts are placed on the boundaries and rounded first; the optimum is
computed from the rounded contacts exactly (rational centre, squared radii);
every other point is drawn on the same sphere or cap, rounded, and kept only
where it lies strictly inside (exact test); the criterion's solver then
re-certifies the published points and must find the same contacts.

* ``minimum_zone`` — five contacts whose unit directions from the centre
  interlace: on a whole sphere three outer ones around the equator and two
  inner ones near the poles (or the reverse); on a cap of half-angle α a
  ring of three at 0.4 α from its pole and, on the other boundary, the pole
  and a point at 0.9 α beyond one ring point (the chord between these two
  pierces the ring's triangle: positive multipliers).
* ``minimum_circumscribed`` — four contacts around the centre (a jittered
  tetrahedron) on a whole sphere; on a cap smaller than a hemisphere three
  rim points at 120° whose circle is a great circle of the circumscribed
  sphere.

* ``maximum_inscribed`` — four contacts on a whole sphere (a jittered
  tetrahedron of directions, the centre inside their tetrahedron: positive
  barycentric weights), every other point rounded and kept only where it lies
  strictly outside, in a thin shell about the inscribed sphere.

References
----------
seed 000_* §1 (the sphere); seed 002_* §5.3.
"""
from __future__ import annotations

import math

import numpy as np
from flint import arb
from scipy.spatial.transform import Rotation

from ...errors import GenerationError, InputError
from ...fitting.minimax.exact import barycentric, circumcentre, sq_dist
from ...fitting.minimax.radial import exact_centre, zone_multipliers
from .circle2d import _assemble, _extent, _fmt, _loguniform, _q, _recertify, _truth
from .common import Construction

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "construct_minimum_circumscribed",
           "construct_maximum_inscribed"]

_ATTEMPTS = 20


def _design(rng, level):
    """(centre, radius, relative zone, cap half-angle in degrees, near tie?)."""
    if level == "lower":
        R0, pos, rel, cap, tie = _loguniform(rng, 10, 100), rng.uniform(0, 100), _loguniform(rng, 1e-5, 1e-3), 180.0, False
    elif level == "average":
        R0, pos, rel = _loguniform(rng, 1, 500), rng.uniform(0, 1000), _loguniform(rng, 1e-4, 1e-2)
        cap, tie = (180.0 if rng.random() < 0.4 else rng.uniform(60, 170)), False
    elif level == "higher":
        R0, pos = _loguniform(rng, 1, 500), rng.uniform(500, 1000)
        tie = rng.random() < 0.5
        if tie:
            rel, cap = _loguniform(rng, 1e-3, 3e-2), rng.uniform(120, 180)
        else:
            rel, cap = _loguniform(rng, 1e-6, 1e-4), rng.uniform(15, 40)
    else:
        raise InputError(f"unknown difficulty {level!r}; known: lower, average, higher")
    d = rng.normal(size=3)
    return d / np.linalg.norm(d) * pos, R0, rel, cap, tie


def _dir(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def _point(c, rho, u, rot, decimals):
    v = c + rho * (rot @ u)
    return [_fmt(x, decimals) for x in v]


def _cap_direction(rng, cap_deg):
    ct = rng.uniform(math.cos(math.radians(cap_deg)), 1.0)
    p = rng.uniform(0, 2 * math.pi)
    st = math.sqrt(max(0.0, 1 - ct * ct))
    return np.array([st * math.cos(p), st * math.sin(p), ct])


def _fill(rng, n, c, rot, cap, lo, hi, decimals, keep):
    out = []
    for _ in range(40 * n):
        if len(out) == n:
            break
        p = _point(c, rng.uniform(lo, hi), _cap_direction(rng, cap), rot, decimals)
        if keep([_q(v) for v in p]):
            out.append(p)
    return out


def _with_tie(rng, others, c, rot, cap, radius, decimals, keep):
    near = _fill(rng, 1, c, rot, cap, radius, radius, decimals, keep)
    return others[:-1] + near if others else others


def construct_minimum_zone(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Five interlaced contacts on the two boundaries, the rest strictly inside the shell."""
    for _ in range(_ATTEMPTS):
        c0, R0, rel, cap, tie = _design(rng, level)
        w = max(rel * R0, 100 * 10.0 ** -decimals)
        rot = Rotation.random(random_state=rng).as_matrix()
        j = lambda: rng.uniform(-8, 8)          # noqa: E731  (degrees of jitter)
        if cap >= 180:
            ring = [_dir(90 + j(), a + j()) for a in (0, 120, 240)]
            pair = [_dir(0 + abs(j()), rng.uniform(0, 360)), _dir(180 - abs(j()), rng.uniform(0, 360))]
        else:
            beta, gamma = 0.4 * cap, 0.9 * cap
            a0 = rng.uniform(0, 360)
            ring = [_dir(beta * (1 + 0.1 * rng.uniform(-1, 1)), a0 + a + j()) for a in (0, 120, 240)]
            pair = [_dir(0.0, 0.0), _dir(gamma, a0)]
        ring_outer = rng.random() < 0.5
        rad_ring, rad_pair = (R0 + w / 2, R0 - w / 2) if ring_outer else (R0 - w / 2, R0 + w / 2)
        cps = [_point(c0, rad_ring, u, rot, decimals) for u in ring] + \
              [_point(c0, rad_pair, u, rot, decimals) for u in pair]
        Q = [[_q(v) for v in p] for p in cps]
        outer, inner = ([0, 1, 2], [3, 4]) if ring_outer else ([3, 4], [0, 1, 2])
        c = exact_centre(Q, outer, inner)
        if c is None:
            continue
        R2, r2 = sq_dist(Q[outer[0]], c), sq_dist(Q[inner[0]], c)
        if not R2 > r2:
            continue
        mult = zone_multipliers(Q, c, R2, r2, outer, inner, 256)
        if mult is None or not all(m > 0 for m in mult):
            continue
        Rf, rf = math.sqrt(float(R2)), math.sqrt(float(r2))
        m = 0.02 * (Rf - rf)
        cf = np.array([float(v) for v in c])

        def keep(q):
            return r2 < sq_dist(q, c) < R2
        n_other = max(n_points - 5, 0)
        others = _fill(rng, n_other, cf, rot, cap, rf + m, Rf - m, decimals, keep)
        if tie:
            others = _with_tie(rng, others, cf, rot, cap, Rf - max(1e-4 * (Rf - rf), 3 * 10.0 ** -decimals),
                               decimals, keep)
        if len(others) < n_other:
            continue
        points, idx = _assemble(rng, cps, others)
        truth = _truth(_extent(points), c, lambda: (arb(R2).sqrt() + arb(r2).sqrt()) / 2,
                       lambda: arb(R2 - r2) / (arb(R2).sqrt() + arb(r2).sqrt()))
        if not _recertify("minimum_zone", points, truth, idx, feature="sphere"):
            continue
        where = "a whole sphere" if cap >= 180 else f"a cap of {2 * cap:.0f}°"
        return Construction(points=tuple(points), truth=truth, contacts=tuple(idx),
                            description=(f"{len(points)} points on {where} of radius {R0:.4g} with a zone of "
                                         f"{Rf - rf:.3g}: five interlaced contacts"
                                         + (", one point nearly tied" if tie else "")))
    raise GenerationError("no minimum-zone sphere construction was re-certified in the attempts allowed")


def construct_minimum_circumscribed(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Four contacts around the centre (or three on a cap's rim), the rest strictly inside."""
    for _ in range(_ATTEMPTS):
        c0, R0, rel, cap, tie = _design(rng, level)
        w = max(rel * R0, 1e3 * 10.0 ** -decimals)
        rot = Rotation.random(random_state=rng).as_matrix()
        if cap >= 90:
            tet = [(0, 0), (109.47, 0), (109.47, 120), (109.47, 240)]
            dirs = [_dir(t + rng.uniform(-10, 10), p + rng.uniform(-10, 10)) for t, p in tet]
            cps = [_point(c0, R0, u, rot, decimals) for u in dirs]
        else:
            a0 = rng.uniform(0, 360)
            cps = [_point(c0, R0, _dir(cap, a0 + a + rng.uniform(-15, 15)), rot, decimals) for a in (0, 120, 240)]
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

        def keep(q):
            return sq_dist(q, c) < r2
        n_other = max(n_points - len(cps), 0)
        m = 0.02 * w
        if cap >= 90:
            others = _fill(rng, n_other, cf, rot, cap, rf - w, rf - m, decimals, keep)
        else:
            # the rest on the cap itself, inside the sphere the rim spans
            others = _fill(rng, n_other, c0, rot, cap, R0 - w, R0 - m, decimals, keep)
        if tie:
            others = _with_tie(rng, others, cf, rot, min(cap, 180.0), rf - max(1e-4 * w, 3 * 10.0 ** -decimals),
                               decimals, keep)
        if len(others) < n_other:
            continue
        points, idx = _assemble(rng, cps, others)
        truth = _truth(_extent(points), c, lambda: arb(r2).sqrt())
        if not _recertify("minimum_circumscribed", points, truth, idx, feature="sphere"):
            continue
        where = "a whole sphere" if cap >= 180 else f"a cap of {2 * cap:.0f}°"
        return Construction(points=tuple(points), truth=truth, contacts=tuple(idx),
                            description=(f"{len(points)} points on {where} inside a circumscribed sphere of radius "
                                         f"{rf:.4g} with {len(cps)} contacts around its centre"
                                         + (", one point nearly tied" if tie else "")))
    raise GenerationError("no minimum-circumscribed sphere construction was re-certified in the attempts allowed")


def construct_maximum_inscribed(rng, level: str, n_points: int, decimals: int) -> Construction:
    """Four contacts around the centre on a whole sphere, the rest strictly outside the inscribed sphere."""
    for _ in range(_ATTEMPTS):
        c0, R0, rel, _cap, tie = _design(rng, level)
        w = max(rel * R0, 1e3 * 10.0 ** -decimals)
        rot = Rotation.random(random_state=rng).as_matrix()
        tet = [(0, 0), (109.47, 0), (109.47, 120), (109.47, 240)]
        spread = {"lower": 5, "average": 10, "higher": 20}[level]
        dirs = [_dir(t + rng.uniform(-spread, spread), p + rng.uniform(-spread, spread)) for t, p in tet]
        cps = [_point(c0, R0, u, rot, decimals) for u in dirs]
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

        def keep(q):
            return sq_dist(q, c) > r2
        n_other = max(n_points - 4, 0)
        others = _fill(rng, n_other, cf, rot, 180.0, rf + 0.02 * w, rf + w, decimals, keep)
        if tie:
            others = _with_tie(rng, others, cf, rot, 180.0, rf + max(1e-4 * w, 3 * 10.0 ** -decimals),
                               decimals, keep)
        if len(others) < n_other:
            continue
        points, idx = _assemble(rng, cps, others)
        truth = _truth(_extent(points), c, lambda: arb(r2).sqrt())
        if not _recertify("maximum_inscribed", points, truth, idx, feature="sphere"):
            continue
        return Construction(points=tuple(points), truth=truth, contacts=tuple(idx),
                            description=(f"{len(points)} points on a whole sphere about an inscribed sphere of "
                                         f"radius {rf:.4g} with four contacts around its centre"
                                         + (", one point nearly tied" if tie else "")))
    raise GenerationError("no maximum-inscribed sphere construction was re-certified in the attempts allowed")


CONSTRUCTIONS = {
    "minimum_zone": construct_minimum_zone,
    "minimum_circumscribed": construct_minimum_circumscribed,
    "maximum_inscribed": construct_maximum_inscribed,
}
