"""Decimal output: upward-rounded bound strings."""
from __future__ import annotations

from decimal import ROUND_CEILING, Decimal, localcontext

import numpy as np
from mpmath import mp

from reference.numerics.numbers import bound_string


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
