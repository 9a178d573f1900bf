"""Minimum-zone line3d datasets by construction (the narrowest cylinder around a line).

Five contacts on a cylinder of radius R around the axis a + t·u, at axial
positions tᵢ and radial directions vᵢ, are a local optimum of the minimax
problem when the optimality conditions Σ λᵢ vᵢ = 0, Σ λᵢ tᵢ vᵢ = 0 (the
gradients of the squared distances with respect to moving and tilting the
axis, each −2R times these) hold with every λᵢ > 0.  The construction draws
the tᵢ (two of them at the ends of the length) and the angles until the one
null vector of that 4×5 system has all components of one sign and none small;
every other point lies inside the cylinder by a margin.  After rounding to the
published decimals the contacts leave the cylinder slightly, so the truth is
recomputed: the five equations "equal distance to the line" solved at 80
digits by mpmath's Newton iteration (independently of the solver's KKT
system), the multipliers re-checked positive and every other point checked
inside by at least half the margin.  The optimum is local: no argument
excludes a thinner cylinder around a very different axis, but for points along
a segment much longer than the zone there is none nearby to find.
"""
from __future__ import annotations

import math
from decimal import Decimal

import mpmath as mp
import numpy as np

from reference.datasets.contacts.common import Construction
from reference.datasets.contacts.line2d import (
    canonical, common_margin, grid_vector, settings, shuffled, size_and_zone, truth_strings,
)
from reference.errors import GenerationError, InputError
from reference.numerics.numbers import centroid

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "enclosing_axis", "pattern"]

N_CONTACTS = 5


def _frame(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q[:, 0], Q[:, 1], Q[:, 2]


def pattern(rng, L):
    """Axial positions (two at the ends) and angles of five contacts whose multipliers are positive."""
    for _ in range(500):
        t = np.concatenate([[-L / 2, L / 2], rng.uniform(-L / 2, L / 2, size=3)])
        phi = rng.uniform(0, 2 * np.pi, size=5)
        M = np.vstack([np.cos(phi), np.sin(phi), t * np.cos(phi), t * np.sin(phi)])
        lam = np.linalg.svd(M)[2][-1]
        lam = lam * np.sign(lam.sum())
        if lam.min() > 0.05 * lam.max():
            return t, phi, lam / lam.sum()
    raise GenerationError("no contact pattern with positive multipliers was drawn")


def _mpf(s):
    return mp.mpf(s)


def _dist2(a, u, p):
    w = [pi - ai for pi, ai in zip(p, a)]
    wu = sum(x * y for x, y in zip(w, u))
    return sum(x * x for x in w) - wu * wu / sum(x * x for x in u)


def construct_minimum_zone(rng: np.random.Generator, level: str, n_points: int, decimals: int) -> Construction:
    """A point set with a known locally optimal minimum-zone cylinder (see the module text)."""
    st = settings(level)
    if n_points < N_CONTACTS:
        raise InputError(f"a minimum-zone line3d construction needs at least {N_CONTACTS} points, got {n_points}")
    step = 10.0 ** -decimals
    L, w = size_and_zone(rng, st, step)
    R = w / 2
    m = common_margin(st, w, decimals) / 2
    u, e1, e2 = _frame(rng)
    centre = rng.uniform(*st["position"], size=3)
    t, phi, _ = pattern(rng, L)
    contacts = [grid_vector(centre + ti * u + R * (math.cos(f) * e1 + math.sin(f) * e2), decimals)
                for ti, f in zip(t, phi)]
    inner = []
    while len(inner) < n_points - N_CONTACTS:
        ti = rng.uniform(-L / 2, L / 2)
        rho = (R - 2 * m) * math.sqrt(rng.uniform(0, 1))
        f = rng.uniform(0, 2 * math.pi)
        inner.append(grid_vector(centre + ti * u + rho * (math.cos(f) * e1 + math.sin(f) * e2), decimals))
    strings, where = shuffled(rng, contacts + inner, N_CONTACTS, decimals)
    contact_idx = tuple(sorted(where))
    truth = _truth(strings, contact_idx, centre, u, e1, e2, R, m)
    return Construction(
        points=tuple(tuple(p) for p in strings),
        truth=truth,
        contacts=contact_idx,
        description=(f"A minimum-zone line3d (straightness in space) of zone {w:.3g} over a length of {L:.3g}: five "
                     f"contacts on the cylinder, two at its ends, with positive multipliers, "
                     f"{n_points - N_CONTACTS} points inside by at least {m:.2g}."),
    )


def _truth(strings, contact_idx, centre, u, e1, e2, R, m) -> dict:
    with mp.workdps(80):
        point, dh, s, ext = enclosing_axis(strings, contact_idx, centre, u, e1, e2, R, m)
        return truth_strings({"point": point, "direction": dh, "zone": 2 * mp.sqrt(s)}, ("point",),
                             ("direction",), ext)


def enclosing_axis(strings, contact_idx, centre, u, e1, e2, R, m, outside: bool = False):
    """The axis and R² of the cylinder through the rounded contacts, at 80 digits, re-checked.

    Returns (point, unit direction, R², the data's extent about its centroid)
    as mpmath numbers; raises GenerationError when a multiplier is not
    positive or a point is not inside by half the margin m (``outside``: not
    outside by half the margin — the inscribed cylinder, whose optimality
    conditions are the same system).  Shared with the cylinder's constructions.
    """
    with mp.workdps(80):
        P = [[_mpf(x) for x in p] for p in strings]
        C = [P[i] for i in contact_idx]
        c = [mp.mpf(float(x)) for x in centre]
        U, E1, E2 = ([mp.mpf(float(x)) for x in v] for v in (u, e1, e2))

        def line(x):
            a = [c[k] + x[0] * E1[k] + x[1] * E2[k] for k in range(3)]
            d = [U[k] + x[2] * E1[k] + x[3] * E2[k] for k in range(3)]
            return a, d

        def eqs(*x):
            a, d = line(x)
            return [_dist2(a, d, p) - x[4] for p in C]

        sol = mp.findroot(eqs, [0, 0, 0, 0, mp.mpf(R) ** 2], tol=mp.mpf(10) ** -150, maxsteps=100)
        x = [sol[i] for i in range(5)]
        a, d = line(x)
        s = x[4]
        # multipliers: the gradients of the five squared distances in (x0..x3), with Σλ = 1
        G = mp.matrix(5, 5)
        for i, p in enumerate(C):
            for j in range(4):
                h = mp.mpf(10) ** -40
                xp = list(x)
                xp[j] += h
                xm = list(x)
                xm[j] -= h
                G[j, i] = (_dist2(*line(xp), p) - _dist2(*line(xm), p)) / (2 * h)
            G[4, i] = 1
        lam = mp.lu_solve(G, mp.matrix([0, 0, 0, 0, 1]))
        if min(lam) <= 0:
            raise GenerationError("a contact's multiplier is not positive after rounding")
        inside = [i for i in range(len(P)) if i not in contact_idx]
        if outside:
            if inside and min(_dist2(a, d, P[i]) for i in inside) <= (mp.sqrt(s) + mp.mpf(m) / 2) ** 2:
                raise GenerationError("a point is not outside the cylinder by the margin after rounding")
        elif inside and max(_dist2(a, d, P[i]) for i in inside) >= (mp.sqrt(s) - mp.mpf(m) / 2) ** 2:
            raise GenerationError("a point is not inside the zone by the margin after rounding")
        dd = canonical(d)
        nd = mp.sqrt(sum(v * v for v in dd))
        dh = [v / nd for v in dd]
        c0 = [mp.mpf(str(v)) for v in centroid([[Decimal(x) for x in p] for p in strings])]
        tt = sum((c0[k] - a[k]) * dh[k] for k in range(3))
        point = [a[k] + tt * dh[k] for k in range(3)]
        ext = max(abs(x - ci) for p in P for x, ci in zip(p, c0))
        return point, dh, s, ext


CONSTRUCTIONS = {"minimum_zone": construct_minimum_zone}
