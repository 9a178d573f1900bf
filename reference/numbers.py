"""Decimal input and output: exact decimals in, decimal strings with bounds out."""
from __future__ import annotations

import math
from decimal import ROUND_CEILING, Decimal, InvalidOperation, localcontext

from mpmath import mp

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
    """b rounded *up* to two significant digits, e.g. '3.2e-38'."""
    if b <= 0:
        return "0"
    b = b * _INFLATE  # cover the rounding of the conversion below
    d = Decimal(mp.nstr(b, 25, min_fixed=1, max_fixed=0))
    e = d.adjusted()
    with localcontext() as ctx:
        ctx.rounding = ROUND_CEILING
        q = d.quantize(Decimal(1).scaleb(e - 1))
    e = q.adjusted()
    digits = q.as_tuple().digits
    mant = f"{digits[0]}.{digits[1] if len(digits) > 1 else 0}"
    return f"{mant}e{e}"
