"""``mpmath.iv``'s interval arithmetic on gmpy2's MPFR numbers: the same endpoints, at a fraction of the cost.

The comparison's guaranteed bounds are enclosures computed in ``mpmath.iv``
(:mod:`.measures`, :mod:`.enclose`, :mod:`.screen`) over the quantization
boxes of the submission and the certified boxes of the reference.  Each
``mpmath.iv`` operation costs some ten microseconds, most of it mpmath's
operator dispatch and the pure-Python arithmetic of its ``libmp`` tuples; a
comparison makes about a thousand of them per submission.

:class:`GIV` is the same interval arithmetic: every endpoint is the one
``mpmath.iv`` computes, bit for bit, so every bound, uncertainty and verdict
printed from it is too.  The reason is that ``libmpi`` (mpmath's interval
module) forms each endpoint as one correctly rounded operation on endpoints —
``mpf_add``/``mpf_sub``/``mpf_mul``/``mpf_div``/``mpf_sqrt`` at ``iv.prec``
bits, toward −∞ for the lower and +∞ for the upper end, with the case analysis
on the operands' signs of ``mpi_mul``, ``mpi_div``, ``mpi_square`` and
``mpi_abs`` — and MPFR's operations in ``RoundDown``/``RoundUp`` at the same
precision are correctly rounded too: the same real number rounded the same way
to the same number of bits is the same binary number.  The case analysis is
copied from ``libmpi`` (including its infinities and NaN replacements).
Everything else — ``atan2``, ``tan``, ``cos``, ``sin``, π, powers other than
squares, the square root of an interval reaching below 0, comparisons — is
handed to ``mpmath.iv`` itself on the same endpoints, converted exactly both
ways.  The precision is read from ``mpmath.iv`` at each operation, so a
:class:`GIV` rounds where an ``mpmath.iv`` interval would.  An ``mpmath.iv``
operand's endpoints and an mpf operand are taken exactly (as ``libmpi`` and
``mpmath.iv.convert`` take them), an int or a float is rounded to ``iv.prec``
outward (as ``mpmath.iv.convert`` rounds it).
``tests/reference/test_compare_interval.py`` checks the endpoints against
``mpmath.iv`` on random and edge-case operands.

``GIV_CONTEXT`` stands where ``mpmath.iv`` stood for :class:`.measures.Arith`.
``_mpi_`` gives the endpoints as mpmath's tuples, so ``iv_lo``/``iv_hi``,
``mpmath.iv.mpf(x)`` and :func:`.uncertainty.enclosure_bound` read a
:class:`GIV` as they read an ``mpmath.iv`` interval.

References
----------
MPFR's correct rounding (L. Fousse et al., "MPFR: A multiple-precision binary
floating-point library with correct rounding", ACM TOMS 33 (2007), art. 13);
mpmath's ``libmp/libmpi.py`` (the case analysis copied here) and
``libmp/libmpf.py`` (correctly rounded ``mpf_*`` operations).
"""
from __future__ import annotations

import gmpy2
import numpy as np
from gmpy2 import mpfr
from mpmath import iv, libmp
from mpmath.libmp import finf, fnan, fninf, from_man_exp, fzero

__all__ = ["GIV", "GIV_CONTEXT", "giv", "to_iv", "giv_points", "midpoint_float", "from_mpf"]

_PREC = iv._prec            # mpmath.iv's precision cell: every operation rounds at iv.prec, as mpmath.iv's do
_CONTEXTS: dict = {}
_EXACT: dict = {}
_INF, _NINF, _NAN = mpfr("inf"), mpfr("-inf"), mpfr("nan")
_ZERO = mpfr(0)
_is_nan = gmpy2.is_nan
_is_finite = gmpy2.is_finite


_LAST = [None, None]         # the last precision asked for and its contexts


def _ctx():
    """(toward −∞, toward +∞) contexts at iv.prec."""
    p = _PREC[0]
    if _LAST[0] == p:
        return _LAST[1]
    c = _CONTEXTS.get(p)
    if c is None:
        c = _CONTEXTS[p] = (gmpy2.context(precision=p, round=gmpy2.RoundDown),
                            gmpy2.context(precision=p, round=gmpy2.RoundUp))
    _LAST[0], _LAST[1] = p, c
    return c


def _exact_ctx(bits: int):
    p = max(64, -(-bits // 64) * 64)
    c = _EXACT.get(p)
    if c is None:
        c = _EXACT[p] = gmpy2.context(precision=p, round=gmpy2.RoundToNearest)
    return c


def _special(t):
    if t == fzero:
        return _ZERO
    if t == finf:
        return _INF
    if t == fninf:
        return _NINF
    return _NAN


def _from_mpf_exact(t):
    """An mpf tuple as an mpfr, exactly."""
    sign, man, exp, bc = t
    if not man:
        return _special(t)
    return _exact_ctx(bc).mul_2exp(-man if sign else man, exp)


def _from_mpf_rounded(t, c):
    """An mpf tuple rounded by context ``c`` (iv.prec, toward −∞ or +∞)."""
    sign, man, exp, bc = t
    if not man:
        return _special(t)
    return c.mul_2exp(-man if sign else man, exp)


def _to_mpf(x):
    """An mpfr as an mpf tuple, exactly (normalised as mpmath keeps them)."""
    if not _is_finite(x):
        if _is_nan(x):
            return fnan
        return finf if x > 0 else fninf
    if not x:
        return fzero
    m, e = x.as_mantissa_exp()
    return from_man_exp(m, int(e))


def _neg(x):
    """−x exactly (gmpy2's unary minus rounds to the global context's precision)."""
    return _exact_ctx(x.precision).minus(x)


def _sign(x) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


class GIV:
    """A closed interval [lo, hi] of mpfr endpoints with ``mpmath.iv``'s arithmetic (see the module's note)."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi):
        self.lo = lo
        self.hi = hi

    # -- what reads it as an mpmath.iv interval -------------------------------------------------------------------
    @property
    def _mpi_(self):
        return _to_mpf(self.lo), _to_mpf(self.hi)

    def __repr__(self):
        return f"GIV([{self.lo}, {self.hi}])"

    # -- arithmetic -----------------------------------------------------------------------------------------------
    def __add__(s, t):
        if type(t) is not GIV:
            t = _coerce(t)
            if t is NotImplemented:
                return t
        D, U = _ctx()
        a = D.add(s.lo, t.lo)
        b = U.add(s.hi, t.hi)
        if _is_nan(a):
            a = _NINF
        if _is_nan(b):
            b = _INF
        return GIV(a, b)

    __radd__ = __add__

    def __sub__(s, t):
        if type(t) is not GIV:
            t = _coerce(t)
            if t is NotImplemented:
                return t
        return _sub(s, t)

    def __rsub__(s, t):
        t = _coerce(t)
        if t is NotImplemented:
            return t
        return _sub(t, s)

    def __mul__(s, t):
        if type(t) is not GIV:
            t = _coerce(t)
            if t is NotImplemented:
                return t
        return _mul(s, t)

    __rmul__ = __mul__

    def __truediv__(s, t):
        if type(t) is not GIV:
            t = _coerce(t)
            if t is NotImplemented:
                return t
        return _div(s, t)

    def __rtruediv__(s, t):
        t = _coerce(t)
        if t is NotImplemented:
            return t
        return _div(t, s)

    def __pow__(s, n):
        if isinstance(n, int) and not isinstance(n, bool):
            if n == 2:
                return _square(s)
            if n == 1:
                return s
        if isinstance(n, np.ndarray):
            return NotImplemented
        return giv(to_iv(s) ** (to_iv(n) if isinstance(n, GIV) else n))

    def __rpow__(s, t):
        if isinstance(t, np.ndarray):
            return NotImplemented
        return giv((to_iv(t) if isinstance(t, GIV) else iv.convert(t)) ** to_iv(s))

    def __neg__(s):
        D, U = _ctx()
        return GIV(D.minus(s.hi), U.minus(s.lo))

    def __pos__(s):
        D, U = _ctx()
        return GIV(D.plus(s.lo), U.plus(s.hi))

    def __abs__(s):
        D, U = _ctx()
        a, b = s.lo, s.hi
        if a >= 0:
            return GIV(D.plus(a), U.plus(b))
        if b >= 0:
            na = _neg(a)
            return GIV(_ZERO, U.plus(b) if na < b else U.plus(na))
        return GIV(D.minus(b), U.minus(a))

    # -- comparisons: mpmath.iv's (which raise on overlapping intervals) --------------------------------------------
    def __lt__(s, t):
        return to_iv(s) < _as_iv_operand(t)

    def __le__(s, t):
        return to_iv(s) <= _as_iv_operand(t)

    def __gt__(s, t):
        return to_iv(s) > _as_iv_operand(t)

    def __ge__(s, t):
        return to_iv(s) >= _as_iv_operand(t)

    def __eq__(s, t):
        return to_iv(s) == _as_iv_operand(t)

    def __ne__(s, t):
        return to_iv(s) != _as_iv_operand(t)

    __hash__ = None


def _as_iv_operand(t):
    return to_iv(t) if isinstance(t, GIV) else t


def _coerce(t):
    if type(t) is GIV:
        return t
    if isinstance(t, np.ndarray):
        return NotImplemented
    if hasattr(t, "_mpi_"):
        a, b = t._mpi_            # an mpmath.iv interval: its endpoints exactly, as libmpi takes them
        return GIV(_from_mpf_exact(a), _from_mpf_exact(b))
    D, U = _ctx()
    if isinstance(t, int) and not isinstance(t, bool):
        return GIV(D.mul_2exp(t, 0), U.mul_2exp(t, 0))
    if hasattr(t, "_mpf_"):       # an mpf: exactly (mpmath.iv's convert_mpf_ takes its tuple as it is)
        x = _from_mpf_exact(t._mpf_)
        return GIV(x, x)
    if isinstance(t, float):
        x = libmp.from_float(t)
        return GIV(_from_mpf_rounded(x, D), _from_mpf_rounded(x, U))
    return giv(iv.convert(t))


def _sub(s, t):
    D, U = _ctx()
    a = D.sub(s.lo, t.hi)
    b = U.sub(s.hi, t.lo)
    if _is_nan(a):
        a = _NINF
    if _is_nan(b):
        b = _INF
    return GIV(a, b)


def _mul(s, t):
    """libmpi.mpi_mul."""
    D, U = _ctx()
    sa, sb, ta, tb = s.lo, s.hi, t.lo, t.hi
    sas, sbs, tas, tbs = _sign(sa), _sign(sb), _sign(ta), _sign(tb)
    if sas == sbs == 0:
        if ta == _NINF or tb == _INF:
            return GIV(_NINF, _INF)
        return GIV(_ZERO, _ZERO)
    if tas == tbs == 0:
        if sa == _NINF or sb == _INF:
            return GIV(_NINF, _INF)
        return GIV(_ZERO, _ZERO)
    if sas >= 0:
        if tas >= 0:
            a, b = D.mul(sa, ta), U.mul(sb, tb)
            na, nb = _ZERO, _INF
        elif tbs <= 0:
            a, b = D.mul(sb, ta), U.mul(sa, tb)
            na, nb = _NINF, _ZERO
        else:
            a, b = D.mul(sb, ta), U.mul(sb, tb)
            na, nb = _NINF, _INF
    elif sbs <= 0:
        if tas >= 0:
            a, b = D.mul(sa, tb), U.mul(sb, ta)
            na, nb = _NINF, _ZERO
        elif tbs <= 0:
            a, b = D.mul(sb, tb), U.mul(sa, ta)
            na, nb = _ZERO, _INF
        else:
            a, b = D.mul(sa, tb), U.mul(sa, ta)
            na, nb = _NINF, _INF
    else:
        # both straddle 0 (so no endpoint is 0 and no product is NaN): the extreme products, rounded outward
        # (rounding is monotone, so this is libmpi's exact min/max rounded once)
        lo1, lo2 = D.mul(sa, tb), D.mul(sb, ta)
        hi1, hi2 = U.mul(sa, ta), U.mul(sb, tb)
        if _is_nan(lo1) or _is_nan(lo2) or _is_nan(hi1) or _is_nan(hi2):
            return GIV(_NINF, _INF)
        return GIV(lo1 if lo1 <= lo2 else lo2, hi1 if hi1 >= hi2 else hi2)
    if _is_nan(a):
        a = na
    if _is_nan(b):
        b = nb
    return GIV(a, b)


def _square(s):
    """libmpi.mpi_square."""
    D, U = _ctx()
    sa, sb = s.lo, s.hi
    if sa >= 0:
        return GIV(D.mul(sa, sa), U.mul(sb, sb))
    if sb <= 0:
        return GIV(D.mul(sb, sb), U.mul(sa, sa))
    m = _neg(sa)
    m = sb if m <= sb else m
    return GIV(_ZERO, U.mul(m, m))


def _div(s, t):
    """libmpi.mpi_div."""
    sa, sb, ta, tb = s.lo, s.hi, t.lo, t.hi
    sas, sbs, tas, tbs = _sign(sa), _sign(sb), _sign(ta), _sign(tb)
    if sas == sbs == 0:
        if (tas < 0 and tbs > 0) or (tas == 0 or tbs == 0):
            return GIV(_NINF, _INF)
        return GIV(_ZERO, _ZERO)
    if tas < 0 and tbs > 0:
        return GIV(_NINF, _INF)
    if tas < 0:        # libmpi negates both exactly (prec 0)
        return _div(GIV(_neg(sb), _neg(sa)), GIV(_neg(tb), _neg(ta)))
    D, U = _ctx()
    if tas == 0:
        if sas < 0 and sbs > 0:
            return GIV(_NINF, _INF)
        if tas == tbs:
            return GIV(_NINF, _INF)
        if sas >= 0:
            a, b = D.div(sa, tb), _INF
        if sbs <= 0:
            a, b = _NINF, U.div(sb, tb)
        return GIV(a, b)
    if sas >= 0:
        a, b = D.div(sa, tb), U.div(sb, ta)
        na, nb = _ZERO, _INF
    elif sbs <= 0:
        a, b = D.div(sa, ta), U.div(sb, tb)
        na, nb = _NINF, _ZERO
    else:
        a, b = D.div(sa, ta), U.div(sb, ta)
        na, nb = _NINF, _INF
    if _is_nan(a):
        a = na
    if _is_nan(b):
        b = nb
    return GIV(a, b)


def from_mpf(x):
    """An mpf as an mpfr, exactly."""
    return _from_mpf_exact(x._mpf_)


def giv(x) -> GIV:
    """An ``mpmath.iv`` interval (or anything with ``_mpi_``) as a :class:`GIV`, exactly."""
    if type(x) is GIV:
        return x
    a, b = x._mpi_
    return GIV(_from_mpf_exact(a), _from_mpf_exact(b))


def to_iv(x):
    """A :class:`GIV` as an ``mpmath.iv`` interval, exactly."""
    return iv.make_mpf(x._mpi_) if type(x) is GIV else x


_FUNCTION_MEMO: dict = {}


def _via_iv(f, name):
    """f evaluated by mpmath.iv on the same endpoints; the answers kept by endpoints and precision (a comparison
    asks for the tangent of the same half-angle box for most of its geometries)."""
    def g(*args):
        args = [giv(a) if hasattr(a, "_mpi_") else _coerce(a) for a in args]
        key = (name, _PREC[0]) + tuple((a.lo, a.hi) for a in args)
        hit = _FUNCTION_MEMO.get(key)
        if hit is None:
            if len(_FUNCTION_MEMO) > 4096:
                _FUNCTION_MEMO.clear()
            hit = _FUNCTION_MEMO[key] = giv(f(*[to_iv(a) for a in args]))
        return hit
    return g


class _GIVContext:
    """What :class:`.measures.Arith` uses of ``mpmath.iv``, on :class:`GIV` intervals."""

    interval = True
    atan2 = staticmethod(_via_iv(lambda y, x: iv.atan2(y, x), "atan2"))
    tan = staticmethod(_via_iv(lambda x: iv.tan(x), "tan"))
    cos = staticmethod(_via_iv(lambda x: iv.cos(x), "cos"))
    sin = staticmethod(_via_iv(lambda x: iv.sin(x), "sin"))

    @staticmethod
    def sqrt(x):
        x = _coerce(x)
        if x.lo < 0:            # mpmath.iv's own answer (or error) for an interval reaching below 0
            return giv(iv.sqrt(to_iv(x)))
        D, U = _ctx()
        return GIV(D.sqrt(x.lo), U.sqrt(x.hi))

    @property
    def pi(self):
        return giv(iv.pi)

    @property
    def inf(self):
        return GIV(_INF, _INF)

    @property
    def prec(self):
        return _PREC[0]

    @staticmethod
    def make_mpf(v):
        a, b = v
        return GIV(_from_mpf_exact(a), _from_mpf_exact(b))

    @staticmethod
    def mpf(x):
        return giv(iv.mpf(x))

    @staticmethod
    def hull(los, his):
        """[min of los, max of his] of mpfr endpoints (exact)."""
        return GIV(min(los), max(his))


GIV_CONTEXT = _GIVContext()


_NEAREST: dict = {}


def midpoint_float(lo, hi, prec: int) -> float:
    """float((lo + hi) / 2) as mpmath computes it on mpf at ``prec`` bits (the sum rounded to nearest, halved
    exactly, then rounded to the nearest double), for finite mpfr ``lo``, ``hi``."""
    c = _NEAREST.get(prec)
    if c is None:
        c = _NEAREST[prec] = gmpy2.context(precision=prec, round=gmpy2.RoundToNearest)
    return float(c.div_2exp(c.add(lo, hi), 1))


def giv_points(P, idx) -> list:
    """The prepared points ``P``'s rows ``idx`` as :class:`GIV` boxes (each the enclosure ``P.iv_points`` makes),
    kept with the prepared points."""
    out = []
    for i in idx:
        i = int(i)
        out.append(P._memoised(("giv-point", i, _PREC[0]), lambda i=i: [giv(x) for x in P.iv_points([i])[0]]))
    return out
