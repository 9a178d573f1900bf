"""Decimal input (the coordinates' fast path) and output (upward-rounded bound strings)."""
from __future__ import annotations

from decimal import ROUND_CEILING, Decimal, localcontext

import numpy as np
from mpmath import mp

import pytest

from reference.errors import InputError
from reference.numerics.numbers import MAX_DIGITS, bound_string, centroid, decimal_or_none, to_decimal


def _bound_string_by_decimal(b) -> str:
    """The plain statement of bound_string: nstr to 25 digits, then the decimal rounded up to two."""
    if b <= 0:
        return "0"
    b = b * (1 + mp.mpf(2) ** -40)
    d = Decimal(mp.nstr(b, 25, min_fixed=1, max_fixed=0))
    with localcontext() as ctx:
        ctx.rounding = ROUND_CEILING
        q = d.quantize(Decimal(1).scaleb(d.adjusted() - 1))
    digits = q.as_tuple().digits
    return f"{digits[0]}.{digits[1] if len(digits) > 1 else 0}e{q.adjusted()}"


def test_bound_strings_round_up_to_two_digits_as_the_decimal_statement_does():
    rng = np.random.default_rng(2)
    mp.dps = 50
    values = [mp.mpf(x) for x in ("1", "0.5", "9.95", "9.9999999", "1e-300", "3.2e-38", "99.5", "1e20", "7")]
    values += [mp.mpf(10) ** int(k) for k in range(-40, 40, 7)]
    # two-digit decimals and numbers just beside them, where the rounding up decides
    for m in range(10, 100, 7):
        for e in (-30, -5, 0, 12):
            x = mp.mpf(m) * mp.mpf(10) ** (e - 1)
            values += [x, x * (1 + mp.mpf(2) ** -45), x * (1 - mp.mpf(2) ** -45), x * (1 - mp.mpf(2) ** -38)]
    values += [mp.mpf(float(v)) * mp.mpf(10) ** int(k)
               for v, k in zip(rng.uniform(0.1, 10, 400), rng.integers(-60, 60, 400))]
    for x in values:
        s = bound_string(x)
        assert s == _bound_string_by_decimal(x), x
        assert mp.mpf(s) >= x                     # an upper bound
        assert mp.mpf(s) <= x * mp.mpf("1.11")    # and a tight one: two digits
    assert bound_string(mp.zero) == bound_string(-mp.one) == "0"


# strings at the edges of what to_decimal accepts, and beyond them
_EDGE_STRINGS = [
    "0", "-0", "0.000", "-0.000e-5", "  12.5 ", "+3", "1e99", "9.99e99", "1e100", "-1e100", "1e-400", "9e-401",
    "1.000e-400", "10e-401", "0e-9999", "1" * MAX_DIGITS, "1" * (MAX_DIGITS + 1), "0." + "0" * 998 + "1",
    "NaN", "inf", "-Infinity", "sNaN", "1,5", "", " ", "0x10", "1e", "--1", "12.5\n", "\u0661\u0662",
]


def _same_decimal(a: Decimal, b: Decimal) -> bool:
    """Equal as Decimals *and* in their representation (sign, coefficient, exponent) and type."""
    return type(a) is type(b) and a.as_tuple() == b.as_tuple()


def test_the_fast_decimal_path_returns_what_to_decimal_returns_or_defers_to_it():
    rng = np.random.default_rng(7)
    values = list(_EDGE_STRINGS)
    values += [f"{v:.{k}f}" for v, k in zip(rng.normal(0, 300, 300), rng.integers(0, 12, 300))]
    values += [f"{v:.6e}" for v in rng.normal(0, 1e-200, 50)] + [repr(float(v)) for v in rng.normal(0, 1e30, 50)]
    values += [1.5, 2, True, Decimal("1.50"), None, b"1.5"]        # not strings: always to_decimal's
    accepted = 0
    for x in values:
        fast = decimal_or_none(x)
        try:
            slow = to_decimal(x)
        except InputError:
            assert fast is None, x                       # a refused value is never accepted at a glance
            continue
        if fast is not None:
            accepted += 1
            assert _same_decimal(fast, slow), x
        else:
            assert not isinstance(x, str) or len(x) > MAX_DIGITS or not x.strip(), x
    assert accepted >= 400                               # the fast path does take the common case


def test_the_centroid_is_the_rounded_mean_in_the_points_order():
    rng = np.random.default_rng(8)
    pts = [[Decimal(f"{v:.{k}f}") for v in row] for row, k in zip(rng.normal(50, 20, (200, 3)), rng.integers(0, 7, 200))]
    exp = min(x.as_tuple().exponent for p in pts for x in p)
    with localcontext() as ctx:
        ctx.prec = 400
        expected = [(sum(p[i] for p in pts) / len(pts)).quantize(Decimal(1).scaleb(exp - 2)) for i in range(3)]
    got = centroid(pts)
    assert all(_same_decimal(g, e) for g, e in zip(got, expected))
