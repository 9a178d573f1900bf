"""Shared pieces of the exact minimum-zone solvers for flat features (line2d, plane).

The points arrive as exact decimal strings.  They are moved to the exact frame
origin c0 (:func:`reference.numerics.numbers.centroid`, the data's centroid
rounded to the data's decimals + 2) and scaled by a power of ten so that every
centred coordinate is an *integer*: every orientation test and every width
comparison of the solvers is then an exact integer computation.  A zone's
normal is exact up to one square root (its length); that root is enclosed with
python-flint's ``arb`` balls, and the published decimal strings' bounds are
the exact distance from the string to the ball, rounded up.

The representation of a line (point, unit direction) and of a plane (point,
unit normal) and their orthogonal distances follow
seed 002 (Eberly) §3.1 and §3.2.
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal, localcontext

import mpmath as mp
import numpy as np
from flint import arb, fmpq, fmpz

from reference.errors import InputError
from reference.numerics.arith import arb_precision
from reference.numerics.numbers import bound_string, centroid, decimals_for, to_decimal

__all__ = ["IntPoints", "integer_points", "int_array", "Published", "publish_rational", "publish_arb",
           "lower_decimal", "canonical_sign", "arb_bits", "scaled", "position", "position_scale", "unit",
           "with_precision", "float_minimum_zone", "fmpq_of_arb"]

# a bound on int64 products: every vectorised integer evaluation checks that its
# intermediate values stay below this, and uses Python integers otherwise
_I64_SAFE = 2**62


@dataclass(frozen=True)
class IntPoints:
    """The points as exact integers: data coordinate = c0 + N · 10^(−k)."""

    c0: tuple            # Decimal frame origin
    k: int               # the scale exponent
    N: list              # list of tuples of Python ints (centred, scaled)
    extent: int          # max |N| over all coordinates (0 for one point)
    floats: np.ndarray   # float64 copies of N · 10^(−k) (centred), for proposals only


def integer_points(points, dim: int, feature: str, minimum: int) -> IntPoints:
    """Parse and check the points; refuse with one sentence what cannot be a point list."""
    if isinstance(points, (str, bytes)):
        raise InputError("the points must be a list of coordinate rows")
    try:
        rows = list(points)
    except TypeError:
        raise InputError("the points must be a list of coordinate rows") from None
    if len(rows) < minimum:
        raise InputError(f"a minimum-zone {feature} needs at least {minimum} points, got {len(rows)}")
    dec = []
    for i, row in enumerate(rows, 1):
        if isinstance(row, (str, bytes)):
            raise InputError(f"point {i} is not a list of coordinates")
        try:
            vals = list(row)
        except TypeError:
            raise InputError(f"point {i} is not a list of coordinates") from None
        if len(vals) != dim:
            raise InputError(f"point {i} has {len(vals)} coordinates, expected {dim}")
        dec.append([to_decimal(v, f"coordinate {j + 1} of point {i}") for j, v in enumerate(vals)])
    c0 = centroid(dec)
    k = -min(min(int(x.as_tuple().exponent) for x in p) for p in dec + [c0])
    with localcontext() as ctx:
        ctx.prec = 10000
        N = [tuple(int((x - c).scaleb(k)) for x, c in zip(p, c0)) for p in dec]
    extent = max((abs(v) for p in N for v in p), default=0)
    floats = np.array([[float(Decimal(v).scaleb(-k)) for v in p] for p in N], dtype=float)
    return IntPoints(tuple(c0), k, N, extent, floats)


def int_array(rows, bound: int) -> np.ndarray:
    """Integer rows as an int64 array when ``bound`` (a proven bound of every
    intermediate value the caller computes) fits, else as Python-int objects."""
    return np.array(rows, dtype=np.int64 if bound < _I64_SAFE else object)


def arb_bits(digits: int) -> int:
    """Arb precision for ``digits`` published digits (+6 shown, +30 guard)."""
    return int((digits + 40) * 3.33) + 64


def fmpq_of_arb(x: arb) -> fmpq:
    man, exp = x.man_exp()
    man, exp = int(man), int(exp)
    return fmpq(man * 2**exp) if exp >= 0 else fmpq(man, 2**-exp)


def _round_fmpq(x: fmpq, places: int) -> tuple[str, fmpq]:
    """x rounded to ``places`` decimal places: its string and its exact value."""
    s = x * (fmpq(10) ** places) if places >= 0 else x / (fmpq(10) ** -places)
    q = int((s + fmpq(1, 2)).floor())
    with localcontext() as ctx:
        ctx.prec = 10000
        d = Decimal(q).scaleb(-places)
    text = format(d, "f")
    if text.startswith("-") and Decimal(text) == 0:
        text = text[1:]
    val = fmpq(q) / fmpq(10) ** places if places >= 0 else fmpq(q) * fmpq(10) ** -places
    return text, val


def _bound_text(b: fmpq) -> str:
    if b == 0:
        return "0"
    with mp.workprec(80):
        return bound_string(mp.mpf(int(b.p)) / int(b.q))


def _to_mpf(x: fmpq):
    return mp.mpf(int(x.p)) / int(x.q)


@dataclass(frozen=True)
class Published:
    text: list
    bound: list


def _places(scale: fmpq, sig: int) -> int:
    with mp.workprec(80):
        return decimals_for(_to_mpf(abs(scale)), sig)


def publish_rational(vec: list, scale: fmpq, sig: int) -> Published:
    """Exact rationals (a vector) to decimal strings with ``sig`` significant digits at ``scale``."""
    places = _places(scale, sig)
    texts, bounds = [], []
    for x in vec:
        t, v = _round_fmpq(x, places)
        texts.append(t)
        bounds.append(_bound_text(abs(v - x)))
    return Published(texts, bounds)


def publish_arb(vec: list, scale: fmpq, sig: int) -> Published:
    """Arb balls (a vector) to decimal strings; each bound covers |string − any value in the ball|."""
    places = _places(scale, sig)
    texts, bounds = [], []
    for x in vec:
        mid = fmpq_of_arb(x.mid())
        rad = fmpq_of_arb(x.rad())
        t, v = _round_fmpq(mid, places)
        texts.append(t)
        bounds.append(_bound_text(abs(v - mid) + rad))
    return Published(texts, bounds)


def lower_decimal(x: arb) -> str:
    """A decimal string ≤ every value of the ball (3 significant digits, rounded down)."""
    lo = fmpq_of_arb(x.lower())
    if lo <= 0:
        return "0"
    with mp.workprec(80):
        e = int(mp.floor(mp.log10(_to_mpf(lo))))
    places = 2 - e
    s = lo * fmpq(10) ** places if places >= 0 else lo / fmpq(10) ** -places
    q = int(s.floor())
    with localcontext() as ctx:
        ctx.prec = 1000
        return format(Decimal(q).scaleb(-places), "f") if places > 0 else str(q * 10 ** -places)


def canonical_sign(v: tuple) -> tuple:
    """The integer vector with its largest-magnitude component (the first such) positive."""
    big = max(range(len(v)), key=lambda i: (abs(v[i]), -i))
    return tuple(-x for x in v) if v[big] < 0 else tuple(v)


def scaled(ip: IntPoints, x: fmpq) -> fmpq:
    """A length in integer units back in data units."""
    return x / fmpq(10) ** ip.k if ip.k >= 0 else x * fmpq(10) ** -ip.k


def position(ip: IntPoints, coords: list) -> list:
    """Centred integer-unit rationals back to data coordinates (exact rationals)."""
    out = []
    for c, x in zip(ip.c0, coords):
        num, den = Decimal(c).as_integer_ratio()
        out.append(fmpq(num, den) + scaled(ip, x))
    return out


def position_scale(ip: IntPoints, coords: list) -> fmpq:
    """The magnitude a position's significant digits refer to: the largest
    coordinate or the data's extent about c0, whichever is larger (as the
    least-squares fit publishes)."""
    ext = scaled(ip, fmpq(ip.extent))
    big = max((abs(x) for x in coords), default=fmpq(0))
    s = max(ext, big)
    return s if s != 0 else fmpq(1)


def unit(v: tuple) -> list:
    """The integer vector v / ‖v‖ as arb balls (at the current arb precision)."""
    norm = arb(fmpz(sum(x * x for x in v))).sqrt()
    return [arb(fmpz(x)) / norm for x in v]



def with_precision(digits):
    return arb_precision(arb_bits(digits))



def float_minimum_zone(X: np.ndarray, normal0, *, iterations: int = 200, radius: float = 0.1):
    """An independent float64 minimum-zone solver (not certified): sequential linear programming.

    Minimises the width max n·xᵢ − min n·xᵢ over unit normals n near ``normal0``
    (a line's normal in 2D, a plane's in 3D).  Each step linearises the normal
    as n₀ + B a (B an orthonormal basis of n₀'s complement) and solves, with
    :func:`scipy.optimize.linprog` (HiGHS), min h − l subject to
    l ≤ (n₀ + B a)·xᵢ ≤ h and |aⱼ| ≤ r (a trust region, halved when a step does
    not lower the width).  Used to cross-check the exact solvers and as the
    benchmark's float64 baseline.  Returns (unit normal, width, steps).
    """
    from scipy.optimize import linprog

    X = np.asarray(X, dtype=float)
    g = X.mean(axis=0)
    Y = X - g
    m, dim = Y.shape
    n0 = np.asarray(normal0, dtype=float)
    n0 = n0 / np.linalg.norm(n0)

    def width(n):
        s = Y @ n
        return float(s.max() - s.min())

    best = width(n0)
    r = radius
    steps = 0
    ones = np.ones((m, 1))
    for steps in range(1, iterations + 1):
        # the complement of n0: the last dim−1 right singular vectors of n0 as a row
        B = np.linalg.svd(n0[None, :])[2][1:].T
        YB = Y @ B
        y0 = Y @ n0
        # variables: a (dim−1), l, h; minimise h − l
        c = np.concatenate([np.zeros(dim - 1), [-1.0, 1.0]])
        A_ub = np.vstack([np.hstack([YB, np.zeros((m, 1)), -ones]),      # y0 + YB a ≤ h
                          np.hstack([-YB, ones, np.zeros((m, 1))])])     # l ≤ y0 + YB a
        b_ub = np.concatenate([-y0, y0])
        bounds = [(-r, r)] * (dim - 1) + [(None, None), (None, None)]
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if not res.success:
            break
        a = res.x[: dim - 1]
        n1 = n0 + B @ a
        n1 = n1 / np.linalg.norm(n1)
        w1 = width(n1)
        if w1 < best:
            n0, best = n1, w1
            if np.max(np.abs(a)) < 1e-14:
                break
        else:
            r /= 4
            if r < 1e-15:
                break
    if n0[int(np.abs(n0).argmax())] < 0:
        n0 = -n0
    return n0, best, steps

