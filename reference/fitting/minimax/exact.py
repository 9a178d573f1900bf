"""Exact rational tools shared by the contact-based solvers of circles and spheres.

The points are read as exact decimals and held as python-flint ``fmpq``
rationals; a centre determined by contacts on one or two concentric spheres is
the solution of a linear system in them (the bisector hyperplanes
``2 (p_j − p_0)·c = |p_j|² − |p_0|²``), so it is rational, and so are the
squared radii.  Square roots (a radius, a zone) are taken in Arb ball
arithmetic, whose balls contain the exact value.

References
----------
seed 000_* §1 (the sphere and its distance); seed 002_* §5 (circles and
spheres fitted to points: the centre as the unknown that the radii follow).
"""
from __future__ import annotations

import math
from decimal import Decimal
from itertools import combinations

import numpy as np
from flint import arb, fmpq, fmpq_mat
from mpmath import mp

from ...errors import DegenerateDataError, InputError
from ...numerics.arith import arb_precision
from ...numerics.numbers import bound_string, decimals_for, to_decimal

__all__ = ["ExactPoints", "read_points", "circumcentre", "sq_dist", "welzl", "barycentric", "Publisher"]


class ExactPoints:
    """The points as rationals (``q``), their float64 copies (``x``) and their extent."""

    def __init__(self, q, x):
        self.q = q
        self.x = x
        self.n, self.dim = x.shape
        # the extent that significant digits of a position refer to: the data's, about their centroid
        # (the least-squares fit's rule, reference.fitting.fit._publish)
        self.extent = max(float(np.max(np.abs(x - x.mean(axis=0)))), 1e-300)


def read_points(points, dim: int, min_points: int, what: str) -> ExactPoints:
    """Exact rationals for the rows of ``points`` (decimal strings or numbers), or one-sentence errors."""
    try:
        rows = list(points)
    except TypeError:
        raise InputError("the points must be a list of coordinate rows") from None
    if len(rows) < min_points:
        raise InputError(f"a {what} needs at least {min_points} points, got {len(rows)}")
    q = []
    for i, row in enumerate(rows):
        try:
            row = list(row)
        except TypeError:
            raise InputError(f"point {i + 1} is not a row of coordinates") from None
        if len(row) != dim:
            raise InputError(f"point {i + 1} has {len(row)} coordinates; a {what} needs {dim}")
        q.append([fmpq(*to_decimal(v, f"coordinate {k + 1} of point {i + 1}").as_integer_ratio()) for k, v in
                  enumerate(row)])
    # float64 copies for the searches (the coordinates are within 1e100, see to_decimal)
    x = np.array([[int(v.p) / int(v.q) for v in r] for r in q], dtype=float)
    return ExactPoints(q, x)


def sq_dist(p, c):
    """|p − c|², exact."""
    return sum(((a - b) ** 2 for a, b in zip(p, c)), fmpq(0))


def circumcentre(pts):
    """The exact centre of the smallest sphere through ``pts`` (k ≤ dim + 1 affinely independent points).

    The centre lies in the points' affine hull: c = p₀ + Σ t_j (p_j − p₀) with
    2 (p_j − p₀)·(c − p₀) = |p_j − p₀|².  Returns None when the points are
    affinely dependent.
    """
    p0 = pts[0]
    if len(pts) == 1:
        return list(p0)
    vs = [[a - b for a, b in zip(p, p0)] for p in pts[1:]]
    k = len(vs)
    G = fmpq_mat(k, k, [2 * sum((a * b for a, b in zip(vs[i], vs[j])), fmpq(0)) for i in range(k) for j in range(k)])
    rhs = fmpq_mat(k, 1, [sum((a * a for a in v), fmpq(0)) for v in vs])
    try:
        t = G.solve(rhs)
    except ZeroDivisionError:
        return None
    return [p0[d] + sum((t[j, 0] * vs[j][d] for j in range(k)), fmpq(0)) for d in range(len(p0))]


def _ball(R):
    if not R:
        return None, fmpq(-1)
    c = circumcentre(R)
    if c is None:
        return None, None
    return c, sq_dist(R[0], c)


def _welzl(P, R, dim):
    """Welzl's recursion on exact points: the smallest ball containing P with R on its boundary."""
    if not P or len(R) == dim + 1:
        return _ball(R)
    p = P[-1]
    c, r2 = _welzl(P[:-1], R, dim)
    if c is not None and sq_dist(p, c) <= r2:
        return c, r2
    return _welzl(P[:-1], R + [p], dim)


def welzl(pts: ExactPoints):
    """The exact minimum enclosing ball (centre, radius²) of all the points.

    Welzl's algorithm (1991) is run on a working set, which is grown by the
    points found outside the working set's ball in an exact check over all
    points until none is: the ball of a subset that contains every point is
    the ball of them all.  The working set starts from float64 extremes.
    """
    x = pts.x
    dim = pts.dim
    mid = (x.max(axis=0) + x.min(axis=0)) / 2
    order = np.argsort(-np.sum((x - mid) ** 2, axis=1), kind="stable")
    work = [int(i) for i in order[: 2 * (dim + 1)]]
    while True:
        P = [pts.q[i] for i in work]
        # a fixed shuffle of the small working set keeps the expected cost linear
        perm = np.random.default_rng(len(work)).permutation(len(P))
        c, r2 = _welzl([P[i] for i in perm], [], dim)
        if c is None:
            raise DegenerateDataError("the points' enclosing ball could not be formed (coincident points)")
        d2 = [sq_dist(p, c) for p in pts.q]
        outside = [i for i in range(pts.n) if d2[i] > r2]
        if not outside:
            return c, r2, d2
        outside.sort(key=lambda i: -float(d2[i]))
        work = work + outside[: 2 * (dim + 1)]


def barycentric(c, pts):
    """Exact λ with Σ λ_k p_k = c and Σ λ_k = 1 for affinely independent ``pts``, or None."""
    k = len(pts)
    dim = len(c)
    if k == 1:
        return [fmpq(1)] if all(a == b for a, b in zip(pts[0], c)) else None
    # solve in the affine coordinates of pts[1:] − pts[0]
    vs = [[a - b for a, b in zip(p, pts[0])] for p in pts[1:]]
    rhs_v = [a - b for a, b in zip(c, pts[0])]
    G = fmpq_mat(k - 1, k - 1, [sum((a * b for a, b in zip(vs[i], vs[j])), fmpq(0)) for i in range(k - 1)
                                for j in range(k - 1)])
    rhs = fmpq_mat(k - 1, 1, [sum((a * b for a, b in zip(vs[i], rhs_v)), fmpq(0)) for i in range(k - 1)])
    try:
        t = G.solve(rhs)
    except ZeroDivisionError:
        return None
    back = [pts[0][d] + sum((t[j, 0] * vs[j][d] for j in range(k - 1)), fmpq(0)) for d in range(dim)]
    if any(a != b for a, b in zip(back, c)):
        return None
    lam = [t[j, 0] for j in range(k - 1)]
    return [1 - sum(lam, fmpq(0))] + lam


def carath_support(c, contacts, pts):
    """A subset of ``contacts`` (≤ dim + 1, affinely independent) whose hull holds c, with its λ ≥ 0, exactly.

    Carathéodory: a point of a convex hull in dimension d lies in the hull of
    at most d + 1 of the points.  Subsets are tried smallest first.
    """
    dim = len(c)
    for k in range(1, dim + 2):
        for sub in combinations(contacts, k):
            lam = barycentric(c, [pts.q[i] for i in sub])
            if lam is not None and all(v >= 0 for v in lam):
                return list(sub), lam
    return None, None


def inscribed_support(Q, simplex, max_on: int):
    """The exact certificate shared by the inscribed circle and sphere through ``dim + 1`` points, or None.

    The centre is the simplex's circumcentre; no point may lie strictly inside
    the circle or sphere; the points on it (at most ``max_on``) get
    multipliers λ ≥ 0, the average of every nonnegative barycentric
    representation of the centre by ``dim + 1`` of them, and at least
    ``dim + 1`` must be positive (the centre strictly inside their simplex:
    no small move of it gives a larger empty ball).  Returns
    ``{"c", "r2", "d2", "on", "lam"}``.
    """
    dim = len(Q[0])
    c = circumcentre([Q[i] for i in simplex])
    if c is None or len(c) != dim:
        return None
    r2 = sq_dist(Q[simplex[0]], c)
    d2 = [sq_dist(p, c) for p in Q]
    if any(v < r2 for v in d2):
        return None
    on = [i for i in range(len(Q)) if d2[i] == r2]
    if len(on) > max_on:
        return None
    total = {i: fmpq(0) for i in on}
    count = 0
    for sub in combinations(on, dim + 1):
        lam = barycentric(c, [Q[i] for i in sub])
        if lam is not None and all(v >= 0 for v in lam):
            count += 1
            for i, v in zip(sub, lam):
                total[i] += v
    if not count:
        return None
    lam = {i: v / count for i, v in total.items()}
    if sum(1 for v in lam.values() if v > 0) < dim + 1:
        return None
    return {"c": c, "r2": r2, "d2": d2, "on": on, "lam": lam}


def q_str(v: fmpq) -> str:
    """A certified lower bound of a rational ≥ 0 (3 significant digits), as :func:`lower_str` gives."""
    if v <= 0:
        return "0"
    with arb_precision(128):
        return lower_str(arb(v))


class Publisher:
    """Decimal strings and verified bounds for rational and Arb values at ``digits`` + 6 significant digits."""

    def __init__(self, digits: int, extent: float):
        self.sig = digits + 6
        self.extent = extent
        self.bits = int((digits + 40) * 3.33) + 64

    def _places(self, mag: float, position: bool) -> int:
        scale = max(mag, self.extent) if position else (mag or self.extent)
        return decimals_for(mp.mpf(scale), self.sig)

    @staticmethod
    def _dec(v: fmpq, places: int) -> fmpq:
        s = v * fmpq(10) ** places if places >= 0 else v / fmpq(10) ** (-places)
        n = (s + fmpq(1, 2)).floor()           # round half up
        return fmpq(n) / fmpq(10) ** places if places >= 0 else fmpq(n) * fmpq(10) ** (-places)

    @staticmethod
    def _text(v: fmpq, places: int) -> str:
        """The decimal ``v`` (a multiple of 10^-places) written exactly, without exponent."""
        n = int(v * fmpq(10) ** places) if places >= 0 else int(v / fmpq(10) ** (-places))
        sign, digits = ("-" if n < 0 else ""), str(abs(n))
        if places <= 0:
            return sign + digits + "0" * (-places) if n else "0"
        digits = digits.rjust(places + 1, "0")
        return (sign if n else "") + digits[:-places] + "." + digits[-places:]

    @staticmethod
    def _bound(b: fmpq) -> str:
        with mp.workdps(60):
            return bound_string(mp.mpf(int(b.p)) / int(b.q))

    def rational(self, v: fmpq, position: bool = False):
        """(decimal string, bound string) for an exact rational."""
        places = self._places(abs(float(int(v.p)) / float(int(v.q))) if v != 0 else 0.0, position)
        d = self._dec(v, places)
        return self._text(d, places), self._bound(abs(d - v))

    def sqrt(self, v: fmpq):
        """(decimal string, bound string) for √v, v ≥ 0 rational (a radius)."""
        return self.ball(lambda: arb(v).sqrt())

    def ball(self, make, position: bool = False):
        """(decimal string, bound string) for the Arb ball ``make()`` computes (it contains the exact value)."""
        with arb_precision(self.bits):
            x = make()
            if not x.is_finite():
                raise DegenerateDataError("a parameter could not be enclosed (the contacts are degenerate)")
            man, exp = x.mid().man_exp()
            mid = fmpq(int(man)) * fmpq(2) ** int(exp) if exp >= 0 else fmpq(int(man), 2 ** (-int(exp)))
            places = self._places(abs(float(x.mid())), position)
            d = self._dec(mid, places)
            err = (arb(d) - x).abs_upper()
            eman, eexp = err.mid().man_exp()
            # abs_upper is an exact upper bound (a ball of radius 0, or with its radius added below)
            up = fmpq(int(eman)) * fmpq(2) ** int(eexp) if eexp >= 0 else fmpq(int(eman), 2 ** (-int(eexp)))
            rman, rexp = err.rad().man_exp()
            up += fmpq(int(rman)) * fmpq(2) ** int(rexp) if rexp >= 0 else fmpq(int(rman), 2 ** (-int(rexp)))
        return self._text(d, places), self._bound(up)


def lower_str(x) -> str:
    """A decimal string ≤ the Arb ball ``x`` (a certified lower bound, 3 significant digits)."""
    lo = x.lower()
    man, exp = lo.mid().man_exp()
    val = float(int(man)) * math.ldexp(1.0, int(exp)) if man != 0 else 0.0
    if val == 0:
        return "0"
    e = math.floor(math.log10(abs(val))) - 2
    m = math.floor(val / 10.0 ** e) - 1       # one unit down covers the float conversion
    return format(Decimal(m).scaleb(e), "g") if m > 0 else "0"


__all__ += ["carath_support", "q_str", "lower_str", "circumscribed", "inscribed_support"]


def circumscribed(points, *, dim: int, feature: str, digits: int):
    """The minimum circumscribed circle or sphere, exact and global (shared by circle2d and sphere).

    The problem min r² subject to |p_i − c|² ≤ r² is convex; its optimality
    conditions (the centre in the convex hull of the contacts, λ ≥ 0, every
    point within r) are proven exactly, so the optimum is global.
    """
    from .common import ContactSolution

    what = "circle" if dim == 2 else "sphere"
    pts = read_points(points, dim, 2, what)
    c, r2, d2 = welzl(pts)
    if r2 == 0:
        raise DegenerateDataError("all points coincide, so the circumscribed " + what + " has radius 0")
    on = [i for i in range(pts.n) if d2[i] == r2]
    sub, lam = carath_support(c, on, pts)
    if sub is None:      # cannot happen for Welzl's ball; refuse rather than publish an unproven answer
        raise DegenerateDataError("the centre of the enclosing " + what + " is not in its contacts' hull")
    pub = Publisher(digits, pts.extent)
    centre = [pub.rational(v, position=True) for v in c]
    radius = pub.sqrt(r2)
    inside = [d2[i] for i in range(pts.n) if d2[i] != r2]
    margin = "0"
    if inside:
        with arb_precision(pub.bits):     # the nearest non-contact to the circle has the largest |p − c|²
            margin = lower_str(arb(r2).sqrt() - arb(max(inside)).sqrt())
    warnings = []
    if len(on) > len(sub):
        warnings.append(f"{len(on)} points lie exactly on the circumscribed {what}; {len(sub)} of them "
                        f"({', '.join(str(i) for i in sub)}) carry the optimality certificate, the others "
                        f"have multiplier 0")
    return ContactSolution(
        feature=feature, criterion="minimum_circumscribed",
        parameters={"center": [s for s, _ in centre], "radius": radius[0]},
        bounds={"center": [b for _, b in centre], "radius": radius[1]},
        optimality="global", contacts=tuple(on),
        multipliers=tuple(q_str(v) for v in lam),
        margin=margin,
        certificate=(f"exact: the centre is a convex combination (λ ≥ 0, exact rationals) of the contacts "
                     f"{list(sub)} and every point lies within the radius, the optimality conditions of the "
                     f"convex problem min r², so the {what} is the global minimum circumscribed one"),
        warnings=tuple(warnings),
    )
