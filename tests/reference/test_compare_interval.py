"""reference.compare.interval: GIV's endpoints are mpmath.iv's, bit for bit, for every operation the comparison uses."""
from __future__ import annotations

import itertools
import random

import pytest
from mpmath import iv, mp

from reference.compare.interval import GIV_CONTEXT, giv, to_iv


def _operands(rng, n):
    """Intervals of every sign pattern, thin and wide, with endpoints of more bits than iv.prec, zeros, infinities."""
    special = [iv.mpf(0), iv.mpf([0, 2]), iv.mpf([-3, 0]), iv.mpf([-1, 1]), iv.mpf(["-inf", "inf"]),
               iv.mpf([1, "inf"]), iv.mpf(["-inf", -2]), iv.mpf(["-inf", 0]), iv.mpf([0, "inf"]), iv.mpf(5),
               iv.mpf([-0.5, 0.25])]
    out = list(special)
    with mp.workprec(iv.prec + 40):
        for _ in range(n):
            scale = mp.mpf(10) ** rng.randint(-20, 20)
            a = mp.mpf(rng.uniform(-1, 1)) * scale + mp.mpf(rng.random()) * scale * mp.mpf(2) ** -100
            w = abs(a) * mp.mpf(10) ** rng.choice([-30, -16, -3, 0, 1])
            lo, hi = a - w * rng.random(), a + w * rng.random()
            out.append(iv.mpf([lo, hi]))        # rounded outward to iv.prec
    return out


@pytest.fixture(autouse=True)
def _precision():
    saved = iv.prec
    iv.prec = 169
    yield
    iv.prec = saved


def _same(x, y):
    assert to_iv(x)._mpi_ == y._mpi_, (x, y)


@pytest.mark.parametrize("op", ["add", "sub", "mul", "div"])
def test_binary_operations_give_mpmath_iv_endpoints(op):
    rng = random.Random(op)
    xs = _operands(rng, 40)
    f = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
         "div": lambda a, b: a / b}[op]
    for a, b in itertools.product(xs, xs):
        _same(f(giv(a), giv(b)), f(a, b))
        _same(f(giv(a), b), f(a, b))             # an mpmath.iv operand on either side
        _same(f(a, giv(b)), f(a, b))


def test_numbers_as_operands_are_rounded_as_mpmath_iv_rounds_them():
    rng = random.Random(2)
    numbers = [2, -3, 360, 0, 0.1, mp.mpf(1) / 3]
    with mp.workprec(300):
        numbers.append(mp.mpf(2).sqrt())        # more bits than iv.prec: rounded outward
    for a in _operands(rng, 20):
        for t in numbers:
            for f in (lambda x, y: x + y, lambda x, y: x - y, lambda x, y: x * y, lambda x, y: x / y):
                _same(f(giv(a), t), f(a, t))
                if not isinstance(t, mp.mpf):    # an mpf on the left is mpmath's own (mpf) arithmetic, either way
                    _same(f(t, giv(a)), f(t, a))


def test_unary_operations_and_functions_give_mpmath_iv_endpoints():
    rng = random.Random(3)
    for a in _operands(rng, 60):
        g = giv(a)
        _same(g ** 2, a ** 2)
        _same(-g, -a)
        _same(abs(g), abs(a))
        _same(+g, +a)
        if a._mpi_[0] != mp.mpf("-inf")._mpf_ and iv.mpf(a.a) >= 0:
            _same(GIV_CONTEXT.sqrt(g), iv.sqrt(a))
        if mp.isfinite(a.a) and mp.isfinite(a.b):
            _same(GIV_CONTEXT.atan2(g, giv(iv.mpf([1, 2]))), iv.atan2(a, iv.mpf([1, 2])))
            _same(GIV_CONTEXT.cos(g), iv.cos(a))
            _same(GIV_CONTEXT.sin(g), iv.sin(a))
    _same(GIV_CONTEXT.pi, +iv.pi)


def test_the_precision_follows_mpmath_iv():
    a, b = iv.mpf(1), iv.mpf(3)
    for prec in (53, 113, 200):
        iv.prec = prec
        _same(giv(a) / giv(b), a / b)


def test_float_balls_of_giv_are_those_of_mpmath_iv():
    """fast.ball (the screens' float64 balls) reads a GIV's endpoints to the same floats as an mpmath.iv interval's."""
    from reference.compare.fast import ball

    rng = random.Random(5)
    saved = mp.prec
    try:
        mp.prec = iv.prec
        for a in _operands(rng, 200):
            assert ball(giv(a)) == ball(a), a
    finally:
        mp.prec = saved
