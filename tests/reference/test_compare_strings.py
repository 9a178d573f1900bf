"""The report's digit strings computed in float64 where that is safe (core._ceil_log10, core._lre_string) are the
strings the 50-digit mpmath logarithms give, including next to the integers and rounding boundaries."""
from __future__ import annotations

import math
import random

from mpmath import mp

from reference.compare.core import _ceil_log10, _lre_string


def _values(rng):
    with mp.workdps(50):
        out = [mp.mpf(10) ** k for k in range(-30, 31)]                       # exact powers of ten
        out += [mp.mpf(10) ** k * (1 + mp.mpf(10) ** -e) for k in (-7, 0, 12) for e in (5, 9, 12, 20, 40)]
        out += [mp.mpf(10) ** k * (1 - mp.mpf(10) ** -e) for k in (-7, 0, 12) for e in (5, 9, 12, 20, 40)]
        out += [mp.mpf(10) ** (mp.mpf(rng.uniform(-40, 40))) for _ in range(2000)]
        out += [mp.mpf(10) ** (mp.mpf(k) / 10 + mp.mpf(1) / 20 + mp.mpf(10) ** -e)
                for k in range(-100, 300, 7) for e in (3, 8, 15, 30)]          # next to an LRE's .x5 boundary
    return out


def test_ceil_log10_is_mpmaths():
    with mp.workdps(50):
        for x in _values(random.Random(1)):
            assert _ceil_log10(x) == int(math.ceil(float(mp.log10(x)))), x


def test_lre_string_is_mpmaths():
    rng = random.Random(2)
    with mp.workdps(50):
        scale = mp.mpf("123.456")
        for x in _values(rng):
            err = x * scale if x < 1 else scale / x         # err/scale = x ≤ 1 mostly: LRE ≥ 0
            for cap in (mp.mpf(31), -mp.log10(err / scale), mp.mpf("14.2"), mp.mpf(0)):
                lre = min(cap, -mp.log10(err / scale))
                assert _lre_string(err, scale, cap) == f"{float(max(lre, 0)):.1f}", (x, cap)
