"""Decimal input and output: exact decimals in, decimal strings with bounds out."""
from __future__ import annotations

import math
import re
from decimal import Context, Decimal, Inexact, InvalidOperation, localcontext

import numpy as np
from mpmath import libmp, mp
from mpmath.libmp import libmpf

from ..errors import InputError

__all__ = ["JSONNumber", "MAX_DIGITS", "shown", "check_range", "to_decimal", "decimal_or_none", "fixed", "bound_string",
           "decimals_for", "centroid", "centroid_of_sums", "ScaledRows", "scaled_decimals",
           "centre_scaled"]


#: Numbers are read with at most this many significant digits (a longer one is refused, not truncated).
MAX_DIGITS = 1000
#: Nonzero numbers are read from 1e-400 (below every binary64 subnormal) to below 1e100 in magnitude.
MIN_EXPONENT, MAX_EXPONENT = -400, 100


class JSONNumber(Decimal):
    """A number that came as a JSON number, not as a string: it denotes a binary64 double (RFC 8259 §6).

    Its digits are kept exactly as written (a Decimal); the type only records
    where it came from, so that the comparison can read it as the double it
    denotes (:func:`reference.compare.submission.quantization`).
    """

    __slots__ = ()


def shown(x, limit: int = 40) -> str:
    """``x`` as written, cut to ``limit`` characters with its length said: an error never echoes a 100 KB value."""
    s = x if isinstance(x, str) else repr(x) if not isinstance(x, Decimal) else str(x)
    if len(s) <= limit:
        return repr(s) if isinstance(x, str) else s
    cut = f"{s[:limit // 2]}…{s[-8:]}"
    return f"{cut!r} ({len(s)} characters)" if isinstance(x, str) else f"{cut} ({len(s)} characters)"


def to_decimal(x, what: str = "a coordinate") -> Decimal:
    """An exact Decimal for a decimal string, an int or a float (at its shortest repr).

    Refused with one sentence (:class:`InputError`): anything not a finite
    number, more than :data:`MAX_DIGITS` significant digits, and a nonzero
    magnitude outside [1e-400, 1e100) — far beyond any coordinate a fit or a
    comparison can use, and where exact decimal arithmetic on them would need
    unbounded precision.  A :class:`JSONNumber` stays one.
    """
    if isinstance(x, bool):
        raise InputError(f"{what} must be a number, got {x!r}")
    if isinstance(x, Decimal):
        d = x
    elif isinstance(x, int):
        if x.bit_length() > 4 * MAX_DIGITS:     # before the conversion, which is quadratic in the digits
            raise InputError(f"{what} has more than {MAX_DIGITS} digits; fitref reads at most {MAX_DIGITS}")
        d = Decimal(x)
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise InputError(f"{what} must be finite, got {x!r}")
        d = Decimal(repr(float(x)))
    elif isinstance(x, str):
        try:
            d = Decimal(x.strip())
        except InvalidOperation:
            raise InputError(f"{what} must be a number, got {shown(x)}") from None
    else:
        raise InputError(f"{what} must be a number or a decimal string, got {type(x).__name__}")
    if not d.is_finite():
        raise InputError(f"{what} must be finite, got {shown(x)}")
    check_range(d, what)
    return d


def decimal_or_none(x):
    """The Decimal :func:`to_decimal` returns for a decimal string it accepts at a glance, else None.

    The common case of a point coordinate, at a fraction of its cost: a
    ``str`` of at most :data:`MAX_DIGITS` characters (so no more digits) that
    reads as a finite Decimal whose magnitude is 0 or in the accepted range.
    Anything else, accepted or not, gives None, and the caller asks
    :func:`to_decimal` (which then returns the same value or raises its
    sentence): the result never differs from ``to_decimal(x)``.
    """
    if type(x) is not str or len(x) > MAX_DIGITS:
        return None
    try:
        d = Decimal(x.strip())
    except InvalidOperation:
        return None
    if not d.is_finite():
        return None
    # for a finite nonzero Decimal, adjusted() is check_range's len(digits) − 1 + exponent
    if not d.is_zero() and not MIN_EXPONENT <= d.adjusted() < MAX_EXPONENT:
        return None
    return d


def check_range(d: Decimal, what: str) -> None:
    """Refuse a decimal with too many digits or a magnitude out of range (see :func:`to_decimal`)."""
    sign, digits, exp = d.as_tuple()
    if len(digits) > MAX_DIGITS:
        raise InputError(f"{what} has {len(digits)} significant digits; fitref reads at most {MAX_DIGITS}")
    if d.is_zero():
        return
    adjusted = len(digits) - 1 + exp        # the exponent of the leading digit
    if adjusted >= MAX_EXPONENT:
        raise InputError(f"{what} is too large ({shown(d)}): fitref reads magnitudes below 1e{MAX_EXPONENT}")
    if adjusted < MIN_EXPONENT:
        raise InputError(f"{what} is too small ({shown(d)}): fitref reads 0 and magnitudes from 1e{MIN_EXPONENT}; "
                         f"write 0 for a value this close to it")


def centroid(points: list[list[Decimal]]) -> list[Decimal]:
    """The centroid rounded to the data's own decimals (+2): an exact, fixed frame origin."""
    n = len(points)
    cols = list(zip(*points))
    exp = min(min(x.as_tuple().exponent for x in col) for col in cols)
    top = max((x.adjusted() for col in cols for x in col if not x.is_zero()), default=0)
    with localcontext() as ctx:
        ctx.prec = _centroid_precision(n, exp, top)
        # the sums in the points' order, as a sum over each row's i-th entry would take them
        sums = [sum(col) for col in cols]
    return centroid_of_sums(sums, n, exp, top)


def _centroid_precision(n: int, exp: int, top: int) -> int:
    # every digit from the sum's leading one down to the quantum (to_decimal bounds both ends)
    return max(200, top + len(str(n)) - int(exp) + 10)


def centroid_of_sums(sums: list[Decimal], n: int, exp: int, top: int) -> list[Decimal]:
    """:func:`centroid` from the exact column sums of ``n`` points, their smallest exponent and largest adjusted one."""
    quantum = Decimal(1).scaleb(int(exp) - 2)
    with localcontext() as ctx:
        ctx.prec = _centroid_precision(n, exp, top)
        return [(s / n).quantize(quantum) for s in sums]


#: exact decimal arithmetic for values of a few dozen digits (a rounding would raise)
_EXACT = Context(prec=1000, traps=[Inexact, InvalidOperation])
#: digits of a coordinate that :func:`scaled_decimals` takes as an integer: centred at two more places
#: (:func:`centroid`), the numerators stay below 2·10¹⁵ < 2⁵³, exact in float64
SCALED_DIGITS = 13


class ScaledRows:
    """Exact decimal rows held as integers over one power of ten: row i, column j is ``numerators[i, j] / 10**places``.

    ``numerators`` is an int64 array with every |N| ≤ 2⁵³ and ``places`` ≤ 22, so
    that N and 10^places are exact float64 numbers (5²² < 2⁵³) and one IEEE
    division gives the correctly rounded value (:meth:`floats`, the same as
    ``float`` of the Decimal); the other arithmetics convert from the integers
    too, which costs a fraction of reading a Decimal.  Iterating, ``len`` and
    indexing give the Decimal rows, built on first use (:meth:`decimals`).
    """

    __slots__ = ("numerators", "places", "_decimals")

    def __init__(self, numerators: np.ndarray, places: int):
        self.numerators = numerators
        self.places = int(places)
        self._decimals = None

    @property
    def denominator(self) -> int:
        return 10**self.places

    @property
    def shape(self):
        return self.numerators.shape

    def floats(self) -> np.ndarray:
        """The correctly rounded float64 values (exact operands, one correctly rounded division each)."""
        return self.numerators.astype(float) / float(self.denominator)

    def decimals(self) -> list[list[Decimal]]:
        """The rows as Decimals with exponent −places (the representation a Decimal subtraction gives)."""
        if self._decimals is None:
            e = -self.places
            self._decimals = [[Decimal(v).scaleb(e, _EXACT) for v in row] for row in self.numerators.tolist()]
        return self._decimals

    def __len__(self):
        return self.numerators.shape[0]

    def __iter__(self):
        return iter(self.decimals())

    def __getitem__(self, key):
        return self.decimals()[key]


def scaled_decimals(rows: list[list]) -> tuple[np.ndarray, int] | None:
    """(N, k) with ``rows[i][j] == N[i, j] / 10**k`` exactly, for plain decimal strings, else None.

    Taken when every coordinate is a ``str`` of the form ``[+-]digits.digits``
    with the same number k of places (or ``[+-]digits`` for every one, k = 0),
    at most :data:`SCALED_DIGITS` digits in all, and none is a negative zero:
    exactly the strings whose Decimal is the integer of their digits over 10^k
    (what :func:`decimal_or_none` returns for them).  Anything else gives None
    and the caller reads the rows one value at a time, with its sentences for
    bad input.
    """
    flat = [v for row in rows for v in row]
    if not flat or not all(type(v) is str for v in flat):
        return None
    first = flat[0]
    point = first.find(".")
    k = len(first) - point - 1 if point >= 0 else 0
    if k > SCALED_DIGITS - 1:
        return None
    text = "\n".join(flat)
    if text.count("\n") != len(flat) - 1:     # a value holding a line break
        return None
    if not _plain_pattern(k).fullmatch(text):
        return None
    try:
        N = np.array(text.replace(".", "").split("\n"), dtype=np.int64)
    except (ValueError, OverflowError):
        return None
    zeros = np.flatnonzero(N == 0)
    if any(flat[i].startswith("-") for i in zeros.tolist()):
        return None                             # −0 keeps its sign as a Decimal
    return N.reshape(len(rows), -1), k


def centre_scaled(N: np.ndarray, k: int) -> tuple[list[Decimal], ScaledRows]:
    """(c0, the centred rows) of the points N/10^k (:func:`scaled_decimals`): :func:`centroid` and the exact shift.

    c0 is :func:`centroid_of_sums` of the exact integer column sums, so the same
    Decimals as :func:`centroid` of the points; it has k + 2 places, and the
    centred numerators N·100 − c0·10^(k+2) are the Decimal differences exactly
    (below 2·10¹⁵ in magnitude for :data:`SCALED_DIGITS` digits).
    """
    n = N.shape[0]
    biggest = int(np.abs(N).max())
    top = len(str(biggest)) - 1 - k if biggest else 0          # the largest adjusted exponent
    sums = [Decimal(sum(col)).scaleb(-k, _EXACT) for col in N.T.tolist()]
    c0 = centroid_of_sums(sums, n, -k, top)
    C = np.array([int(c.scaleb(k + 2, _EXACT)) for c in c0], dtype=np.int64)   # c0's exponent is −(k + 2)
    return c0, ScaledRows(N * 100 - C, k + 2)


_PATTERNS = {}


def _plain_pattern(k: int):
    if k not in _PATTERNS:
        head = SCALED_DIGITS - k
        one = rf"[+-]?[0-9]{{1,{head}}}" + (rf"\.[0-9]{{{k}}}" if k else "")
        _PATTERNS[k] = re.compile(rf"(?:{one}\n)*{one}")
    return _PATTERNS[k]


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
