"""Minimum-zone cylinder (cylindricity) datasets by construction.

Three outer contacts on the cylinder of radius R + w/2 and three inner ones on
radius R − w/2 around the same axis, at axial positions tᵢ and radial
directions vᵢ, are a local optimum of the minimax problem when the
optimality conditions hold with positive multipliers: Σ σᵢλᵢvᵢ = 0 and
Σ σᵢλᵢtᵢvᵢ = 0 (σ = +1 outer, −1 inner: the gradients of the distances to the
axis with respect to moving and tilting it), Σ_outer λ = Σ_inner λ = 1.  The
construction draws the contacts (outer and inner interlaced in angle, spread
along the length) until that 6×6 system has a solution with every λᵢ clearly
positive; every other point lies strictly inside the shell by a margin.  After
rounding, the truth is recomputed from the rounded contacts: the six equations
(each contact's distance to the axis equal to its radius) solved at 80 digits
by mpmath, the multipliers re-checked positive and every other point checked
inside by half the margin.  The optimum is local.

The minimum-circumscribed cylinder (a shaft's circumscribed size): five
contacts on the cylinder of radius R, two at the ends of the length, their
directions vᵢ and positions tᵢ drawn until Σ λᵢvᵢ = 0, Σ λᵢtᵢvᵢ = 0 has a
solution with every λᵢ clearly positive (the contact directions positively
span the plane normal to the axis, moments included: the pattern of
:func:`reference.datasets.contacts.line3d.pattern`); every other point lies
at a distance in [R − f, R − 2m] from the axis (f the form deviation, m the
margin), i.e. near the surface like a measured shaft.  After rounding the
truth is recomputed from the rounded contacts (five equal distances to the
axis at 80 digits, :func:`reference.datasets.contacts.line3d.enclosing_axis`),
the multipliers re-checked positive and every other point inside by half the
margin.  The optimum is local; a drawing where a float64 search from 27 axis
directions finds a smaller cylinder about another axis (few points on a short
shaft) is rejected and drawn again.

The maximum-inscribed cylinder (a bore's inscribed size) is built the same
way with every other point outside: at a distance in [R + 2m, R + f] from the
axis and spread over 1.6 times the contacts' length, so that the bore goes on
past the outermost contacts; the truth the same five equal distances, every
other point re-checked outside by half the margin, and the axis at the
outermost contacts' positions checked (in float64) inside a Delaunay
tetrahedron of the points — the solver proves it in ball arithmetic.
"""
from __future__ import annotations

import math
from decimal import Decimal

import mpmath as mp
import numpy as np

from reference.datasets.contacts.common import Construction
from reference.datasets.contacts.line2d import canonical, common_margin, grid_vector, loguniform, settings, \
    shuffled, truth_strings
from reference.datasets.contacts.line3d import enclosing_axis, pattern
from reference.errors import GenerationError, InputError
from reference.numerics.numbers import centroid

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "construct_minimum_circumscribed"]

SIDES = (1, -1, 1, -1, 1, -1)
LENGTH = {"lower": (1.0, 2.0), "average": (0.5, 3.0), "higher": (0.2, 1.0)}


def _pattern(rng, L, sector):
    s = np.array(SIDES, float)
    for _ in range(2000):
        t = np.concatenate([[-L / 2, L / 2], rng.uniform(-L / 2, L / 2, size=4)])
        rng.shuffle(t)
        phi = np.sort(rng.uniform(0, sector, size=6))
        M = np.vstack([s * np.cos(phi), s * np.sin(phi), s * t * np.cos(phi), s * t * np.sin(phi),
                       (s > 0).astype(float), (s < 0).astype(float)])
        try:
            lam = np.linalg.solve(M, np.array([0, 0, 0, 0, 1.0, 1.0]))
        except np.linalg.LinAlgError:
            continue
        if lam.min() > 0.03:
            return t, phi
    raise GenerationError("no contact pattern with positive multipliers was drawn")


def _dist(a, u, p):
    w = [pi - ai for pi, ai in zip(p, a)]
    c = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
    return mp.sqrt(sum(x * x for x in c) / sum(x * x for x in u))


def _sector(rng, level: str) -> float:
    """The angular extent of the patch, radians: the whole turn, or for half the hard cases a
    partial one (150° to 270°), where the axis is less well determined."""
    if level == "higher" and rng.uniform() < 0.5:
        return math.radians(rng.uniform(150.0, 270.0))
    return 2 * math.pi


def construct_minimum_zone(rng: np.random.Generator, level: str, n_points: int, decimals: int) -> Construction:
    """A point set with a known locally optimal minimum-zone shell (see the module text)."""
    st = settings(level)
    if n_points < 6:
        raise InputError(f"a minimum-zone cylinder construction needs at least 6 points, got {n_points}")
    step = 10.0 ** -decimals
    R = loguniform(rng, *st["size"])
    w = max(R * loguniform(rng, *st["zone"]), 2000 * step)
    R = max(R, 10 * w)
    L = R * rng.uniform(*LENGTH[level])
    m = common_margin(st, w, decimals) / 2
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    u, e1, e2 = Q[:, 0], Q[:, 1], Q[:, 2]
    centre = rng.uniform(*st["position"], size=3)
    sector = _sector(rng, level)
    t, phi = _pattern(rng, L, sector)
    contacts = [grid_vector(centre + ti * u + (R + sg * w / 2) * (math.cos(f) * e1 + math.sin(f) * e2), decimals)
                for ti, f, sg in zip(t, phi, SIDES)]
    inner = []
    while len(inner) < n_points - 6:
        ti = rng.uniform(-L / 2, L / 2)
        rho = rng.uniform(R - w / 2 + 2 * m, R + w / 2 - 2 * m)
        f = rng.uniform(0, sector)
        inner.append(grid_vector(centre + ti * u + rho * (math.cos(f) * e1 + math.sin(f) * e2), decimals))
    strings, contact_pos = shuffled(rng, contacts + inner, 6, decimals)
    truth = _truth(strings, contact_pos, centre, u, e1, e2, R, w, m)
    return Construction(
        points=tuple(tuple(p) for p in strings),
        truth=truth,
        contacts=tuple(sorted(contact_pos)),
        description=(f"A minimum-zone cylinder of radius {R:.3g}, zone {w:.3g}, length {L:.3g} and a "
                     f"{math.degrees(sector):.0f}° sector: three outer and "
                     f"three inner contacts interlaced, with positive multipliers, {n_points - 6} points inside "
                     f"the shell by at least {m:.2g}."),
    )


def _truth(strings, contact_pos, centre, u, e1, e2, R, w, m) -> dict:
    with mp.workdps(80):
        P = [[mp.mpf(x) for x in p] for p in strings]
        C = [P[i] for i in contact_pos]
        c = [mp.mpf(float(x)) for x in centre]
        U, E1, E2 = ([mp.mpf(float(x)) for x in v] for v in (u, e1, e2))

        def line(x):
            return ([c[k] + x[0] * E1[k] + x[1] * E2[k] for k in range(3)],
                    [U[k] + x[2] * E1[k] + x[3] * E2[k] for k in range(3)])

        def eqs(*x):
            a, d = line(x)
            return [_dist(a, d, p) - (x[5] if sg > 0 else x[4]) for p, sg in zip(C, SIDES)]

        x0 = [0, 0, 0, 0, mp.mpf(R - w / 2), mp.mpf(R + w / 2)]
        sol = mp.findroot(eqs, x0, tol=mp.mpf(10) ** -150, maxsteps=100)
        x = [sol[i] for i in range(6)]
        a, d = line(x)
        lo, hi = x[4], x[5]
        G = mp.matrix(6, 6)
        h = mp.mpf(10) ** -40
        for i, (p, sg) in enumerate(zip(C, SIDES)):
            for j in range(4):
                xp, xm = list(x), list(x)
                xp[j] += h
                xm[j] -= h
                G[j, i] = sg * (_dist(*line(xp), p) - _dist(*line(xm), p)) / (2 * h)
            G[4, i] = 1 if sg > 0 else 0
            G[5, i] = 1 if sg < 0 else 0
        lam = mp.lu_solve(G, mp.matrix([0, 0, 0, 0, 1, 1]))
        if min(lam) <= 0:
            raise GenerationError("a contact's multiplier is not positive after rounding")
        for i in range(len(P)):
            if i in contact_pos:
                continue
            di = _dist(a, d, P[i])
            if not (lo + mp.mpf(m) / 2 < di < hi - mp.mpf(m) / 2):
                raise GenerationError("a point is not inside the shell by the margin after rounding")
        dd = canonical(d)
        nd = mp.sqrt(sum(v * v for v in dd))
        dh = [v / nd for v in dd]
        c0 = [mp.mpf(str(v)) for v in centroid([[Decimal(x) for x in p] for p in strings])]
        tt = sum((c0[k] - a[k]) * dh[k] for k in range(3))
        point = [a[k] + tt * dh[k] for k in range(3)]
        ext = max(abs(x - ci) for p in P for x, ci in zip(p, c0))
        return truth_strings({"point": point, "direction": dh, "radius": (lo + hi) / 2, "zone": hi - lo},
                             ("point",), ("direction",), ext)


# a shaft's length over its radius, by level (short shafts determine their axis less well)
SHAFT_LENGTH = {"lower": (1.5, 3.0), "average": (1.0, 3.0), "higher": (0.8, 2.0)}


def _better_axis_found(strings, R2: float) -> bool:
    """True if a float64 search (SLSQP from the three principal axes and 24 fixed directions) finds a cylinder
    containing the points with R² smaller than R2 by more than 1e-9 (relative): another, better local optimum."""
    from reference.fitting.minimax.line3d import float_search

    X = np.array([[float(x) for x in p] for p in strings])
    Y = X - X.mean(axis=0)
    dirs = list(np.linalg.svd(Y, full_matrices=False)[2]) + list(np.random.default_rng(0).normal(size=(24, 3)))
    best = float_search(Y, [(np.zeros(3), v) for v in dirs])
    return best[0] < R2 * (1 - 1e-9)


def _draw_one_sided(rng, st, level: str, n_points: int, decimals: int, outside: bool):
    """One drawing of a shaft (``outside`` False: every other point inside the cylinder) or a bore (True: every
    other point outside it): five contacts on a cylinder of radius R with positive multipliers
    (:func:`reference.datasets.contacts.line3d.pattern`), the other points within f of its surface and at least
    2m from it on their side; rounded, shuffled, and the truth recomputed from the rounded contacts at 80 digits.
    A bore's other points run on past the outermost contacts (0.8 L either way, against L/2 for a shaft)."""
    step = 10.0 ** -decimals
    R = loguniform(rng, *st["size"])
    f = max(R * loguniform(rng, *st["zone"]), 2000 * step)
    R = max(R, 10 * f)
    L = R * rng.uniform(*SHAFT_LENGTH[level])
    m = common_margin(st, f, decimals) / 2
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    u, e1, e2 = Q[:, 0], Q[:, 1], Q[:, 2]
    centre = rng.uniform(*st["position"], size=3)
    t, phi, _ = pattern(rng, L)
    contacts = [grid_vector(centre + ti * u + R * (math.cos(a) * e1 + math.sin(a) * e2), decimals)
                for ti, a in zip(t, phi)]
    others = []
    while len(others) < n_points - 5:
        if outside:
            ti = rng.uniform(-0.8 * L, 0.8 * L)
            rho = rng.uniform(R + 2 * m, R + f)
        else:
            ti = rng.uniform(-L / 2, L / 2)
            rho = rng.uniform(R - f, R - 2 * m)
        a = rng.uniform(0, 2 * math.pi)
        others.append(grid_vector(centre + ti * u + rho * (math.cos(a) * e1 + math.sin(a) * e2), decimals))
    strings, where = shuffled(rng, contacts + others, 5, decimals)
    contact_idx = tuple(sorted(where))
    with mp.workdps(80):
        point, dh, s2, ext = enclosing_axis(strings, contact_idx, centre, u, e1, e2, R, m, outside=outside)
        truth = truth_strings({"point": point, "direction": dh, "radius": mp.sqrt(s2)}, ("point",),
                              ("direction",), ext)
    return strings, contact_idx, truth, (R, L, f, m), (point, dh, s2)


def _construct_one_sided(rng, level, n_points, decimals, *, what, outside, accept, failure, describe) -> Construction:
    """Draw a one-sided cylinder (:func:`_draw_one_sided`) until ``accept(strings, contacts, axis)``, at most 40 times.

    ``axis`` is (point, direction, radius²) of the drawn contact cylinder;
    ``describe(R, L, f, m, n_points)`` writes the dataset's description.
    """
    st = settings(level)
    if n_points < 5:
        raise InputError(f"a {what} cylinder construction needs at least 5 points, got {n_points}")
    for _ in range(40):
        strings, contact_idx, truth, (R, L, f, m), axis = _draw_one_sided(rng, st, level, n_points, decimals,
                                                                          outside=outside)
        if accept(strings, contact_idx, axis):
            break
    else:
        raise GenerationError(failure)
    return Construction(points=tuple(tuple(p) for p in strings), truth=truth, contacts=contact_idx,
                        description=describe(R, L, f, m, n_points))


def construct_minimum_circumscribed(rng: np.random.Generator, level: str, n_points: int,
                                    decimals: int) -> Construction:
    """A point set with a known locally optimal minimum circumscribed cylinder (see the module text)."""
    return _construct_one_sided(
        rng, level, n_points, decimals, what="minimum-circumscribed", outside=False,
        # few points on a short shaft can fit a smaller cylinder about another axis: draw again
        accept=lambda strings, contact_idx, axis: not _better_axis_found(strings, float(axis[2])),
        failure="every drawn shaft had a smaller enclosing cylinder about another axis",
        describe=lambda R, L, f, m, n: (
            f"A minimum-circumscribed cylinder (a shaft) of radius {R:.3g} and length {L:.3g}: five "
            f"contacts on it, two at its ends, with positive multipliers, {n - 5} points within "
            f"{f:.2g} of the surface and inside by at least {m:.2g}; no smaller cylinder about another "
            f"axis was found by a float64 search from 27 directions."))


def _axis_ends_in_hull(strings, point, dh, contact_idx) -> bool:
    """float64: the axis at the outermost contacts' axial positions falls in a Delaunay simplex of the points."""
    from scipy.spatial import Delaunay

    X = np.array([[float(x) for x in p] for p in strings])
    a = np.array([float(x) for x in point])
    d = np.array([float(x) for x in dh])
    t = (X[list(contact_idx)] - a) @ d
    ends = np.array([a + t.min() * d, a + t.max() * d])
    return bool(np.all(Delaunay(X).find_simplex(ends) >= 0))


def construct_maximum_inscribed(rng: np.random.Generator, level: str, n_points: int,
                                decimals: int) -> Construction:
    """A bore with a known locally optimal maximum inscribed cylinder (see the module text)."""
    return _construct_one_sided(
        rng, level, n_points, decimals, what="maximum-inscribed", outside=True,
        accept=lambda strings, contact_idx, axis: _axis_ends_in_hull(strings, axis[0], axis[1], contact_idx),
        failure="no drawn bore had its axis inside the points' hull between its outermost contacts",
        describe=lambda R, L, f, m, n: (
            f"A maximum-inscribed cylinder (a bore) of radius {R:.3g}, its contacts over a length of "
            f"{L:.3g}: five contacts on it, two at the ends of that length, with positive multipliers, "
            f"{n - 5} points within {f:.2g} of the surface and outside by at least {m:.2g}, the "
            f"bore going on past the outermost contacts."))


CONSTRUCTIONS = {"minimum_zone": construct_minimum_zone, "minimum_circumscribed": construct_minimum_circumscribed,
                 "maximum_inscribed": construct_maximum_inscribed}
