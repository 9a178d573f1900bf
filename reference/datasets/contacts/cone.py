"""Minimum-zone cone (conicity) datasets by construction.

Four outer and three inner contacts, interlaced in angle and spread along the
length, on the two cones e = c ± w/2 of one axis and half apex angle ψ, where
e = ρ cos ψ − t sin ψ for a point at axial coordinate t and radial distance ρ
(so that w is the normal distance between the cones).  They are a local
optimum of the minimax problem when the optimality conditions hold with
positive multipliers: Σ σᵢλᵢ∇eᵢ = 0 over the axis chart and ψ (σ = +1 outer,
−1 inner), Σ_outer λ = Σ_inner λ = 1.  The gradients are taken numerically in
float64 while drawing (contacts are redrawn until every λᵢ is clearly
positive); every other point lies strictly inside by a margin.  After rounding
the truth is recomputed from the rounded contacts: the seven equations solved
at 80 digits by mpmath, the multipliers re-checked positive (gradients by
central differences at 80 digits) and every other point checked inside by half
the margin.  The optimum is local.
"""
from __future__ import annotations

import math
from decimal import Decimal

import mpmath as mp
import numpy as np

from reference.datasets.contacts.common import Construction
from reference.datasets.contacts.line2d import common_margin, grid_vector, loguniform, settings, shuffled, \
    truth_strings
from reference.errors import GenerationError, InputError
from reference.numerics.numbers import centroid

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone"]

SIDES = (1, -1, 1, -1, 1, -1, 1)
APEX = {"lower": (30.0, 90.0), "average": (10.0, 120.0), "higher": (10.0, 60.0)}
LENGTH = {"lower": (1.0, 2.0), "average": (0.5, 2.0), "higher": (0.3, 1.0)}


def _e(lib, a, u, psi, p):
    w = [pi - ai for pi, ai in zip(p, a)]
    c = [w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0]]
    nu = lib.sqrt(sum(x * x for x in u))
    rho = lib.sqrt(sum(x * x for x in c)) / nu
    t = sum(x * y for x, y in zip(w, u)) / nu
    return rho * lib.cos(psi) - t * lib.sin(psi)


def _param(lib, base, E1, E2, x):
    a0, u0 = base
    return ([a0[k] + x[0] * E1[k] + x[1] * E2[k] for k in range(3)],
            [u0[k] + x[2] * E1[k] + x[3] * E2[k] for k in range(3)], x[4])


def _multipliers(lib, base, E1, E2, x, C, h):
    """Multipliers of the contacts C at parameters x (axis chart, ψ): the 7×7 stationarity system."""
    n = len(C)
    G = [[0] * n for _ in range(7)]
    for i, (p, sg) in enumerate(C):
        for j in range(5):
            xp, xm = list(x), list(x)
            xp[j] += h
            xm[j] -= h
            G[j][i] = sg * (_e(lib, *_param(lib, base, E1, E2, xp), p) - _e(lib, *_param(lib, base, E1, E2, xm), p)) \
                / (2 * h)
        G[5][i] = 1 if sg > 0 else 0
        G[6][i] = 1 if sg < 0 else 0
    return G


def _sector(rng, level: str) -> float:
    """The angular extent of the patch, radians: the whole turn, or for half the hard cases a
    partial one (150° to 270°), where the axis is less well determined."""
    if level == "higher" and rng.uniform() < 0.5:
        return math.radians(rng.uniform(150.0, 270.0))
    return 2 * math.pi


def construct_minimum_zone(rng: np.random.Generator, level: str, n_points: int, decimals: int) -> Construction:
    """A point set with a known locally optimal minimum-zone pair of cones (see the module text)."""
    st = settings(level)
    if n_points < 7:
        raise InputError(f"a minimum-zone cone construction needs at least 7 points, got {n_points}")
    step = 10.0 ** -decimals
    R = loguniform(rng, *st["size"])
    w = max(R * loguniform(rng, *st["zone"]), 2000 * step)
    R = max(R, 10 * w)
    psi = math.radians(rng.uniform(*APEX[level])) / 2
    L = R * rng.uniform(*LENGTH[level])
    L = min(L, 1.2 * R / math.tan(psi))          # the radius stays above 0.4 R over the length
    m = common_margin(st, w, decimals) / 2
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    u, e1, e2 = Q[:, 0], Q[:, 1], Q[:, 2]
    centre = rng.uniform(*st["position"], size=3)
    c_mid = R * math.cos(psi)                     # e of the mean cone: radius R at t = 0

    def surface(t, f, e):
        rho = (e + t * math.sin(psi)) / math.cos(psi)
        return centre + t * u + rho * (math.cos(f) * e1 + math.sin(f) * e2)

    base = (list(centre), list(u))
    sector = _sector(rng, level)
    for _ in range(3000):
        t = np.concatenate([[-L / 2, L / 2], rng.uniform(-L / 2, L / 2, size=5)])
        rng.shuffle(t)
        phi = np.sort(rng.uniform(0, sector, size=7))
        C = [(surface(ti, f, c_mid + sg * w / 2), sg) for ti, f, sg in zip(t, phi, SIDES)]
        G = np.array(_multipliers(np, base, e1, e2, [0, 0, 0, 0, psi], C, 1e-6), float)
        try:
            lam = np.linalg.solve(G, np.array([0, 0, 0, 0, 0, 1.0, 1.0]))
        except np.linalg.LinAlgError:
            continue
        if lam.min() > 0.03:
            break
    else:
        raise GenerationError("no contact pattern with positive multipliers was drawn")
    contacts = [grid_vector(p, decimals) for p, _ in C]
    inner = []
    while len(inner) < n_points - 7:
        ti = rng.uniform(-L / 2, L / 2)
        e = rng.uniform(c_mid - w / 2 + 2 * m, c_mid + w / 2 - 2 * m)
        inner.append(grid_vector(surface(ti, rng.uniform(0, sector), e), decimals))
    strings, contact_pos = shuffled(rng, contacts + inner, 7, decimals)
    truth = _truth(strings, contact_pos, base, e1, e2, psi, c_mid, w, m)
    return Construction(
        points=tuple(tuple(p) for p in strings),
        truth=truth,
        contacts=tuple(sorted(contact_pos)),
        description=(f"A minimum-zone cone of apex angle {math.degrees(2 * psi):.3g}°, radius {R:.3g} at mid-length, "
                     f"a {math.degrees(sector):.0f}° sector, "
                     f"zone {w:.3g} and length {L:.3g}: four outer and three inner contacts interlaced, with "
                     f"positive multipliers, {n_points - 7} points inside by at least {m:.2g}."),
    )


def _truth(strings, contact_pos, base, e1, e2, psi, c_mid, w, m) -> dict:
    with mp.workdps(80):
        P = [[mp.mpf(x) for x in p] for p in strings]
        C = [P[i] for i in contact_pos]
        B = ([mp.mpf(float(x)) for x in base[0]], [mp.mpf(float(x)) for x in base[1]])
        E1, E2 = [mp.mpf(float(x)) for x in e1], [mp.mpf(float(x)) for x in e2]

        def eqs(*x):
            par = _param(mp, B, E1, E2, x[:5])
            return [_e(mp, *par, p) - (x[6] if sg > 0 else x[5]) for p, sg in zip(C, SIDES)]

        x0 = [0, 0, 0, 0, mp.mpf(psi), mp.mpf(c_mid - w / 2), mp.mpf(c_mid + w / 2)]
        sol = mp.findroot(eqs, x0, tol=mp.mpf(10) ** -150, maxsteps=100)
        x = [sol[i] for i in range(7)]
        G = _multipliers(mp, B, E1, E2, x[:5], list(zip(C, SIDES)), mp.mpf(10) ** -35)
        lam = mp.lu_solve(mp.matrix(G), mp.matrix([0, 0, 0, 0, 0, 1, 1]))
        if min(lam) <= 0:
            raise GenerationError("a contact's multiplier is not positive after rounding")
        a, d, ps = _param(mp, B, E1, E2, x[:5])
        lo, hi = x[5], x[6]
        for i in range(len(P)):
            if i in contact_pos:
                continue
            ei = _e(mp, a, d, ps, P[i])
            if not (lo + mp.mpf(m) / 2 < ei < hi - mp.mpf(m) / 2):
                raise GenerationError("a point is not inside the zone by the margin after rounding")
        if ps <= 0:
            raise GenerationError("the apex angle is not positive after rounding")
        nd = mp.sqrt(sum(v * v for v in d))
        dh = [v / nd for v in d]                 # toward increasing radius (ψ > 0)
        c0 = [mp.mpf(str(v)) for v in centroid([[Decimal(x) for x in p] for p in strings])]
        tt = sum((c0[k] - a[k]) * dh[k] for k in range(3))
        point = [a[k] + tt * dh[k] for k in range(3)]
        radius = (lo + hi) / (2 * mp.cos(ps)) + tt * mp.tan(ps)
        ext = max(abs(v - ci) for p in P for v, ci in zip(p, c0))
        return truth_strings({"point": point, "direction": dh, "radius": radius,
                              "apex_angle_deg": 2 * ps * 180 / mp.pi, "zone": hi - lo},
                             ("point",), ("direction",), ext)


CONSTRUCTIONS = {"minimum_zone": construct_minimum_zone}
