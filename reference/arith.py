"""Three arithmetics behind one set of formulas.

Every feature writes its distance formulas once, as numpy expressions over a
backend ``B``.  The same code then runs

* in float64 (``F64``), vectorised, for starting values and the coarse solve;
* in mpmath multiprecision (``MP``), on object arrays, to polish the minimiser;
* in mpmath interval arithmetic (``IV``), on object arrays, to enclose the
  gradient and Hessian rigorously for the certificate.

Decimal input is converted by :meth:`Backend.number`; in ``IV`` a decimal
string becomes the tightest interval that contains it, so data that have no
exact binary representation are still taken as the exact decimals they are.
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal
from typing import Any, Callable

import mpmath
import numpy as np
from mpmath import iv, mp

__all__ = ["Backend", "F64", "MP", "IV", "iv_lo", "iv_hi", "iv_mid", "iv_rad", "iv_abs_hi"]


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
