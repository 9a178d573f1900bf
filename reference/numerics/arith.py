"""Three arithmetics behind one set of formulas.

Every feature writes its distance formulas once, as numpy expressions over a
backend ``B``.  The same code then runs

* in float64 (``F64``), vectorised, for starting values and the coarse solve;
* in mpmath multiprecision (``MP``), on object arrays, to polish the minimiser;
* in mpmath interval arithmetic (``IV``), on object arrays, to enclose the
  gradient and Hessian rigorously for the certificate;
* in Arb ball arithmetic (``ARB``, python-flint's ``arb``, object arrays), a
  rigorous enclosure like ``IV`` at a few per cent of its cost, for the
  high-precision F(c) of the certificate;
* in MPFR (``GM``, gmpy2's ``mpfr``, object arrays), the same round-to-nearest
  floating point at the working precision as ``MP`` at a tenth of its cost, for
  the Newton polish.

:mod:`reference.numerics.fastiv` adds float64 interval arrays for the Hessian
enclosure J(X).  ``ARB`` and ``GM`` take their precision from a scope
(:func:`arb_precision`, :func:`gm_precision`); :func:`to_mp` and
:func:`arb_to_iv` bring their results back as mpmath numbers and intervals
exactly (``arb_to_iv`` rounds outward).

Decimal input is converted by :meth:`Backend.number`; in ``IV`` a decimal
string becomes the tightest interval that contains it, so data that have no
exact binary representation are still taken as the exact decimals they are.
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal
from typing import Any, Callable

import contextlib
import functools
import threading

import flint
import gmpy2
import mpmath
import numpy as np
from mpmath import iv, libmp, mp

__all__ = ["Backend", "F64", "MP", "IV", "ARB", "GM", "PRECISION_LOCK", "exclusive_precision", "arb_mid_rad", "iv_lo",
           "iv_hi", "iv_mid", "iv_rad", "iv_abs_hi", "arb_precision", "gm_precision", "to_mp", "arb_to_iv", "from_mp"]


@dataclass(frozen=True)
class Backend:
    """A scalar arithmetic and its elementwise functions on numpy arrays."""

    name: str
    number: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    dtype: Any

    def array(self, values) -> np.ndarray:
        """Convert a nested sequence of numbers or decimal strings."""
        if self.dtype is float:
            return np.array(values, dtype=float)
        flat = np.asarray(values, dtype=object)
        return np.frompyfunc(self.number, 1, 1)(flat).astype(object)

    def zeros(self, shape) -> np.ndarray:
        if self.dtype is float:
            return np.zeros(shape)
        out = np.empty(shape, dtype=object)
        out.fill(self.number(0))
        return out

    def square(self, x):
        # x**2 keeps interval enclosures tight (x*x would lose the sign dependency).
        return x**2


def _f64_number(x):
    if isinstance(x, Decimal):
        return float(x)
    return float(x)


def _mp_number(x):
    if isinstance(x, Decimal):
        return mp.mpf(str(x))
    if isinstance(x, float):
        return mp.mpf(repr(float(x)))
    return mp.mpf(x)


def _iv_number(x):
    if isinstance(x, Decimal):
        return iv.mpf(str(x))
    if isinstance(x, float):
        return iv.mpf(repr(float(x)))
    if isinstance(x, mpmath.mpf):
        return iv.mpf(x)
    return iv.mpf(x)


F64 = Backend("f64", _f64_number, np.sqrt, np.sin, np.cos, float)
MP = Backend(
    "mp",
    _mp_number,
    np.frompyfunc(lambda x: mp.sqrt(x), 1, 1),
    np.frompyfunc(lambda x: mp.sin(x), 1, 1),
    np.frompyfunc(lambda x: mp.cos(x), 1, 1),
    object,
)
IV = Backend(
    "iv",
    _iv_number,
    np.frompyfunc(lambda x: iv.sqrt(x), 1, 1),
    np.frompyfunc(lambda x: iv.sin(x), 1, 1),
    np.frompyfunc(lambda x: iv.cos(x), 1, 1),
    object,
)


def _arb_number(x):
    # a decimal is the exact fraction N/10^k; arb rounds it into a ball that contains it
    if isinstance(x, Decimal):
        if not x.is_finite():
            raise ValueError(f"{x} is not a finite number")
        return flint.arb(flint.fmpq(*x.as_integer_ratio()))
    if isinstance(x, str):
        return flint.arb(x)
    if isinstance(x, mpmath.mpf):
        if not mpmath.isfinite(x):
            raise ValueError(f"{x} is not a finite number")
        sign, man, exp, _ = x._mpf_
        return flint.arb((-int(man) if sign else int(man), int(exp)))   # ±man·2^exp, exact
    if isinstance(x, (int, float)):
        return flint.arb(x)
    raise TypeError(f"cannot convert {type(x).__name__} to an arb ball")


def _gm_number(x):
    if isinstance(x, Decimal):
        return gmpy2.mpfr(str(x))
    if isinstance(x, mpmath.mpf):
        if not mpmath.isfinite(x):
            return gmpy2.mpfr(str(x))
        sign, man, exp, _ = x._mpf_
        return gmpy2.mul_2exp(gmpy2.mpfr(-int(man) if sign else int(man)), int(exp))
    return gmpy2.mpfr(x)


ARB = Backend(
    "arb",
    _arb_number,
    np.frompyfunc(lambda x: x.sqrt(), 1, 1),
    np.frompyfunc(lambda x: x.sin(), 1, 1),
    np.frompyfunc(lambda x: x.cos(), 1, 1),
    object,
)
GM = Backend("gm", _gm_number, np.frompyfunc(gmpy2.sqrt, 1, 1), np.frompyfunc(gmpy2.sin, 1, 1),
             np.frompyfunc(gmpy2.cos, 1, 1), object)


#: Held by every public computation that sets a working precision (:func:`exclusive_precision`).
PRECISION_LOCK = threading.RLock()


def exclusive_precision(fn):
    """Run ``fn`` holding :data:`PRECISION_LOCK`.

    mpmath's, ``mpmath.iv``'s and python-flint's working precisions are
    process-wide settings.  A computation sets them and restores them when it
    ends, so two threads computing at once would change each other's precision
    half-way.  For example, a comparison restoring 53 bits while another is
    still at 50 digits made that other's digits of agreement wrong.  The
    library's entry points take turns instead.  The lock is reentrant, so they
    may call each other.  Processes are not affected.
    """
    @functools.wraps(fn)
    def locked(*args, **kwargs):
        with PRECISION_LOCK:
            return fn(*args, **kwargs)

    return locked


@contextlib.contextmanager
def arb_precision(bits: int):
    """Arb's working precision (python-flint's global ``ctx.prec``) within a scope."""
    saved = flint.ctx.prec
    flint.ctx.prec = int(bits)
    try:
        yield
    finally:
        flint.ctx.prec = saved


def gm_precision(bits: int):
    """A gmpy2 context with MPFR precision ``bits`` and rounding to nearest (a ``with`` scope)."""
    return gmpy2.context(precision=int(bits), round=gmpy2.RoundToNearest)


def from_mp(x, B):
    """An mpf (or number) in backend B; exact for mpf when B's precision is at least the mpf's."""
    return B.number(x)


def to_mp(x):
    """An mpfr (GM) value as an mpf, exactly at a precision at least the mpfr's."""
    if isinstance(x, mpmath.mpf):
        return x
    if isinstance(x, type(gmpy2.mpfr(0))):
        if gmpy2.is_finite(x):
            m, e = x.as_mantissa_exp()
            return mp.mpf((int(m), int(e)))
        return mp.mpf(str(x))
    return mp.mpf(x)


def _arb_mid_rad(x):
    mm, me = x.mid().man_exp()
    rm, re_ = x.rad().man_exp()
    return libmp.from_man_exp(int(mm), int(me)), libmp.from_man_exp(int(rm), int(re_))


def arb_mid_rad(x):
    """A finite arb ball's midpoint and radius as mpf, exactly (no rounding to ``mp.prec``)."""
    m, r = _arb_mid_rad(x)
    return mp.make_mpf(m), mp.make_mpf(r)


def arb_to_iv(x):
    """An arb ball as the mpmath interval [mid − rad, mid + rad], rounded outward to ``iv.prec``."""
    if not isinstance(x, flint.arb):
        x = flint.arb(x)
    if not x.is_finite():
        return iv.mpf([-mpmath.inf, mpmath.inf])
    m, r = _arb_mid_rad(x)
    lo = libmp.mpf_sub(m, r, iv.prec, libmp.round_floor)
    hi = libmp.mpf_add(m, r, iv.prec, libmp.round_ceiling)
    return iv.make_mpf((lo, hi))


def _as_iv(x):
    return x if hasattr(x, "_mpi_") else iv.mpf(x)


def iv_lo(x) -> mpmath.mpf:
    """Lower endpoint of an interval (or an exact number) as an mpf."""
    return mp.mpf(_as_iv(x)._mpi_[0])


def iv_hi(x) -> mpmath.mpf:
    """Upper endpoint of an interval (or an exact number) as an mpf."""
    return mp.mpf(_as_iv(x)._mpi_[1])


def iv_mid(x) -> mpmath.mpf:
    with mp.workprec(max(mp.prec, iv.prec) + 10):
        return (iv_lo(x) + iv_hi(x)) / 2


def iv_rad(x) -> mpmath.mpf:
    """An upper bound of the half-width."""
    return mpmath.fsub(iv_hi(x), iv_lo(x), prec=max(mp.prec, iv.prec) + 10, rounding="u") / 2


def iv_abs_hi(x) -> mpmath.mpf:
    """Upper bound of |x| over the interval."""
    return max(abs(iv_lo(x)), abs(iv_hi(x)))


def _defer_to_numpy(op):
    def wrapped(s, t):
        if isinstance(t, np.ndarray):
            return NotImplemented
        return op(s, t)

    wrapped.__name__ = op.__name__
    return wrapped


# mpmath's interval type tries to read any operand as an interval: a numpy
# array of two numbers would silently become the interval [arr[0], arr[1]],
# and any other array raises.  Make it hand arrays to numpy's elementwise rule.
_ivmpf = type(iv.mpf(0))
for _name in ("__add__", "__radd__", "__sub__", "__rsub__", "__mul__", "__rmul__",
              "__truediv__", "__rtruediv__", "__pow__", "__rpow__"):
    setattr(_ivmpf, _name, _defer_to_numpy(getattr(_ivmpf, _name)))
