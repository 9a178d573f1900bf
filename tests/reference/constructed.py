"""Exact decimal point sets whose least-squares minimiser is known by symmetry.

Points are built as p = c + t·d + α·u + β·w with integer vectors d, u, w that
are mutually orthogonal and decimal c, t, α, β, so every coordinate is an
exact decimal.  Each level t carries the four points (±α, ±β): the set is
mapped onto itself by the two reflections u → −u and w → −w, which fix the
line c + t·d.  The objective is invariant under both, so a unique minimiser of
an axis-symmetric feature has that line as its axis, and what remains (a
radius, or the line in the (h, ρ) plane for a cone) has a closed form that
mpmath evaluates to any precision.
"""
from __future__ import annotations

from decimal import Decimal

import numpy as np
from mpmath import mp

# name -> (d, u, w): mutually orthogonal integer vectors
FRAMES = {
    "x": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "y": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    "z": ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    "45deg": ((1, 1, 0), (1, -1, 0), (0, 0, 1)),
    "random": ((2, 3, 6), (3, -6, 2), (6, 2, -3)),
}

FRAMES_2D = {
    "x": ((1, 0), (0, 1)),
    "y": ((0, 1), (1, 0)),
    "45deg": ((1, 1), (-1, 1)),
    "random": ((3, 4), (-4, 3)),
}


def D(x) -> Decimal:
    return Decimal(str(x))


def combine(c, terms):
    """c + Σ s·v with decimal scalars s and integer vectors v, as decimal strings."""
    out = [D(x) for x in c]
    for s, v in terms:
        out = [o + D(s) * vi for o, vi in zip(out, v)]
    return [str(o) for o in out]


def symmetric_levels(c, frame, levels):
    """Points at c + t d ± α u ± β w for every (t, [(α, β), ...]) in ``levels``."""
    d, u, w = frame
    pts = []
    for t, pairs in levels:
        for a, b in pairs:
            for sa in (1, -1):
                for sb in (1, -1):
                    pts.append(combine(c, [(t, d), (sa * D(a), u), (sb * D(b), w)]))
    return pts


def mp_vec(v):
    return [mp.mpf(str(x)) for x in v]


def mp_unit(v):
    v = mp_vec(v)
    n = mp.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def radial_distances(frame, levels):
    """(h, ρ) of every point relative to c, in mpmath, in the order of symmetric_levels."""
    d, u, w = frame
    nd, nu, nw = (mp.sqrt(sum(mp.mpf(x) ** 2 for x in v)) for v in (d, u, w))
    hs, rhos = [], []
    for t, pairs in levels:
        for a, b in pairs:
            rho = mp.sqrt((mp.mpf(str(a)) * nu) ** 2 + (mp.mpf(str(b)) * nw) ** 2)
            for _ in range(4):
                hs.append(mp.mpf(str(t)) * nd)
                rhos.append(rho)
    return hs, rhos


def foot_on_line(p, c, direction):
    """The foot of p on the line c + t·direction (mpmath)."""
    n = mp_unit(direction)
    diff = [mp.mpf(str(a)) - mp.mpf(str(b)) for a, b in zip(p, c)]
    t = sum(x * y for x, y in zip(diff, n))
    return [mp.mpf(str(ci)) + t * ni for ci, ni in zip(c, n)], t


def assert_within_bound(published, bound, exact, what=""):
    """|published − exact| ≤ bound for a scalar or a vector entry of a FitResult."""
    if isinstance(published, list):
        for k, (p, b, e) in enumerate(zip(published, bound, exact)):
            assert_within_bound(p, b, e, f"{what}[{k}]")
        return
    err = abs(mp.mpf(published) - mp.mpf(exact))
    assert err <= mp.mpf(bound), f"{what}: error {mp.nstr(err, 5)} exceeds bound {bound}"


def same_sign_as(vec, ref):
    """``ref`` flipped to the sign of ``vec`` (directions whose sign is free)."""
    dot = sum(mp.mpf(a) * b for a, b in zip(vec, ref))
    return ref if dot >= 0 else [-x for x in ref]


def as_float(points):
    return np.array([[float(x) for x in p] for p in points])


def solve_from(name, points, start):
    """Float64 solve of ``name`` on ``points`` (centred as fit() does) from canonical ``start``.

    ``start`` is in the data's own frame; returns (FloatSolution, feature, X, c0).
    """
    from reference.fitting.fit import prepare_points
    from reference.geometry import get_feature

    feat = get_feature(name)
    _, c0, _, X = prepare_points(points, feat.dim)
    params = {}
    for k, v in start.items():
        if isinstance(v, (list, tuple, np.ndarray)):
            v = np.array(v, dtype=float)
            if k in feat.position_entries:
                v = v - np.array([float(x) for x in c0])
        params[k] = v
    params = feat.orient(params)
    chart = feat.chart_for(params)
    q0 = feat.from_canonical(params, chart)
    size = float(np.max(np.abs(X)))
    return feat.solve_float(X, q0, chart, feat.scales(q0, size)), feat, X, c0
