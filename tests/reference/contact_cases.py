"""Helpers for the contact-based criteria's tests (test_minimax_*.py): constructed cases, their checks, rigid motions.

The constructions are :data:`reference.datasets.contacts.CONSTRUCTIONS`' builders; every helper here checks a
solver's :class:`~reference.fitting.minimax.common.ContactSolution` against what was built, from the published
strings at 60–80 digits (independently of the solver's own arithmetic).
"""
from __future__ import annotations

from decimal import Decimal

import mpmath as mp
import numpy as np
import pytest


def certified_digits(sol, points, position="point", direction="direction") -> int:
    """⌊log₁₀(scale/bound)⌋ over every entry, with the scales of docs/conventions.md."""
    with mp.workdps(60):
        dim = len(points[0])
        c = [sum(mp.mpf(p[i]) for p in points) / len(points) for i in range(dim)]
        extent = max(abs(mp.mpf(x) - ci) for p in points for x, ci in zip(p, c))
        out = []
        for name, vals in sol.parameters.items():
            vec = vals if isinstance(vals, list) else [vals]
            bnds = sol.bounds[name] if isinstance(vals, list) else [sol.bounds[name]]
            if name == position:
                scale = max(max(abs(mp.mpf(v)) for v in vec), extent)
            elif name == direction:
                scale = mp.mpf(1)
            else:
                scale = max(abs(mp.mpf(v)) for v in vec)
            for b in bnds:
                out.append(10**6 if mp.mpf(b) == 0 else int(mp.floor(mp.log10(scale / mp.mpf(b)))))
        return min(out)


def assert_within_truth(sol, truth, scale):
    """|published − truth| ≤ bound for every entry (the truth has 60 digits: 1e-55 of slack at ``scale``)."""
    with mp.workdps(80):
        for name, vals in sol.parameters.items():
            vec = vals if isinstance(vals, list) else [vals]
            bnds = sol.bounds[name] if isinstance(vals, list) else [sol.bounds[name]]
            tru = truth[name] if isinstance(vals, list) else [truth[name]]
            for v, b, t in zip(vec, bnds, tru):
                err = abs(mp.mpf(v) - mp.mpf(t))
                assert err <= mp.mpf(b) + mp.mpf(10) ** -55 * scale, (name, v, b, t)


def construction(feature_constructions, level, seed, n=None, decimals=None):
    """``feature_constructions["minimum_zone"]`` (or any builder put under that key) drawn from seed 1000 + seed."""
    rng = np.random.default_rng(1000 + seed)
    n = n or int(rng.integers(5, 80))
    decimals = decimals or int(rng.integers(3, 8))
    return feature_constructions["minimum_zone"](rng, level, n, decimals)


# an exact rotation (quaternion (2, 1, 0, 0) then (1, 0, 2, 0), each of norm² 5): decimals stay decimals
def _quat(a, b, c, d):
    n = Decimal(a * a + b * b + c * c + d * d)
    R = [[a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
         [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
         [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d]]
    return [[Decimal(x) / n for x in row] for row in R]


def rigid(pts, shift):
    """3D points (decimal strings) rotated exactly and shifted by ``shift``."""
    R1, R2 = _quat(2, 1, 0, 0), _quat(1, 0, 2, 0)
    out = []
    for p in pts:
        x = [Decimal(v) for v in p]
        y = [sum(R1[i][j] * x[j] for j in range(3)) for i in range(3)]
        z = [sum(R2[i][j] * y[j] for j in range(3)) + Decimal(s) for i, s in zip(range(3), shift)]
        out.append([str(v) for v in z])
    return out


# --- the axial features (line3d, cylinder, cone): one check per kind of test --------------------------------

def constructed(constructions, level, seed, fewest, most):
    """A construction with between ``fewest`` and ``most`` points (drawn from ``seed``), and its points as lists."""
    con = construction(constructions, level, seed, n=int(np.random.default_rng(seed).integers(fewest, most)))
    return con, [list(p) for p in con.points]


def check_constructed(sol, con, pts, *, criterion, n_contacts=None, certificate="Krawczyk", margin=False):
    """A local certificate of exactly the constructed contacts: ``n_contacts`` positive multipliers (or one per
    contact), ≥ 28 certified digits, the truth within the bounds, ``certificate`` named in the sentence and,
    with ``margin``, a positive margin."""
    assert sol.criterion == criterion and sol.optimality == "local"
    assert sol.contacts == con.contacts
    assert len(sol.multipliers) == (n_contacts if n_contacts is not None else len(sol.contacts))
    assert all(Decimal(x) > 0 for x in sol.multipliers)
    assert certified_digits(sol, pts) >= 28
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))
    if margin:
        assert Decimal(sol.margin) > 0
    assert certificate in sol.certificate


def check_rigid_motion(solve, con, names):
    """The solver's ``names`` agree within their bounds, and its contacts are the same, after an exact rigid
    motion of the points (a rotation and a shift of a few hundred)."""
    pts = [list(p) for p in con.points]
    a = solve(pts)
    b = solve(rigid(pts, ("-250.5", "17.25", "3")))
    for name in names:
        assert abs(mp.mpf(a.parameters[name]) - mp.mpf(b.parameters[name])) <= (
            mp.mpf(a.bounds[name]) + mp.mpf(b.bounds[name])), name
    assert a.contacts == b.contacts


def check_refused(solve, points, error, words):
    """``solve(points)`` raises ``error`` with one sentence holding ``words``."""
    with pytest.raises(error) as exc:
        solve(points)
    msg = str(exc.value)
    assert words in msg and msg.count(". ") == 0 and "\n" not in msg


def check_partial_sector(solve, constructions):
    """The first hard-level construction with a partial sector (150°–270°, drawn half the time) is certified with
    its constructed contacts and the truth within the bounds."""
    for seed in range(20):
        con = construction(constructions, "higher", seed, n=25)
        if "360° sector" not in con.description:
            break
    assert "° sector" in con.description and "360° sector" not in con.description
    pts = [list(p) for p in con.points]
    sol = solve(pts)
    assert sol.contacts == con.contacts
    assert_within_truth(sol, con.truth, max(abs(float(x)) for p in pts for x in p))


def axis_distances(points, point, direction):
    """Every point's distance to the axis, at 60 digits, from the published strings (independent of the solver)."""
    with mp.workdps(60):
        a = [mp.mpf(x) for x in point]
        u = [mp.mpf(x) for x in direction]
        nu = mp.sqrt(sum(x * x for x in u))
        u = [x / nu for x in u]
        out = []
        for p in points:
            w = [mp.mpf(x) - ai for x, ai in zip(p, a)]
            t = sum(x * y for x, y in zip(w, u))
            out.append(mp.sqrt(sum(x * x for x in w) - t * t))
        return out


def check_one_sided(sol, pts, *, outside):
    """At 60 digits from the published axis: the contacts lie at the radius and every other point inside it by the
    margin (``outside``: outside it by the margin, which is positive), within the published bounds."""
    with mp.workdps(60):
        d = axis_distances(pts, sol.parameters["point"], sol.parameters["direction"])
        R = mp.mpf(sol.parameters["radius"])
        slack = mp.mpf(sol.bounds["radius"]) + 2 * max(mp.mpf(b) for b in sol.bounds["point"]) + \
            2 * R * max(mp.mpf(b) for b in sol.bounds["direction"]) * 10
        assert max(abs(d[i] - R) for i in sol.contacts) <= slack
        others = [d[i] for i in range(len(pts)) if i not in sol.contacts]
        if outside:
            assert min(others) >= R + mp.mpf(sol.margin) - slack and mp.mpf(sol.margin) > 0
        else:
            assert max(others) <= R - mp.mpf(sol.margin) + slack
