"""The objective of a plane or a line from the data's exact second moments, without touching the points again.

For a plane through a with normal n and for a line through a with direction
n (any nonzero length, any point on the feature), the orthogonal objective is
a rational function of the parameters whose only dependence on the data is
through the moments of the points :math:`x_i` (centred, exact decimals):

.. math::
   N,\\qquad s = \\sum_i x_i,\\qquad M = \\sum_i x_i x_i^T .

With :math:`q(a, n) = \\sum_i ((x_i - a)\\cdot n)^2 = n^TMn - 2(s\\cdot n)(a\\cdot n) + N(a\\cdot n)^2`
and :math:`t(a) = \\sum_i \\lVert x_i - a\\rVert^2 = \\operatorname{tr}M - 2\\,s\\cdot a + N\\,a\\cdot a`,

.. math::
   E_\\text{plane} = \\frac{q(a, n)}{n\\cdot n}, \\qquad
   E_\\text{line} = t(a) - \\frac{q(a, n)}{n\\cdot n}

(the squared distance to a line is the squared length less the squared
projection on its direction; in 2D this is the squared distance of
:math:`x_i - a` from the line's normal direction, the same formula).  The
moments are integers over a power of ten, summed exactly once per dataset;
for a submission T and the reference R, :math:`E_T - E_R` is then computed
exactly in rational arithmetic (python-flint's ``fmpq``) from the decimals as
written, and rounded once to a ball for the report.  There is no remainder
term and no cancellation error: the difference is exact however close T is to
R.

References
----------
docs/conventions.md, "Objective excess"; seed 002, §4 and §7
(orthogonal distances to lines and planes).
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

import flint

from ..numerics.arith import arb_mid_rad, arb_precision

__all__ = ["FEATURES", "SecondMoments", "second_moments", "objective_difference"]

FEATURES = {"plane": ("point", "normal"), "line2d": ("point", "direction"), "line3d": ("point", "direction")}

_ARB_PREC = 240


@dataclass(frozen=True)
class SecondMoments:
    """N, s = Σx_i and M = Σx_i x_iᵀ of the centred points, exactly (``fmpq``; M row by row)."""

    n: int
    s: tuple
    M: tuple


def second_moments(rows) -> SecondMoments:
    """The exact moments of rows of exact decimals (summed as integers over a common power of ten)."""
    dim = len(rows[0])
    places = max(max(0, -x.as_tuple().exponent) for row in rows for x in row)
    scale = 10**places
    ints = [[_scaled(x, scale) for x in row] for row in rows]
    s = [sum(r[j] for r in ints) for j in range(dim)]
    M = [sum(r[i] * r[j] for r in ints) for i in range(dim) for j in range(dim)]
    return SecondMoments(len(rows), tuple(flint.fmpq(v, scale) for v in s),
                         tuple(flint.fmpq(v, scale * scale) for v in M))


def _scaled(x: Decimal, scale: int) -> int:
    p, q = x.as_integer_ratio()      # q divides 10**places: the product is exact
    return p * (scale // q)


def _objective(mom: SecondMoments, feature: str, a, n):
    dim = len(a)
    an = sum((x * y for x, y in zip(a, n)), flint.fmpq(0))
    sn = sum((x * y for x, y in zip(mom.s, n)), flint.fmpq(0))
    nMn = sum((n[i] * mom.M[i * dim + j] * n[j] for i in range(dim) for j in range(dim)), flint.fmpq(0))
    q = nMn - 2 * sn * an + mom.n * an * an
    proj = q / sum((x * x for x in n), flint.fmpq(0))
    if feature == "plane":
        return proj
    sa = sum((x * y for x, y in zip(mom.s, a)), flint.fmpq(0))
    trace = sum((mom.M[i * dim + i] for i in range(dim)), flint.fmpq(0))
    return trace - 2 * sa + mom.n * sum((x * x for x in a), flint.fmpq(0)) - proj


def _exact(x: Decimal) -> flint.fmpq:
    return flint.fmpq(*x.as_integer_ratio())


def objective_difference(mom: SecondMoments, feature: str, R: dict, T: dict, c0):
    """E_T − E_R as ``(value, error bound)`` mpmath numbers, or None when a direction is zero.

    ``R`` and ``T`` are the parsed parameters' exact decimals (``Parsed.values``:
    a point and a direction or normal, in the data's frame), ``c0`` the exact
    centring origin of the points the moments were taken of.
    """
    key_a, key_n = FEATURES[feature]
    out = []
    for P in (T, R):
        n = [_exact(x) for x in P[key_n]]
        if all(x == 0 for x in n):
            return None
        a = [_exact(x) - _exact(c) for x, c in zip(P[key_a], c0)]
        out.append(_objective(mom, feature, a, n))
    with arb_precision(_ARB_PREC):
        return arb_mid_rad(flint.arb(out[0] - out[1]))
