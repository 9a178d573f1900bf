"""Decimal input and output: exact decimals in, decimal strings with bounds out."""
from __future__ import annotations

import math
from decimal import Decimal, InvalidOperation, localcontext

from mpmath import libmp, mp
from mpmath.libmp import libmpf

from .errors import InputError

__all__ = ["to_decimal", "fixed", "bound_string", "decimals_for", "centroid"]


def to_decimal(x, what: str = "a coordinate") -> Decimal:
    """An exact Decimal for a decimal string, an int or a float (at its shortest repr)."""
    if isinstance(x, bool):
        raise InputError(f"{what} must be a number, got {x!r}")
    if isinstance(x, Decimal):
        d = x
    elif isinstance(x, int):
        d = Decimal(x)
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise InputError(f"{what} must be finite, got {x!r}")
        d = Decimal(repr(float(x)))
    elif isinstance(x, str):
        try:
            d = Decimal(x.strip())
        except InvalidOperation:
            raise InputError(f"{what} must be a number, got {x!r}") from None
    else:
        raise InputError(f"{what} must be a number or a decimal string, got {type(x).__name__}")
    if not d.is_finite():
        raise InputError(f"{what} must be finite, got {x!r}")
    return d


def centroid(points: list[list[Decimal]]) -> list[Decimal]:
    """The centroid rounded to the data's own decimals (+2): an exact, fixed frame origin."""
    n = len(points)
    dim = len(points[0])
    exp = min(min(p[i].as_tuple().exponent for p in points) for i in range(dim))
    quantum = Decimal(1).scaleb(int(exp) - 2)
    with localcontext() as ctx:
        ctx.prec = 200
        return [(sum(p[i] for p in points) / n).quantize(quantum) for i in range(dim)]


def decimals_for(scale, sig: int) -> int:
    """Decimal places that give ``sig`` significant digits at magnitude ``scale``."""
    if scale == 0:
        return sig
    return int(sig - 1 - math.floor(float(mp.log10(abs(scale)))))


def fixed(x, decimals: int) -> str:
    """x rounded to ``decimals`` places, as a plain decimal string (no exponent)."""
    scaled = mp.nint(x * mp.mpf(10) ** decimals)
    with localcontext() as ctx:
        ctx.prec = 1000
        d = Decimal(int(scaled)).scaleb(-decimals)
    s = format(d, "f")
    if s.startswith("-") and Decimal(s) == 0:
        s = s[1:]
    return s


_INFLATE = 1 + mp.mpf(2) ** -40    # exact at any precision above 40 bits


def bound_string(b) -> str:
    """b rounded *up* to two significant digits, e.g. '3.2e-38'.

    The value inflated by 2^-40 is written with 25 significant digits (as
    ``mp.nstr`` does, from mpmath's own digit generation) and that decimal is
    rounded up to two digits.
    """
    if b <= 0:
        return "0"
    b = b * _INFLATE  # cover the rounding of the conversion below
    s = b._mpf_
    if s in (libmp.finf, libmp.fnan):
        return str(b)
    _, digits, e = libmpf.to_digits_exp(s, 35)
    digits, shift = libmpf.round_digits(s[0], digits, 25, 10)
    e += shift
    m = int(digits[:2]) + (1 if digits[2:].strip("0") else 0)
    if m == 100:
        m, e = 10, e + 1
    return f"{m // 10}.{m % 10}e{e}"
