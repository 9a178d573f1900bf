"""Float64 interval arrays with outward rounding: a fast, rigorous backend for J(X).

In Krawczyk's operator K(X) = c − Y F(c) + (I − Y J(X))(X − c) only F(c) must
be known to the working precision; J(X) must merely *enclose* the Hessian over
the box, and an enclosure of float64 width (relative ~1e-16) is plenty,
because it enters only through I − Y J(X), whose norm is then about κ·1e-16.
:class:`FIV` holds the lower and upper bounds of an interval array as two
float64 numpy arrays and evaluates the features' formulas on them at numpy
speed.

**Why the bounds are rigorous.**  IEEE 754 rounds +, −, ×, ÷ and √ correctly
(to nearest), and numpy's float64 loops for them are the hardware
instructions.  The exact result of such an operation on two floats therefore
lies within half an ulp of the computed one, so stepping the computed lower
bound one float down and the upper one float up (``np.nextafter``) encloses it,
also where the result underflows to a subnormal.  Everything else is built
from those steps:

* products and quotients take the smallest and largest of the four endpoint
  results (rounding to nearest is monotone, so the extreme computed values
  bound the extreme exact ones before the widening);
* integer powers are repeated products of the endpoints (the tight form:
  an even power of an interval that contains 0 starts at 0), never the
  platform's ``pow``, which is not correctly rounded;
* a sum of m terms in any order (numpy sums pairwise) is within
  γ_{m−1} Σ|x_i|, γ_k = k u/(1 − k u), u = 2⁻⁵³, of the exact sum (Higham,
  *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §4.2, whose bound
  holds for every summation order); each bound is widened by that amount,
  itself rounded up;
* ``@``, ``np.dot``, ``np.outer`` and ``np.tensordot`` are elementwise interval
  products followed by such sums;
* sin and cos are evaluated endpoint-exactly by ``mpmath.iv``'s interval
  cosine-sine (both from one call) and rounded outward, so no assumption about
  the platform's libm is made; each distinct interval of an array is evaluated
  once, and a backend made by :meth:`~_FIVBackend.remembering` keeps the
  results by the argument's bounds, so that the bearings of range data (rows
  d, φ, θ), which the formulas take the sines and cosines of on every J(X), are
  evaluated once per dataset;
* decimal strings, mpmath numbers and intervals, and Python ints are
  converted outward, by exact comparison of the nearest float with the value.

An operation whose result is not a number (∞ − ∞, 0·∞) gives the whole line
[−∞, ∞], a quotient by an interval that contains 0 too, so an enclosure can
only get wider, never wrong; a square root of an interval that reaches below 0
raises, as ``mpmath.iv`` does.  Comparisons, ``bool`` and ``float`` raise: a
formula that branches on an interval is not one this backend can evaluate, and
the caller falls back to ``mpmath.iv``.

Numbers and arrays mix freely with FIVs: plain numbers and float arrays are
exact point intervals, object arrays (of FIV scalars, mpmath intervals or
numbers, as the features build their small parameter vectors) are converted
element by element.  numpy hands its binary operators to FIV
(``__array_ufunc__ = None``), and ``np.dot``, ``np.outer``, ``np.tensordot``,
``np.stack`` and ``np.concatenate`` dispatch to the versions here.

References
----------
IEEE 754-2019 §5.1, §5.4 (correctly rounded arithmetic); N. J. Higham,
*Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM 2002, §4.2
(summation in any order); R. E. Moore, R. B. Kearfott, M. J. Cloud,
*Introduction to Interval Analysis*, SIAM 2009, ch. 2–3 (interval operations).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from decimal import Decimal

import mpmath
import numpy as np
from mpmath import iv, libmp

__all__ = ["FIV", "FIVB", "fiv", "fcos_sin", "from_decimals", "to_iv", "interval_cholesky_pd"]

_U = 2.0**-53
_INF = np.inf
_MAX_EXACT_INT = 2**53


# overflow, 0·∞ and ∞ − ∞ are expected and handled (the whole line): no warnings
def _quiet():
    return np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore")


def _dn(x):
    return np.nextafter(x, -_INF)


def _up(x):
    return np.nextafter(x, _INF)


def _fix(lo, hi):
    """Replace NaN bounds (from ∞ − ∞ or 0·∞) by the whole line."""
    bad = np.isnan(lo) | np.isnan(hi)
    if np.any(bad):
        lo = np.where(bad, -_INF, lo)
        hi = np.where(bad, _INF, hi)
    return lo, hi


class FIV:
    """An array of closed intervals [lo, hi] with float64 bounds (shape of ``lo``)."""

    __slots__ = ("lo", "hi")
    __array_ufunc__ = None  # numpy's binary operators defer to ours
    __hash__ = None

    def __init__(self, lo, hi=None):
        lo = np.asarray(lo, dtype=float)
        hi = lo if hi is None else np.asarray(hi, dtype=float)
        if lo.shape != hi.shape:
            lo, hi = np.broadcast_arrays(lo, hi)
        self.lo = lo
        self.hi = hi

    # -- array protocol -------------------------------------------------------
    @property
    def shape(self):
        return self.lo.shape

    @property
    def ndim(self):
        return self.lo.ndim

    @property
    def size(self):
        return self.lo.size

    def __len__(self):
        if self.lo.ndim == 0:
            raise TypeError("len() of a scalar interval")
        return self.lo.shape[0]

    def __iter__(self):
        if self.lo.ndim == 0:
            raise TypeError("iteration over a scalar interval")
        return (self[i] for i in range(self.lo.shape[0]))

    def __getitem__(self, key):
        return FIV(self.lo[key], self.hi[key])

    def __setitem__(self, key, value):
        v = fiv(value)
        if self.hi is self.lo:  # a point shares one array for both bounds
            self.hi = self.lo.copy()
        self.lo[key] = v.lo
        self.hi[key] = v.hi

    def copy(self):
        return FIV(self.lo.copy(), self.hi.copy())

    @property
    def T(self):
        return FIV(self.lo.T, self.hi.T)

    def transpose(self, *axes):
        return FIV(self.lo.transpose(*axes), self.hi.transpose(*axes))

    def reshape(self, *shape):
        return FIV(self.lo.reshape(*shape), self.hi.reshape(*shape))

    def __repr__(self):
        return f"FIV(lo={self.lo!r}, hi={self.hi!r})"

    # -- what an interval cannot answer ----------------------------------------
    def _undecided(self, *_):
        raise TypeError("an interval has no order or truth value; this formula needs mpmath.iv")

    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = _undecided
    __bool__ = __float__ = __int__ = __index__ = _undecided

    # -- arithmetic --------------------------------------------------------------
    def __neg__(self):
        return FIV(-self.hi, -self.lo)

    def __pos__(self):
        return self

    def __abs__(self):
        lo = np.where(self.lo >= 0, self.lo, np.where(self.hi <= 0, -self.hi, 0.0))
        hi = np.maximum(-self.lo, self.hi)
        return FIV(lo, hi)

    def __add__(self, other):
        o = fiv(other)
        with _quiet():
            return FIV(*_fix(_dn(self.lo + o.lo), _up(self.hi + o.hi)))

    __radd__ = __add__

    def __sub__(self, other):
        o = fiv(other)
        with _quiet():
            return FIV(*_fix(_dn(self.lo - o.hi), _up(self.hi - o.lo)))

    def __rsub__(self, other):
        return fiv(other).__sub__(self)

    def __mul__(self, other):
        return _mul(self, fiv(other))

    __rmul__ = __mul__

    def __truediv__(self, other):
        return _div(self, fiv(other))

    def __rtruediv__(self, other):
        return _div(fiv(other), self)

    def __pow__(self, n):
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"FIV supports integer powers only, got {n!r}")
        n = int(n)
        if n < 0:
            return _div(FIV(1.0), self ** (-n))
        if n == 0:
            return FIV(np.ones(self.shape))
        if n == 1:
            return self
        if n % 2 == 0:
            mig = np.where(self.lo >= 0, self.lo, np.where(self.hi <= 0, -self.hi, 0.0))
            mag = np.maximum(-self.lo, self.hi)
            return FIV(_pow_dn_nonneg(mig, n), _pow_up_nonneg(mag, n))
        return FIV(_pow_odd(self.lo, n, down=True), _pow_odd(self.hi, n, down=False))

    def __matmul__(self, other):
        return _matmul(self, fiv(other))

    def __rmatmul__(self, other):
        return _matmul(fiv(other), self)

    # -- reductions ---------------------------------------------------------------
    def sum(self, axis=None):
        return _sum(self, axis)

    # -- numpy functions ------------------------------------------------------------
    def __array_function__(self, func, types, args, kwargs):
        impl = _FUNCTIONS.get(func)
        if impl is None:
            return NotImplemented
        return impl(*args, **kwargs)

    # -- views -------------------------------------------------------------------------
    def mid(self) -> np.ndarray:
        return 0.5 * self.lo + 0.5 * self.hi

    def contains(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return (self.lo <= x) & (x <= self.hi)


# --- conversion ------------------------------------------------------------------------
_TINY = 2.0**-1021
_FMAX = float(np.finfo(float).max)


def _raw_outward(raw) -> tuple[float, float]:
    """Float bounds of a raw mpmath number (sign, man, exp, bc), by directed rounding."""
    if raw == libmp.fnan:
        return -_INF, _INF
    lo = libmp.to_float(raw, rnd=libmp.round_floor)
    hi = libmp.to_float(raw, rnd=libmp.round_ceiling)
    # to_float's directed rounding is not exact in gradual underflow or overflow
    if abs(lo) < _TINY or abs(hi) < _TINY:
        lo, hi = float(_dn(lo)), float(_up(hi))
    if lo == _INF:
        lo = _FMAX
    if hi == -_INF:
        hi = -_FMAX
    return lo, hi


def _float_outward(x) -> tuple[float, float]:
    """Float bounds (lo, hi) of an exact real given as mpf, Decimal or int."""
    if isinstance(x, mpmath.mpf):
        return _raw_outward(x._mpf_)
    if isinstance(x, int):
        if abs(x) <= _MAX_EXACT_INT:
            return float(x), float(x)
        return _raw_outward(libmp.from_int(x))
    if isinstance(x, Decimal):
        if not x.is_finite():
            raise ValueError(f"{x} is not a finite number")
        try:
            f = float(x)
        except OverflowError:
            f = _INF if x > 0 else -_INF
        if not np.isfinite(f):
            return (_FMAX, _INF) if x > 0 else (-_INF, -_FMAX)
        d = Decimal(f)
        if d == x:
            return f, f
        return (f, float(_up(f))) if d < x else (float(_dn(f)), f)
    raise TypeError(f"cannot convert {type(x).__name__} to an interval")


def _scalar(x) -> tuple[float, float]:
    if isinstance(x, FIV):
        if x.ndim != 0:
            raise ValueError("an array interval inside an object array")
        return float(x.lo), float(x.hi)
    if isinstance(x, (bool, np.bool_)):
        raise TypeError("a truth value is not a number")
    if isinstance(x, (float, np.floating)):
        return float(x), float(x)
    if isinstance(x, (int, np.integer)):
        return _float_outward(int(x))
    if hasattr(x, "_mpi_"):  # mpmath interval
        a, b = x._mpi_
        return _raw_outward(a)[0], _raw_outward(b)[1]
    if isinstance(x, mpmath.mpf):
        return _float_outward(x)
    if isinstance(x, str):
        return _float_outward(Decimal(x))
    if isinstance(x, Decimal):
        return _float_outward(x)
    raise TypeError(f"cannot convert {type(x).__name__} to an interval")


def fiv(x) -> FIV:
    """x as an FIV: exact for floats, outward for everything else."""
    if isinstance(x, FIV):
        return x
    if isinstance(x, np.ndarray):
        k = x.dtype.kind
        if k == "f":
            return FIV(x.astype(float))
        if k in "iu":
            if x.size and np.max(np.abs(x)) > _MAX_EXACT_INT:
                return _from_objects(x.astype(object))
            return FIV(x.astype(float))
        if k == "O":
            return _from_objects(x)
        raise TypeError(f"cannot convert an array of {x.dtype} to intervals")
    lo, hi = _scalar(x)
    return FIV(np.float64(lo), np.float64(hi))


def _from_objects(arr: np.ndarray) -> FIV:
    flat = arr.ravel()
    lo = np.empty(flat.size)
    hi = np.empty(flat.size)
    for i, x in enumerate(flat):
        lo[i], hi[i] = _scalar(x)
    return FIV(lo.reshape(arr.shape), hi.reshape(arr.shape))


def from_decimals(rows) -> FIV:
    """Float64 intervals two ulps wide around exact decimal values (nested rows of Decimal or str).

    ``float`` of a decimal is its correctly rounded value (CPython converts
    through the correctly rounded string parser), so the neighbouring floats on
    either side enclose it; that holds for any faithful rounding too.  Exactly
    representable values get the same width, which costs nothing here and
    saves an exact comparison per coordinate.
    """
    arr = np.asarray(rows, dtype=object)
    f = np.array([float(x) for x in arr.ravel()], dtype=float)
    if not np.all(np.isfinite(f)):
        raise ValueError("a coordinate is not a finite float64 number")
    return FIV(_dn(f).reshape(arr.shape), _up(f).reshape(arr.shape))


def to_iv(x: FIV):
    """An FIV scalar as an mpmath interval (exact: float bounds are exact binaries)."""
    return iv.mpf([libmp.from_float(float(x.lo)), libmp.from_float(float(x.hi))])


# --- the operations ------------------------------------------------------------------------
def _mul(a: FIV, b: FIV) -> FIV:
    with _quiet():
        return _mul_raw(a, b)


def _mul_raw(a: FIV, b: FIV) -> FIV:
    if a.lo is a.hi and b.lo is b.hi:  # both points
        p = a.lo * b.lo
        return FIV(*_fix(_dn(p), _up(p)))
    p1 = a.lo * b.lo
    p2 = a.lo * b.hi
    p3 = a.hi * b.lo
    p4 = a.hi * b.hi
    lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
    hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
    return FIV(*_fix(_dn(lo), _up(hi)))


def _div(a: FIV, b: FIV) -> FIV:
    zero = (b.lo <= 0) & (b.hi >= 0)
    with _quiet():
        q1 = a.lo / b.lo
        q2 = a.lo / b.hi
        q3 = a.hi / b.lo
        q4 = a.hi / b.hi
        lo = np.minimum(np.minimum(q1, q2), np.minimum(q3, q4))
        hi = np.maximum(np.maximum(q1, q2), np.maximum(q3, q4))
        lo, hi = _fix(_dn(lo), _up(hi))
    if np.any(zero):
        lo = np.where(zero, -_INF, lo)
        hi = np.where(zero, _INF, hi)
    return FIV(lo, hi)


def _pow_dn_nonneg(x, n):
    out = x
    with _quiet():
        for _ in range(n - 1):
            out = _dn(out * x)
    return np.maximum(out, 0.0)


def _pow_up_nonneg(x, n):
    out = x
    with _quiet():
        for _ in range(n - 1):
            out = _up(out * x)
    return out


def _pow_odd(x, n, down: bool):
    """A lower (down) or upper bound of x**n, n odd, for float array x."""
    ax = np.abs(x)
    low = _pow_dn_nonneg(ax, n)
    high = _pow_up_nonneg(ax, n)
    if down:
        return np.where(x >= 0, low, -high)
    return np.where(x >= 0, high, -low)


def _sum_bounds(lo, hi, axis):
    if axis is None:
        lo, hi, axis = lo.ravel(), hi.ravel(), 0
    m = lo.shape[axis]
    with _quiet():
        return _sum_raw(lo, hi, axis, m)


def _sum_raw(lo, hi, axis, m):
    s_lo = lo.sum(axis=axis)
    s_hi = hi.sum(axis=axis)
    if m <= 1:
        return s_lo, s_hi
    k = m - 1
    if k * _U >= 0.01:
        raise ValueError("too many terms for the float64 summation bound")
    # γ_k/(1 − γ_k) covers both the sum's error and that of Σ|x| itself
    gam = _up(k * _U * (1 + 4 * k * _U))
    e_lo = _up(gam * _up(np.abs(lo).sum(axis=axis) * (1 + 4 * k * _U)))
    e_hi = _up(gam * _up(np.abs(hi).sum(axis=axis) * (1 + 4 * k * _U)))
    return _fix(_dn(s_lo - e_lo), _up(s_hi + e_hi))


def _sum(x: FIV, axis=None) -> FIV:
    if axis is not None and axis < 0:
        axis += x.ndim
    return FIV(*_sum_bounds(x.lo, x.hi, axis))


def _matmul(a: FIV, b: FIV) -> FIV:
    if a.ndim == 0 or b.ndim == 0:
        raise ValueError("matmul: scalar operands are not allowed")
    if a.ndim > 2 or b.ndim > 2:
        raise ValueError("FIV matmul supports 1-D and 2-D operands")
    if a.ndim == 1 and b.ndim == 1:
        return _sum(_mul(a, b), 0)
    if b.ndim == 1:                      # (n, k) @ (k,)
        return _sum(_mul(a, b[None, :]), 1)
    if a.ndim == 1:                      # (k,) @ (k, m)
        return _sum(_mul(a[:, None], b), 0)
    return _sum(_mul(a[:, :, None], b[None, :, :]), 1)


def _dot(a, b, out=None):
    if out is not None:
        raise TypeError("np.dot(out=) is not supported for intervals")
    a, b = fiv(a), fiv(b)
    if a.ndim == 0 or b.ndim == 0:
        return _mul(a, b)
    return _matmul(a, b)


def _outer(a, b, out=None):
    if out is not None:
        raise TypeError("np.outer(out=) is not supported for intervals")
    a, b = fiv(a).reshape(-1), fiv(b).reshape(-1)
    return _mul(a[:, None], b[None, :])


def tensordot_by_matmul(a, b, axes, matmul):
    """``np.tensordot(a, b, axes)`` for array-likes with ``ndim``/``shape``/``transpose``/``reshape`` through a
    2-D ``matmul``: the free axes of ``a``, then of ``b``, with the contracted ones brought together (the float64
    intervals here and the double-double balls of :mod:`reference.numerics.ddball`)."""
    if isinstance(axes, (int, np.integer)):
        ax_a = list(range(a.ndim - axes, a.ndim))
        ax_b = list(range(axes))
    else:
        ax_a, ax_b = axes
        ax_a = [ax_a] if isinstance(ax_a, (int, np.integer)) else list(ax_a)
        ax_b = [ax_b] if isinstance(ax_b, (int, np.integer)) else list(ax_b)
    ax_a = [x % a.ndim for x in ax_a]
    ax_b = [x % b.ndim for x in ax_b]
    free_a = [i for i in range(a.ndim) if i not in ax_a]
    free_b = [i for i in range(b.ndim) if i not in ax_b]
    sa = [a.shape[i] for i in free_a]
    sb = [b.shape[i] for i in free_b]
    k = int(np.prod([a.shape[i] for i in ax_a])) if ax_a else 1
    A = a.transpose(*(free_a + ax_a)).reshape(int(np.prod(sa)) if sa else 1, k)
    B = b.transpose(*(ax_b + free_b)).reshape(k, int(np.prod(sb)) if sb else 1)
    return matmul(A, B).reshape(*(sa + sb)) if (sa or sb) else matmul(A, B).reshape(())


def _tensordot(a, b, axes=2):
    return tensordot_by_matmul(fiv(a), fiv(b), axes, _matmul)


def _stack(arrays, axis=0, out=None, **kw):
    if out is not None or kw:
        raise TypeError("np.stack options are not supported for intervals")
    xs = [fiv(x) for x in arrays]
    return FIV(np.stack([x.lo for x in xs], axis=axis), np.stack([x.hi for x in xs], axis=axis))


def _concatenate(arrays, axis=0, out=None, **kw):
    if out is not None or kw:
        raise TypeError("np.concatenate options are not supported for intervals")
    xs = [fiv(x) for x in arrays]
    return FIV(np.concatenate([x.lo for x in xs], axis=axis), np.concatenate([x.hi for x in xs], axis=axis))


_FUNCTIONS = {
    np.dot: _dot,
    np.outer: _outer,
    np.tensordot: _tensordot,
    np.stack: _stack,
    np.concatenate: _concatenate,
}


# --- elementwise functions --------------------------------------------------------------------
def fsqrt(x) -> FIV:
    """√x, outward; an interval reaching below 0 raises (as mpmath.iv does)."""
    x = fiv(x)
    if np.any(x.lo < 0) or np.any(np.isnan(x.lo)):
        raise ValueError("square root of an interval that reaches below zero")
    return FIV(np.maximum(_dn(np.sqrt(x.lo)), 0.0), _up(np.sqrt(x.hi)))


# the precision (bits) of mpmath's interval cosine-sine, ample for float64 bounds
_TRIG_PREC = 80


def fcos_sin(x) -> tuple[FIV, FIV]:
    """(cos x, sin x), outward, each distinct interval of ``x`` evaluated once.

    Each is ``mpmath.iv``'s ``cos`` and ``sin`` of the interval at 80 bits (the
    ``libmp`` cosine-sine that both call, here called once for the two),
    rounded outward to float64: the same bounds as those functions give.
    """
    x = fiv(x)
    pairs = np.stack([x.lo.ravel(), x.hi.ravel()], axis=1)
    distinct, where = np.unique(pairs, axis=0, return_inverse=True)
    c_lo, c_hi = np.empty(len(distinct)), np.empty(len(distinct))
    s_lo, s_hi = np.empty(len(distinct)), np.empty(len(distinct))
    for i, (a, b) in enumerate(distinct):
        if not (np.isfinite(a) and np.isfinite(b)):
            c_lo[i], c_hi[i] = s_lo[i], s_hi[i] = -1.0, 1.0  # sin and cos of anything lie in [−1, 1]
            continue
        # float endpoints are exact binaries: the mpmath interval holds exactly [a, b]
        (ca, cb), (sa, sb) = libmp.mpi_cos_sin((libmp.from_float(float(a)), libmp.from_float(float(b))), _TRIG_PREC)
        c_lo[i], c_hi[i] = _raw_outward(ca)[0], _raw_outward(cb)[1]
        s_lo[i], s_hi[i] = _raw_outward(sa)[0], _raw_outward(sb)[1]
    where = where.reshape(x.shape)
    return FIV(c_lo[where], c_hi[where]), FIV(s_lo[where], s_hi[where])


def fsin(x) -> FIV:
    return fcos_sin(x)[1]


def fcos(x) -> FIV:
    return fcos_sin(x)[0]


def _number(x) -> FIV:
    return fiv(x)


@dataclass(frozen=True, eq=False)
class _FIVBackend:
    """The backend interface of :mod:`reference.numerics.arith` over :class:`FIV`.

    ``known`` (see :meth:`remembering`) holds the cosines and sines already
    enclosed, by the bounds of their argument; without it every call evaluates
    them afresh.
    """

    name: str = "fiv"
    dtype: object = object  # small parameter vectors stay object arrays of FIV scalars
    known: dict | None = field(default=None, repr=False)

    number = staticmethod(_number)
    sqrt = staticmethod(fsqrt)

    def remembering(self) -> "_FIVBackend":
        """This backend with a memory of its own for sin and cos: one per dataset.

        A fit's formulas take the sines and cosines of the same data bearings
        on every J(X); with this backend each is enclosed once, and the result
        is reused for an argument with exactly the same bounds, so the
        enclosures are those of a fresh evaluation.  The kept arrays are made
        read-only, so that no formula can change them for the next call.  The
        angles of an axis (a few per box) are kept too; they are few enough not
        to matter for one fit.
        """
        return replace(self, known={})

    def _cos_sin(self, x) -> tuple[FIV, FIV]:
        if self.known is None:
            return fcos_sin(x)
        x = fiv(x)
        key = (x.shape, x.lo.tobytes(), x.hi.tobytes())
        got = self.known.get(key)
        if got is None:
            got = fcos_sin(x)
            for f in got:
                f.lo.flags.writeable = False
                f.hi.flags.writeable = False
            self.known[key] = got
        return got

    def sin(self, x) -> FIV:
        return self._cos_sin(x)[1]

    def cos(self, x) -> FIV:
        return self._cos_sin(x)[0]

    def array(self, values) -> FIV:
        return from_decimals(values)

    def zeros(self, shape) -> FIV:
        return FIV(np.zeros(shape), np.zeros(shape))

    def square(self, x):
        return x**2


FIVB = _FIVBackend()


# --- verification helpers -----------------------------------------------------------------------
def interval_cholesky_pd(A: FIV) -> bool:
    """True if the interval Cholesky factorisation of the symmetric FIV matrix A succeeds.

    Every pivot's lower bound must be positive; then every symmetric matrix in
    A is positive definite (Rump, *Verification methods*, Acta Numerica 19
    (2010), §10.8; Alefeld & Mayer 1993).
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s = s - L[j][k] ** 2
        if not float(s.lo) > 0:
            return False
        L[j][j] = fsqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / L[j][j]
    return True
