"""Minimum-zone plane (flatness) datasets by construction, with their exact optimum.

Two contact patterns, both built on the published decimal grid so that every
contact lies *exactly* on its plane of the zone:

* **face–vertex**: three bottom contacts B1, B2 = B1 + 4·D1, B3 = B1 + 4·D2
  (D1, D2 grid vectors spanning the plate) and a top contact T that projects
  inside the triangle B1 B2 B3 (optionally a tied second one, T + D1, also
  projecting inside);
* **edge–edge**: a bottom edge B1, B2 = B1 + 2·D1 and a top edge T1,
  T2 = T1 + 2·D2 whose projections cross (optionally a tied third contact
  B1 + D1 + D2 on the bottom plane); the zone's normal is D1 × D2.

Every other point lies strictly inside the slab by a margin, checked exactly
after rounding.

Why the slab is the global optimum (independent of the solver): the points
lie in the slab, so their minimum width is at most its width w; they contain
the tetrahedron of the four pattern contacts, whose minimum width is the
smallest of its four face–vertex heights and its three opposite-edge widths
(Houle & Toussaint 1988), each evaluated exactly as the tetrahedron's width in
that direction.  The pattern's own candidate is w, and the construction checks
exactly that the other six are strictly larger; so the minimum width is w, in
the slab's direction only.  The truth is computed from the contacts at 80
digits (mpmath), published with 60 significant digits; the point is the foot
of the frame origin on the middle plane.  Planes as in
seed 002 (Eberly) §3.2.
"""
from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import mpmath as mp
import numpy as np

from reference.datasets.contacts.common import Construction
from reference.datasets.contacts.line2d import (
    canonical, common_margin, grid_vector, loguniform, settings, shuffled, truth_strings,
)
from reference.errors import GenerationError, InputError
from reference.numerics.numbers import centroid

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "tetrahedron_widths"]

ASPECT = {"lower": (0.5, 1.0), "average": (0.3, 1.0), "higher": (0.02, 0.1)}
# the share of each pattern per level: (face–vertex, tied face–vertex, edge–edge, tied edge–edge)
PATTERNS = {"lower": (1.0, 0.0, 0.0, 0.0), "average": (0.4, 0.2, 0.3, 0.1), "higher": (0.2, 0.3, 0.3, 0.2)}


def _sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def _add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def _mul(k, a):
    return tuple(k * x for x in a)


def _crs(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _f(v):
    return np.array([float(x) for x in v])


def tetrahedron_widths(P) -> list:
    """The tetrahedron's width² in each of its 7 candidate directions: (width², normal, name)."""
    out = []
    faces = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
    for f in faces:
        n = _crs(_sub(P[f[1]], P[f[0]]), _sub(P[f[2]], P[f[0]]))
        out.append((n, "face " + "".join(map(str, f))))
    for (a, b), (c, d) in (((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))):
        n = _crs(_sub(P[b], P[a]), _sub(P[d], P[c]))
        out.append((n, f"edges {a}{b}-{c}{d}"))
    res = []
    for n, name in out:
        if n == (0, 0, 0):
            continue
        vals = [_dot(n, p) for p in P]
        res.append((Fraction((max(vals) - min(vals)) ** 2, 1) / _dot(n, n), n, name))
    return res


def _frame(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    return Q[:, 0], Q[:, 1], Q[:, 2]


def _attempt(rng, level, st, n_points, decimals, pattern):
    step = 10.0 ** -decimals
    L = loguniform(rng, *st["size"])
    w = max(L * loguniform(rng, *st["zone"]), 2000 * step)
    aspect = loguniform(rng, *ASPECT[level])
    L = max(L, 40 * w / aspect)
    A, B = L / 2, aspect * L / 2
    m = common_margin(st, w, decimals)
    u1, u2, v = _frame(rng)
    centre = rng.uniform(*st["position"], size=3)
    if pattern in (0, 1):
        D1 = grid_vector(u1 * (A / 2), decimals)
        D2 = grid_vector(u1 * (A / 4) + u2 * (B / 2), decimals)
        B1 = grid_vector(centre - u1 * A - u2 * B - v * (w / 2), decimals)
        a0, b0 = rng.uniform(0.9, 1.4), rng.uniform(0.9, 1.4)
        T = grid_vector(_f(B1) + a0 * _f(D1) + b0 * _f(D2) + v * w, decimals)
        bottom = [B1, _add(B1, _mul(4, D1)), _add(B1, _mul(4, D2))]
        top = [T] + ([_add(T, D1)] if pattern == 1 else [])
        tetra = bottom + [T]
        own = "face 012"
        kind = "a top vertex projecting inside a bottom triangle" + (" (and a tied second one)" if pattern == 1 else "")
    else:
        beta = rng.uniform(-0.1 * B, 0.1 * B)
        alpha = rng.uniform(-0.3 * A, 0.3 * A)
        D1 = grid_vector(u1 * (0.9 * A) + u2 * (0.05 * B * rng.uniform(-1, 1)), decimals)
        D2 = grid_vector(u2 * (0.9 * B) + u1 * (0.05 * A * rng.uniform(-1, 1)), decimals)
        B1 = grid_vector(centre + u2 * beta - _f(D1) - v * (w / 2), decimals)
        T1 = grid_vector(centre + u1 * alpha - _f(D2) + v * (w / 2), decimals)
        bottom = [B1, _add(B1, _mul(2, D1))] + ([_add(_add(B1, D1), D2)] if pattern == 3 else [])
        top = [T1, _add(T1, _mul(2, D2))]
        tetra = bottom[:2] + top
        own = "edges 01-23"
        kind = "a bottom edge and a top edge with crossing projections" + (
            " (and a tied third contact)" if pattern == 3 else "")
    n = _crs(D1, D2)
    H = _dot(n, _sub(top[0], B1))
    if H == 0:
        raise GenerationError("the top contact lies on the bottom plane")
    if H < 0:
        n, H = tuple(-x for x in n), -H
    for p in bottom + top:
        h = _dot(n, _sub(p, B1))
        if h not in (0, H):
            raise GenerationError("a contact is off its plane")      # pragma: no cover - exact by construction
    widths = tetrahedron_widths(tetra)
    mine = [x for x in widths if x[2] == own]
    others = [x for x in widths if x[2] != own]
    if not mine or any(o[0] <= mine[0][0] for o in others):
        return None
    n_contacts = len(bottom) + len(top)
    if n_points < n_contacts:
        raise InputError(f"a minimum-zone plane construction needs at least {n_contacts} points, got {n_points}")
    nf = _f(n) / math.sqrt(float(_dot(n, n)))
    Bf = _f(B1)
    inner = []
    while len(inner) < n_points - n_contacts:
        X = centre + rng.uniform(-A, A) * u1 + rng.uniform(-B, B) * u2
        s = rng.uniform(m, w - m)
        p = grid_vector(X + (s - float(np.dot(nf, X - Bf))) * nf, decimals)
        h = _dot(n, _sub(p, B1))
        if 0 < h < H:
            inner.append(p)
    strings, where = shuffled(rng, bottom + top + inner, n_contacts, decimals)
    contacts = tuple(sorted(where))
    zone = float(H) / math.sqrt(float(_dot(n, n)))
    return Construction(
        points=tuple(tuple(p) for p in strings),
        truth=_truth(strings, n, B1, H),
        contacts=contacts,
        description=(f"A minimum-zone plane of zone {zone:.3g} over a {L:.3g} × {2 * B:.3g} plate: {kind}, "
                     f"{n_points - n_contacts} points inside by at least {m:.2g}."),
    )


def construct_minimum_zone(rng: np.random.Generator, level: str, n_points: int, decimals: int) -> Construction:
    """A point set whose minimum-zone slab is known exactly (see the module text)."""
    st = settings(level)
    pattern = int(rng.choice(4, p=PATTERNS[level]))
    for _ in range(20):
        con = _attempt(rng, level, st, n_points, decimals, pattern)
        if con is not None:
            return con
    raise GenerationError("no draw gave a contact tetrahedron whose minimum width is the zone's")


def _truth(strings, n, B1, H) -> dict:
    c0 = centroid([[Decimal(x) for x in p] for p in strings])
    with mp.workdps(80):
        nn = [mp.mpf(x.numerator) / x.denominator for x in n]
        cn = canonical(nn)
        flip = cn != nn
        norm = mp.sqrt(sum(x * x for x in cn))
        unit = [x / norm for x in cn]
        b = [mp.mpf(x.numerator) / x.denominator for x in B1]
        zone = (mp.mpf(H.numerator) / H.denominator) / norm
        # the middle plane: n̂·x = n̂·B1 + zone/2 before the sign flip
        off = sum(x * y for x, y in zip(unit, b)) + (-zone / 2 if flip else zone / 2)
        c = [mp.mpf(str(x)) for x in c0]
        t = sum(x * y for x, y in zip(unit, c)) - off
        point = [ci - t * ui for ci, ui in zip(c, unit)]
        ext = max(abs(mp.mpf(x) - ci) for p in strings for x, ci in zip(p, c))
        return truth_strings({"point": point, "normal": unit, "zone": zone}, ("point",), ("normal",), ext)


CONSTRUCTIONS = {"minimum_zone": construct_minimum_zone}
