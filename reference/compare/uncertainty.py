"""Uncertainty of a measure and the ISO 14253-1 decision rule.

Two sources of doubt attach to every measure m(R, T):

* the reference: its exact minimiser lies in the box of its published values
  ± their certified bounds;
* the submission's quantization: a value written with its last digit in the
  place 10^e stands for any number within ±½·10^e (a binary float is read at the
  digits of its shortest repr).

**Guaranteed bound.**  The measure formula (:mod:`reference.compare.measures`)
is evaluated in interval arithmetic (``mpmath.iv``, outward rounding) over the
product of both boxes and over the exact data points.  By the inclusion
property of interval arithmetic the result encloses m(R*, T*) for every R* and
T* in the boxes, in particular for the exact reference and the submitter's
unrounded result; the bound is the larger distance from the reported value to
the ends of that enclosure, rounded up.  The separation's maximum over the
data is enclosed by the interval maximum of enclosures: if every d_i lies in
[l_i, u_i], then max d_i lies in [max l_i, max u_i]; the axial extent's ends
are enclosed the same way, and the maximum of the (convex) distance over the
extent is attained at one of them.

**Standard uncertainty.**  Each source alone gives a worst-case half-width,
b_ref (reference box, submission as written) and b_q (submission box,
reference as published).  Taken as rectangular distributions (GUM 4.3.7),
u = √(b_ref² + b_q²)/√3, and U = k·u with k = 2.  U can be smaller than the
guaranteed bound; when that changes a verdict, a warning says so.

**Decision** (ISO 14253-1 with U = k·u): conformance if |m| + U ≤ MPE,
non-conformance if |m| − U > MPE, undecided otherwise.

References
----------
docs/conventions.md, "Uncertainty and the verdict"; ISO 14253-1:2017, 5.2–5.3 (decision rules);
JCGM 100:2008 (GUM) 4.3.7 and 5.1.2.
"""
from __future__ import annotations

from decimal import Decimal

import mpmath
from mpmath import iv, libmp, mp


__all__ = ["CONFORMANCE", "NON_CONFORMANCE", "UNDECIDED", "enclosure_bound", "standard_uncertainty",
           "decide", "overall"]

CONFORMANCE = "conformance"
NON_CONFORMANCE = "non-conformance"
UNDECIDED = "undecided"


def enclosure_bound(value, enclosure):
    """max(hi − value, value − lo), rounded up; +inf for an unbounded enclosure."""
    # on the raw endpoints (exact, whatever the two contexts' precisions): the same as mpmath.fsub(..., rounding="u")
    lo, hi = (enclosure if hasattr(enclosure, "_mpi_") else iv.mpf(enclosure))._mpi_
    if lo in _NOT_FINITE or hi in _NOT_FINITE:
        return mp.inf
    v = (value if hasattr(value, "_mpf_") else mp.mpf(value))._mpf_
    prec = mp.prec + 10
    up = libmp.mpf_sub(hi, v, prec, libmp.round_up)
    down = libmp.mpf_sub(v, lo, prec, libmp.round_up)
    best = up if libmp.mpf_cmp(up, down) >= 0 else down
    return mp.make_mpf(best) if libmp.mpf_cmp(best, libmp.fzero) > 0 else mp.zero


_NOT_FINITE = (libmp.finf, libmp.fninf, libmp.fnan)


def standard_uncertainty(b_ref, b_q):
    """u = √(b_ref² + b_q²)/√3: both half-widths as rectangular distributions."""
    if not (mpmath.isfinite(b_ref) and mpmath.isfinite(b_q)):
        return mp.inf
    return mp.sqrt(b_ref**2 + b_q**2) / mp.sqrt(3)


def decide(value, U, mpe):
    """ISO 14253-1 verdict for |value| against ``mpe`` with expanded uncertainty U (None without MPE)."""
    if mpe is None:
        return None
    mpe = mp.mpf(str(mpe)) if isinstance(mpe, Decimal) else mp.mpf(mpe)
    a = abs(value)
    if a + U <= mpe:
        return CONFORMANCE
    if a - U > mpe:
        return NON_CONFORMANCE
    return UNDECIDED


def overall(verdicts):
    """non-conformance if any, else undecided if any, else conformance if any, else None."""
    vs = [v for v in verdicts if v is not None]
    if not vs:
        return None
    for v in (NON_CONFORMANCE, UNDECIDED):
        if v in vs:
            return v
    return CONFORMANCE

