"""Minimum-zone line2d datasets by construction, with their exact optimum.

The points are built on the published decimal grid from the start, so that the
contacts lie *exactly* on the two boundary lines of the zone: two bottom
contacts B1 and B2 = B1 + 2D (D a grid vector along the line), one top contact
T (optionally a second one T + D, a tied contact) whose projection falls
strictly between B1 and B2, and every other point strictly inside the strip by
a margin, checked exactly after rounding.

Why the strip is the global optimum (independent of the solver): the points
lie in the strip, so their minimum width is at most its width w; they contain
the triangle B1 B2 T, whose minimum width is its smallest altitude, the one on
its longest side — the base B1 B2 when |B1 B2| is strictly the longest side,
which is checked exactly — and that altitude is w.  So the minimum width is w,
and it is attained only in the strip's direction (any other direction is wider
for the triangle).  The truth is computed from the contacts at 80 digits
(mpmath) and published with 60 significant digits; the point is the foot of
the frame origin (:func:`reference.numerics.numbers.centroid`) on the middle
line.  Lines as in seed 002 (Eberly) §3.1.
"""
from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import mpmath as mp
import numpy as np

from reference.datasets.contacts.common import Construction
from reference.errors import GenerationError, InputError
from reference.numerics.numbers import centroid, decimals_for, fixed

__all__ = ["CONSTRUCTIONS", "construct_minimum_zone", "LEVEL_SETTINGS", "grid", "grid_vector", "shuffled",
           "truth_strings", "fractions_of"]

TRUTH_DIGITS = 60

# per level: the feature's size, its position, the zone relative to the size,
# the interior margin relative to the zone (None: a few grid steps, nearly tied
# contacts), and how often the contact set has a tied extra contact
LEVEL_SETTINGS = {
    "lower": {"size": (10.0, 100.0), "position": (0.0, 100.0), "zone": (1e-3, 1e-2), "margin": 0.2, "tied": 0.0},
    "average": {"size": (1.0, 500.0), "position": (0.0, 1000.0), "zone": (1e-4, 1e-2), "margin": 0.02, "tied": 0.5},
    "higher": {"size": (1.0, 20.0), "position": (500.0, 1000.0), "zone": (1e-5, 1e-3), "margin": None, "tied": 0.5},
}


def settings(level: str) -> dict:
    try:
        return LEVEL_SETTINGS[level]
    except KeyError:
        raise InputError(f"unknown difficulty {level!r}; known: {', '.join(LEVEL_SETTINGS)}") from None


def loguniform(rng, lo, hi) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def grid(x: float, decimals: int) -> Fraction:
    """x rounded to the published decimals, as an exact fraction."""
    return Fraction(Decimal(repr(float(x))).quantize(Decimal(1).scaleb(-decimals)))


def grid_vector(v, decimals: int) -> tuple:
    return tuple(grid(x, decimals) for x in v)


def text(x: Fraction, decimals: int) -> str:
    d = Decimal(x.numerator) / Decimal(x.denominator)
    return format(d.quantize(Decimal(1).scaleb(-decimals)), "f")


def shuffled(rng, pts, n_contacts: int, decimals: int):
    """The points in a random order, as published decimal strings, and where the first ``n_contacts`` went.

    ``pts``: exact grid points (fractions), the contacts first.  Returns the
    strings and the contacts' new indices, in the contacts' order.
    """
    order = rng.permutation(len(pts))
    where = {int(j): k for k, j in enumerate(order)}
    strings = [[text(x, decimals) for x in pts[i]] for i in order]
    return strings, [where[i] for i in range(n_contacts)]


def fractions_of(points) -> list:
    return [tuple(Fraction(Decimal(c)) for c in p) for p in points]


def size_and_zone(rng, st, step: float) -> tuple[float, float]:
    """The feature's size and zone: the zone at least 2000 grid steps (so that rounding is
    small beside it), the size at least 20 zones (a strip, not a blob)."""
    L = loguniform(rng, *st["size"])
    w = max(L * loguniform(rng, *st["zone"]), 2000 * step)
    return max(L, 20 * w), w


def common_margin(st, w: float, decimals: int) -> float:
    step = 10.0 ** -decimals
    m = 25 * step if st["margin"] is None else max(st["margin"] * w, 25 * step)
    if m >= 0.4 * w:
        raise InputError(f"a zone of {w:.3g} is too thin for {decimals} decimals")
    return m


def truth_strings(values: dict, position_names, direction_names, c_extent) -> dict:
    """mpmath values (80 digits) to decimal strings with 60 significant digits (positions at the data's extent)."""
    out = {}
    for name, val in values.items():
        vec = val if isinstance(val, list) else [val]
        if name in position_names:
            scale = max(max(abs(x) for x in vec), c_extent)
        elif name in direction_names:
            scale = mp.mpf(1)
        else:
            scale = max(abs(x) for x in vec) or mp.mpf(1)
        places = decimals_for(scale, TRUTH_DIGITS)
        strs = [fixed(x, places) for x in vec]
        out[name] = strs if isinstance(val, list) else strs[0]
    return out


def canonical(v: list) -> list:
    big = max(range(len(v)), key=lambda i: (abs(v[i]), -i))
    return [-x for x in v] if v[big] < 0 else list(v)


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def construct_minimum_zone(rng: np.random.Generator, level: str, n_points: int, decimals: int) -> Construction:
    """A point set whose minimum-zone strip is known exactly (see the module text)."""
    st = settings(level)
    tied = bool(rng.uniform() < st["tied"])
    n_contacts = 4 if tied else 3
    if n_points < n_contacts:
        raise InputError(f"a minimum-zone line2d construction needs at least {n_contacts} points, got {n_points}")
    step = 10.0 ** -decimals
    L, w = size_and_zone(rng, st, step)
    m = common_margin(st, w, decimals)
    phi = rng.uniform(0, 2 * math.pi)
    u = np.array([math.cos(phi), math.sin(phi)])
    v = np.array([-u[1], u[0]])
    centre = rng.uniform(*st["position"], size=2)
    D = grid_vector(u * L / 2, decimals)
    B1 = grid_vector(centre - u * L / 2 - v * w / 2, decimals)
    B2 = tuple(b + 2 * d for b, d in zip(B1, D))
    tT = rng.uniform(0.15, 0.85) if tied else rng.uniform(0.3, 1.7)
    T = grid_vector(np.array([float(x) for x in B1]) + tT * np.array([float(x) for x in D]) + w * v, decimals)
    contacts = [B1, B2, T] + ([tuple(t + d for t, d in zip(T, D))] if tied else [])
    # the exact strip: cross(D, p − B1) ∈ [0, H]
    H = _cross(D, tuple(t - b for t, b in zip(T, B1)))
    if H <= 0:
        raise GenerationError("the top contact is not above the base line")
    DD = D[0] ** 2 + D[1] ** 2
    base2 = 4 * DD
    for Tk in (T,):
        for B in (B1, B2):
            if (Tk[0] - B[0]) ** 2 + (Tk[1] - B[1]) ** 2 >= base2:
                raise GenerationError("the base is not the triangle's longest side")
    inner = []
    Bf = np.array([float(x) for x in B1])
    Df = np.array([float(x) for x in D])
    while len(inner) < n_points - n_contacts:
        t = rng.uniform(0.0, 2.0)
        s = rng.uniform(m, w - m)
        p = grid_vector(Bf + t * Df + s * v, decimals)
        h = _cross(D, tuple(a - b for a, b in zip(p, B1)))
        if 0 < h < H:
            inner.append(p)
    strings, where = shuffled(rng, contacts + inner, n_contacts, decimals)
    contact_idx = tuple(sorted(where))
    truth = _truth(strings, D, B1, H)
    return Construction(
        points=tuple(tuple(p) for p in strings),
        truth=truth,
        contacts=contact_idx,
        description=(f"A minimum-zone line2d of zone {float(H) / math.sqrt(DD):.3g} over a length of {L:.3g}: two "
                     f"contacts at the ends of one boundary line and {'two' if tied else 'one'} on the other "
                     f"projecting between them, {n_points - n_contacts} points inside by at least {m:.2g}."),
    )


def _truth(strings, D, B1, H) -> dict:
    c0 = centroid([[Decimal(x) for x in p] for p in strings])
    with mp.workdps(80):
        d = canonical([mp.mpf(D[0].numerator) / D[0].denominator, mp.mpf(D[1].numerator) / D[1].denominator])
        flip = d[0] * D[0] < 0 or d[1] * D[1] < 0
        nd = mp.sqrt(d[0] ** 2 + d[1] ** 2)
        u = [x / nd for x in d]
        nrm = [-u[1], u[0]]
        b = [mp.mpf(x.numerator) / x.denominator for x in B1]
        zone = (mp.mpf(H.numerator) / H.denominator) / nd
        # the middle line: cross(D, x − B1) = H/2, i.e. n̂·x = n̂·B1 ± zone/2 (sign with the flip)
        off = nrm[0] * b[0] + nrm[1] * b[1] + (-zone / 2 if flip else zone / 2)
        c = [mp.mpf(str(x)) for x in c0]
        t = nrm[0] * c[0] + nrm[1] * c[1] - off
        point = [c[0] - t * nrm[0], c[1] - t * nrm[1]]
        ext = max(abs(mp.mpf(x) - ci) for p in strings for x, ci in zip(p, c))
        return truth_strings({"point": point, "direction": u, "zone": zone}, ("point",), ("direction",), ext)


CONSTRUCTIONS = {"minimum_zone": construct_minimum_zone}
