"""Vectorised arithmetic for the comparison: double-double numbers with running error bounds, float64 balls.

Two tools let the comparison touch every data point in numpy instead of in
mpmath:

* :class:`DD` — double-double ("double-word") numbers, a value ``hi + lo``
  with about 106 bits, elementwise over numpy arrays, each carrying a
  rigorous running bound ``err`` on its distance to the exact value of the
  expression it stands for.  :class:`DDArith` puts them behind the interface
  of :class:`reference.compare.measures.Arith`, so that the distance formulas
  of :func:`reference.compare.measures.distances` run on them unchanged.
* :func:`ball` — an ``mpmath.iv`` interval as a float64 midpoint and radius
  whose ball contains it, for the screening of data points
  (:mod:`reference.compare.screen`).

Error bounds.  With the unit roundoff :math:`u = 2^{-53}`, the double-word
algorithms used here (exact ``TwoSum``, Dekker's ``TwoProd`` by splitting,
the accurate double-word sum, the double-word product without the
:math:`x_l y_l` term, one Newton step for the square root, two steps of long
division) have relative errors below :math:`3u^2`, :math:`7u^2`,
:math:`(25/8)u^2` and :math:`15u^2` (Joldes, Muller & Popescu 2017,
Theorems 2.2, 5.1, 7.1 and Section 6); we charge :math:`4u^2`, :math:`8u^2`,
:math:`8u^2` and :math:`16u^2`.  Errors carried in from the operands are
propagated exactly to first order and bounded above in full:

.. math::
   |xy - \\tilde x\\tilde y| \\le |\\tilde x|e_y + |\\tilde y|e_x + e_xe_y,
   \\qquad
   |\\sqrt x - \\sqrt{\\tilde x}| \\le \\min(\\sqrt{e_x},\\; e_x/\\sqrt{\\tilde x}),
   \\qquad
   \\Big|\\frac xy - \\frac{\\tilde x}{\\tilde y}\\Big| \\le
   \\frac{e_x|\\tilde y| + |\\tilde x|e_y}{|\\tilde y|(|\\tilde y| - e_y)} .

Every bound is computed in float64 and then multiplied by
:math:`1 + 2^{-40}` (more than the relative rounding of the few float64
operations that formed it) and increased by :math:`2^{-1000}` (underflow).

References
----------
M. Joldes, J.-M. Muller, V. Popescu, "Tight and rigorous error bounds for basic
building blocks of double-word arithmetic", ACM TOMS 44 (2017), art. 15.
T. J. Dekker, "A floating-point technique for extending the available
precision", Numer. Math. 18 (1971) 224–242.
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM
2002, §3.1 (γ_n) and §3.3 (running error analysis).
"""
from __future__ import annotations

from decimal import Decimal, localcontext

import gmpy2
import mpmath
import numpy as np
from mpmath import mp

from .measures import VectorAlgebra

__all__ = ["U", "DD", "DDArith", "ball", "gamma", "decimals_to_dd", "mp_value", "where", "take", "put",
           "certainly_positive", "scan_rays", "directional_errors", "patched_rays"]

U = 2.0**-53
_U2 = U * U
_INFL = 1.0 + 2.0**-40
_TINY = 2.0**-1000
_SPLIT = 134217729.0   # 2^27 + 1


def gamma(k: int) -> float:
    """Higham's γ_k = k·u/(1 − k·u), rounded up generously: the relative error of k float64 operations."""
    return 1.01 * k * U / (1 - k * U)


def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _quick_two_sum(a, b):
    s = a + b
    return s, b - (s - a)


def _split(a):
    t = _SPLIT * a
    hi = t - (t - a)
    return hi, a - hi


def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _bound(x):
    return x * _INFL + _TINY


class DD:
    """Double-double numbers (elementwise over arrays) with a rigorous running error bound.

    ``hi + lo`` is the value (``|lo| ≤ ulp(hi)/2``), ``err`` a float64 upper
    bound of its distance to the exact value of the expression.  Supports
    ``+ - * /``, ``** 2``, ``abs`` and unary minus with other :class:`DD` or
    Python numbers that are exact in float64; comparisons are not defined (a
    branch on a rounded value is not a rigorous operation).
    """

    __slots__ = ("hi", "lo", "err")
    __array_priority__ = 100

    def __init__(self, hi, lo, err):
        self.hi, self.lo, self.err = hi, lo, err

    @staticmethod
    def exact(x) -> "DD":
        """A Python int or float that float64 holds exactly."""
        f = float(x)
        if f != x:
            raise ValueError(f"{x!r} is not exact in float64")
        return DD(np.float64(f), np.float64(0.0), np.float64(0.0))

    @staticmethod
    def from_mpf(x, rel_err=0.0, abs_err=0.0) -> "DD":
        """An mpmath number (exact up to ``rel_err`` relative plus ``abs_err``), rounded to a double-double."""
        hi = float(x)
        lo = float(x - mpmath.mpf(hi))
        err = U * abs(lo) + rel_err * abs(hi) * 2 + abs_err * _INFL
        return DD(np.float64(hi), np.float64(lo), np.float64(_bound(err)))

    def _coerce(self, y):
        return y if isinstance(y, DD) else DD.exact(y)

    def __add__(self, y):
        y = self._coerce(y)
        sh, sl = _two_sum(self.hi, y.hi)
        th, tl = _two_sum(self.lo, y.lo)
        sl = sl + th
        sh, sl = _quick_two_sum(sh, sl)
        sl = sl + tl
        sh, sl = _quick_two_sum(sh, sl)
        return DD(sh, sl, _bound(self.err + y.err + 4 * _U2 * np.abs(sh)))

    __radd__ = __add__

    def __neg__(self):
        return DD(-self.hi, -self.lo, self.err)

    def __sub__(self, y):
        return self + (-self._coerce(y))

    def __rsub__(self, y):
        return self._coerce(y) + (-self)

    def __mul__(self, y):
        y = self._coerce(y)
        p, e = _two_prod(self.hi, y.hi)
        e = e + (self.hi * y.lo + self.lo * y.hi)
        ph, pl = _quick_two_sum(p, e)
        prop = np.abs(self.hi) * y.err + np.abs(y.hi) * self.err + self.err * y.err
        return DD(ph, pl, _bound(prop + 8 * _U2 * np.abs(ph)))

    __rmul__ = __mul__

    def __pow__(self, k):
        if k != 2:
            raise ValueError("only squares are supported")
        return self * self

    def __truediv__(self, y):
        y = self._coerce(y)
        q1 = self.hi / y.hi
        p, e = _two_prod(q1, y.hi)
        r = (((self.hi - p) - e) + self.lo) - q1 * y.lo
        q2 = r / y.hi
        qh, ql = _quick_two_sum(q1, q2)
        ay = np.abs(y.hi) * (1 - 4 * U)
        with np.errstate(divide="ignore", invalid="ignore"):
            den = ay * (ay - y.err)
            prop = np.where(den > 0, (self.err * np.abs(y.hi) + np.abs(self.hi) * y.err) / den, np.inf)
        return DD(qh, ql, _bound(prop + 16 * _U2 * np.abs(qh)))

    def __rtruediv__(self, y):
        return self._coerce(y) / self

    def __abs__(self):
        s = np.where(self.hi < 0, -1.0, 1.0)
        return DD(self.hi * s, self.lo * s, self.err)

    def sqrt(self) -> "DD":
        """√x of a quantity whose exact value is ≥ 0 (a sum of squares)."""
        pos = self.hi > 0
        xh = np.where(pos, self.hi, 1.0)
        s = np.sqrt(xh)
        p, q = _two_prod(s, s)
        r = (((xh - p) - q) + np.where(pos, self.lo, 0.0)) / (2 * s)
        h, lo = _quick_two_sum(s, r)
        h, lo = np.where(pos, h, 0.0), np.where(pos, lo, 0.0)
        e = self.err
        with np.errstate(divide="ignore", invalid="ignore"):
            prop = np.where(pos, np.minimum(np.sqrt(e) * (1 + 2 * U), e / np.sqrt(xh * (1 - 4 * U))),
                            np.sqrt(e + np.maximum(self.hi, 0.0)) * (1 + 2 * U))
        return DD(h, lo, _bound(prop + 8 * _U2 * np.abs(h)))

    def sum(self) -> "DD":
        """The sum of all elements, by pairwise double-double additions."""
        hi, lo, err = (np.asarray(a, float).ravel() for a in np.broadcast_arrays(self.hi, self.lo, self.err))
        x = DD(hi, lo, err)
        while x.hi.size > 1:
            if x.hi.size % 2:
                z = np.zeros(1)
                x = DD(np.concatenate([x.hi, z]), np.concatenate([x.lo, z]), np.concatenate([x.err, z]))
            x = DD(x.hi[0::2], x.lo[0::2], x.err[0::2]) + DD(x.hi[1::2], x.lo[1::2], x.err[1::2])
        return DD(x.hi[0], x.lo[0], x.err[0])

    def __lt__(self, other):
        raise TypeError("double-double values are not compared: a rounded branch is not rigorous")

    __le__ = __gt__ = __ge__ = __lt__

    def __repr__(self):
        return f"DD(hi={self.hi!r}, lo={self.lo!r}, err={self.err!r})"


def where(mask, a: DD, b: DD) -> DD:
    """Elementwise ``a`` where ``mask`` holds, else ``b`` (values and error bounds alike)."""
    return DD(np.where(mask, a.hi, b.hi), np.where(mask, a.lo, b.lo), np.where(mask, a.err, b.err))


def take(x: DD, idx) -> DD:
    """The elements ``idx`` of an array :class:`DD` (a scalar one, whole)."""
    if np.ndim(x.hi) == 0:
        return x
    return DD(x.hi[idx], x.lo[idx], x.err[idx])


def put(out: DD, idx, x: DD) -> None:
    """Write ``x`` into the elements ``idx`` of the array :class:`DD` ``out``, in place."""
    out.hi[idx], out.lo[idx], out.err[idx] = x.hi, x.lo, x.err


def certainly_positive(x: DD):
    """Elementwise: whether the exact value x stands for is > 0, by its error bound."""
    # hi − |lo| − err > hi/2 > 0 whenever hi > 2(|lo| + err), whatever the rounding of that float64 test
    return x.hi > 2 * (np.abs(x.lo) + x.err)


def scan_rays(G: dict, cols, origin) -> dict:
    """A sphere against every scan ray, in double-double: the pieces of the directional errors.

    With the unit ray A toward the point, its range d, p = U·A and
    V = U − pA, q = ‖V‖ for the centre U seen from the scanner (seed 000,
    eq. 3.1.3–3.1.4): ``hit`` and ``miss`` mark the rays the error bounds of
    R − q (``gap``) show to pass inside or outside the sphere; ``S`` is
    √(R² − q²) on the hits (meaningless elsewhere), ``f`` = p − d,
    ``g`` = q − R, and ``e_miss`` = √(f² + g²) the error of a missing ray.

    Parameters
    ----------
    G : dict
        The sphere's ``pos`` (3 scalar :class:`DD`) and ``r`` (scalar :class:`DD`), centred frame.
    cols : list of DD
        The points' three coordinate columns, centred frame.
    origin : list of DD
        The scanner's position, centred frame.
    """
    U = [c - o for c, o in zip(G["pos"], origin)]
    R = G["r"]
    w = [x - o for x, o in zip(cols, origin)]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d = VectorAlgebra.dot(w, w).sqrt()
        A = [c / d for c in w]
        p = VectorAlgebra.dot(U, A)
        V = [u - p * a for u, a in zip(U, A)]
        q = VectorAlgebra.dot(V, V).sqrt()
        gap = R - q
        hit, miss = certainly_positive(gap), certainly_positive(-gap)
        one = DD(np.ones_like(gap.hi), np.zeros_like(gap.hi), np.zeros_like(gap.hi))
        S = where(hit, (R + q) * gap, one).sqrt()     # √(R² − q²), R² − q² > 0 on the hits (a stand-in elsewhere)
        f, g = p - d, q - R
        e_miss = (f * f + g * g).sqrt()
    return {"d": d, "A": A, "p": p, "V": V, "q": q, "gap": gap, "hit": hit, "miss": miss, "S": S, "f": f, "g": g,
            "e_miss": e_miss}


def directional_errors(G: dict, cols, origin):
    """A sphere's errors along the scan rays, in double-double, and the rays whose branch is not certain.

    The formulas of :func:`reference.compare.measures.distances` for the
    ``directional`` criterion over every point at once (:func:`scan_rays`): a
    ray with q < R has the error p − √(R² − q²) − d and one with q ≥ R the
    distance √((p − d)² + (q − R)²).  A ray takes a branch only when the error
    bounds of R − q show its sign; the rest are returned by index, for the
    caller to evaluate otherwise (their entries here are meaningless).

    Returns
    -------
    (DD, numpy.ndarray)
        The errors, and the indices of the rays whose branch is undecided.
    """
    r = scan_rays(G, cols, origin)
    with np.errstate(invalid="ignore", over="ignore"):
        e_hit = r["p"] - r["S"] - r["d"]
    return where(r["hit"], e_hit, r["e_miss"]), np.flatnonzero(~(r["hit"] | r["miss"]))


def patched_rays(out: DD, idx, pts, origin, G, minus=None) -> DD:
    """``out`` with the scan-ray errors of sphere G (less those of ``minus``) at the rays ``idx``, in mpmath.

    For the rays whose branch the double-double bounds leave undecided: each
    is evaluated as :func:`reference.compare.measures.distances` does, at the
    working precision, and bounded by 2^(20 − prec) times the magnitudes in
    its formula (the centres and radii seen from the scanner, the point's
    reach, the errors themselves).  ``pts`` are those rays' points in mpmath.
    """
    from .measures import Arith, distances

    geometries = (G,) if minus is None else (G, minus)
    B = Arith(mpmath.mp)
    errors = [distances("sphere", g, pts, B, "directional", origin) for g in geometries]
    scale = sum((mpmath.fsum(abs(a - o) for a, o in zip(g["pos"], origin)) + abs(g["r"]) for g in geometries),
                mpmath.mpf(0))
    rel = mpmath.mpf(2) ** (20 - mp.prec)
    hi, lo, err = out.hi.copy(), out.lo.copy(), out.err.copy()
    for k, (i, x) in enumerate(zip(idx.tolist(), pts)):
        reach = mpmath.fsum(abs(a - o) for a, o in zip(x, origin))
        es = [e[k] for e in errors]
        value = es[0] - es[1] if minus is not None else es[0]
        v = DD.from_mpf(value, abs_err=float(rel * (scale + len(es) * reach + sum(abs(e) for e in es))))
        hi[i], lo[i], err[i] = v.hi, v.lo, v.err
    return DD(hi, lo, err)


def mp_value(x: DD):
    """A scalar :class:`DD`'s value and error bound as mpmath numbers (the value exact, the bound rounded up)."""
    v = mpmath.fadd(mpmath.mpf(float(x.hi)), mpmath.mpf(float(x.lo)), exact=True)
    return +v, mpmath.mpf(float(x.err)) * (1 + mpmath.mpf(2) ** -50)


def decimals_to_dd(rows, dim: int):
    """Exact decimals (rows of ``dim``) as double-double columns ``(hi, lo, err)``, each of shape (n, dim).

    ``hi`` is the nearest double, ``lo`` the nearest double to the remainder,
    so the representation error is at most ``u·|lo|``.
    """
    flat = [x for row in rows for x in row]
    hi = np.array([float(x) for x in flat])
    with localcontext() as ctx:
        ctx.prec = 80
        lo = np.array([float(x - Decimal(h)) for x, h in zip(flat, hi.tolist())])
    err = _bound(U * np.abs(lo))
    shape = (len(rows), dim)
    return hi.reshape(shape), lo.reshape(shape), err.reshape(shape)


class DDArith(VectorAlgebra):
    """:class:`~reference.compare.measures.Arith`'s interface over :class:`DD` (for the distance formulas).

    Trigonometric functions are only applied to scalars (a cone's half apex
    angle); they are evaluated in mpmath and rounded to a double-double.
    """

    interval = False
    ctx = None

    def __init__(self, rel_err: float = 0.0):
        self.rel_err = rel_err

    def num(self, d):
        return DD.from_mpf(mp.mpf(str(d)), self.rel_err)

    @staticmethod
    def sqrt(x: DD) -> DD:
        return x.sqrt()

    def _scalar_fn(self, fn, x: DD) -> DD:
        v, e = mp_value(x)
        y = DD.from_mpf(fn(v), self.rel_err)
        # |f′| ≤ 1 for sine and cosine: the argument's error carries over at most one to one
        return DD(y.hi, y.lo, _bound(y.err + float(e) * (1 + 2 * U)))

    def cos(self, x):
        return self._scalar_fn(mp.cos, x)

    def sin(self, x):
        return self._scalar_fn(mp.sin, x)


def ball(x) -> tuple[float, float]:
    """Float64 midpoint m and radius r with the interval (or number) x inside [m − r, m + r]."""
    from ..numerics.arith import iv_hi, iv_lo
    from .interval import GIV, midpoint_float

    if type(x) is GIV:
        # the same floats from its MPFR endpoints: each rounded to nearest, the midpoint at mp.prec first
        lo, hi = x.lo, x.hi
        if not (gmpy2.is_finite(lo) and gmpy2.is_finite(hi)):
            return 0.0, np.inf
        flo = np.nextafter(float(lo), -np.inf)
        fhi = np.nextafter(float(hi), np.inf)
        m = midpoint_float(lo, hi, mp.prec)
        r = np.nextafter(max(fhi - m, m - flo), np.inf)
        return m, float(r * _INFL + _TINY)
    lo, hi = iv_lo(x), iv_hi(x)
    if not (mpmath.isfinite(lo) and mpmath.isfinite(hi)):
        return 0.0, np.inf
    flo = np.nextafter(float(lo), -np.inf)
    fhi = np.nextafter(float(hi), np.inf)
    m = float((lo + hi) / 2)
    r = np.nextafter(max(fhi - m, m - flo), np.inf)
    return m, float(r * _INFL + _TINY)
