"""The objective excess of a sphere or 2D circle from per-dataset moments, without touching the points again.

For the orthogonal distances :math:`d_i = \\lVert x_i - a\\rVert - r`, the
objective :math:`E = \\sum_i d_i^2` along the segment from the reference
R = (a_R, r_R) to a submission T = (a_R + α, r_R + β) is
:math:`f(t) = E(a_R + tα, r_R + tβ)`, and by Taylor's theorem with the
Lagrange remainder, for some τ in (0, 1),

.. math::
   E_T - E_R = f'(0) + \\tfrac12 f''(0) + \\tfrac16 f'''(τ).

With :math:`u_i = x_i - a_R`, :math:`ρ_i = \\lVert u_i\\rVert`,
:math:`\\hat u_i = u_i/ρ_i` and :math:`d_i = ρ_i - r_R` at R, and
:math:`ρ_i(t) = \\lVert u_i - tα\\rVert`,

.. math::
   ρ' = -\\frac{α\\cdot w}{ρ},\\quad
   ρ'' = \\frac{\\lVert α\\rVert^2 - ρ'^2}{ρ},\\quad
   ρ''' = -\\frac{3ρ'ρ''}{ρ}\\qquad (w = u_i - tα),

so that :math:`d_i' = ρ_i' - β`, :math:`d_i'' = ρ_i''`, :math:`d_i''' = ρ_i'''` and

.. math::
   f'(0) = -2\\,G_1\\cdot α - 2β G_0, \\qquad
   \\tfrac12 f''(0) = α^T(A - D)α + c\\lVert α\\rVert^2 + 2β\\, b\\cdot α + nβ^2,

with the moments of the dataset at R

.. math::
   G_0 = \\sum d_i,\\; G_1 = \\sum d_i\\hat u_i,\\; b = \\sum \\hat u_i,\\;
   A = \\sum \\hat u_i\\hat u_i^T,\\; c = \\sum \\frac{d_i}{ρ_i},\\;
   D = \\sum \\frac{d_i}{ρ_i}\\hat u_i\\hat u_i^T .

These are summed once per dataset and reference in double-double with
running error bounds (:mod:`reference.compare.fast`); G_0 and G_1 are the
(nearly vanishing) gradient at the reference, which is why they need the
double-double accuracy.  For the remainder, on the whole segment
:math:`ρ_i(t) \\ge ρ^- = \\min_i ρ_i - \\lVert α\\rVert > 0`,
:math:`|ρ'| \\le \\lVert α\\rVert`, :math:`0 \\le ρ'' \\le \\lVert α\\rVert^2/ρ^-`,
:math:`|ρ'''| \\le 3\\lVert α\\rVert^3/ρ^{-2}` and
:math:`|d_i(t)| \\le |d_i(0)| + \\lVert α\\rVert + |β|`; from
:math:`f''' = 2\\sum (3 d_i' d_i'' + d_i d_i''')`,

.. math::
   \\tfrac16 |f'''| \\le (\\lVert α\\rVert + |β|)\\lVert α\\rVert^2 \\frac{n}{ρ^-}
      + \\lVert α\\rVert^3 \\frac{S + n(\\lVert α\\rVert + |β|)}{ρ^{-2}},
   \\qquad S \\ge \\sum_i |d_i(0)| .

Everything per submission is a few dozen operations in Arb ball arithmetic
(python-flint): α and β enclosed from the exact decimals, the moments as
balls of their double-double values and error bounds, the remainder added to
the radius.  The result is an enclosure of E_T − E_R for the data as
published, whatever the distance between T and R (when it is large the
remainder makes it wide, and the caller falls back to summing over the points).

The gradient moments G_0 and G_1 nearly vanish at the reference, so for a
submission equal to it to 30 digits or more their double-double error bounds
outweigh the second-order term; :func:`precise_gradient` then sums them once
per dataset in Arb at 240 bits from the exact points (every other moment
only multiplies second-order terms and keeps its double-double value).

References
----------
Taylor's theorem with the Lagrange form of the remainder (e.g. Apostol,
*Calculus* I, §7.7); Higham, *Accuracy and Stability of Numerical
Algorithms*, §3.1 (γ_n); reference/compare/fast.py (the double-double sums).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from decimal import Decimal

import flint
import numpy as np
from ..numerics.arith import arb_mid_rad, arb_precision
from . import fast as F

__all__ = ["SphereMoments", "sphere_moments", "precise_gradient", "sphere_excess", "FEATURES"]

#: the features whose distance is ‖x − a‖ − r (their objective excess can come from the moments)
FEATURES = ("sphere", "circle2d")

_ARB_PREC = 240


@dataclass(frozen=True)
class SphereMoments:
    """The moments at R, each an Arb ball around its double-double value with its error bound as radius."""

    k: int
    n: int
    G0: object
    G1: tuple           # k of them
    b: tuple            # k
    AD: tuple           # A − D, k×k, row by row
    c: object
    rho_min: float      # a lower bound of min ρ_i
    S: float            # an upper bound of Σ|d_i|


def _scalar(x: F.DD):
    return _ball((float(x.hi), float(x.lo), float(x.err)))


def sphere_moments(cols, center, radius, rel_err: float) -> SphereMoments:
    """The moments of :mod:`this module <reference.compare.taylor>` at the reference (center, radius).

    ``cols`` are the centred points as double-double columns
    (``PreparedPoints.columns()``), ``center`` and ``radius`` mpmath numbers
    of the reference's decimals (taken as exact up to ``rel_err`` relative).
    """
    with arb_precision(_ARB_PREC):
        return _sphere_moments(cols, center, radius, rel_err)


def _sphere_moments(cols, center, radius, rel_err):
    k = len(cols)
    a = [F.DD.from_mpf(x, rel_err) for x in center]
    r = F.DD.from_mpf(radius, rel_err)
    u = [x - ax for x, ax in zip(cols, a)]
    rho2 = u[0] * u[0]
    for x in u[1:]:
        rho2 = rho2 + x * x
    rho = rho2.sqrt()
    d = rho - r
    uh = [x / rho for x in u]
    w = d / rho
    G1 = tuple(_scalar((d * x).sum()) for x in uh)
    b = tuple(_scalar(x.sum()) for x in uh)
    AD = []
    for i in range(k):
        for j in range(k):
            p = uh[i] * uh[j]
            AD.append(_scalar(p.sum()) - _scalar((w * p).sum()))
    n = int(np.size(rho.hi))
    rho_lo = np.min(rho.hi - np.abs(rho.lo) - rho.err)
    rho_min = float(rho_lo) * (1 - 2.0**-50) - 2.0**-1000
    s = np.sum(np.abs(d.hi) + np.abs(d.lo) + d.err)
    S = float(s) * (1 + F.gamma(n)) + 2.0**-1000
    return SphereMoments(k, n, _scalar(d.sum()), G1, b, tuple(AD), _scalar(w.sum()), rho_min, S)


def precise_gradient(M: SphereMoments, points, center, radius) -> SphereMoments:
    """``M`` with G_0 = Σd_i and G_1 = Σd_i û_i summed in Arb at 240 bits (rigorous balls) from the exact points.

    ``points`` are rows of exact decimals in the centred frame (Cartesian), or
    of Arb balls (points converted from range readings); ``center`` and
    ``radius`` the reference's exact decimals in that frame.
    """
    with arb_precision(_ARB_PREC):
        a = [_exact(x) for x in center]
        r = _exact(radius)
        G0 = flint.arb(0)
        G1 = [flint.arb(0)] * M.k
        for row in points:
            u = [(x if isinstance(x, flint.arb) else _exact(x)) - c for x, c in zip(row, a)]
            rho = sum((x * x for x in u), flint.arb(0)).sqrt()
            d = rho - r
            G0 += d
            w = d / rho
            G1 = [g + w * x for g, x in zip(G1, u)]
        return replace(M, G0=G0, G1=tuple(G1))


def _ball(m: tuple):
    hi, lo, err = m
    return flint.arb(hi) + flint.arb(lo) + flint.arb(0, err * (1 + 2.0**-40))


def _exact(x: Decimal):
    return flint.arb(flint.fmpq(*x.as_integer_ratio()))


def sphere_excess(M: SphereMoments, alpha, beta):
    """E_T − E_R enclosed as ``(value, error bound)`` mpmath numbers, or None when the remainder is unbounded.

    ``alpha`` (k exact decimals) is a_T − a_R, ``beta`` (an exact decimal)
    r_T − r_R.
    """
    with arb_precision(_ARB_PREC):
        al = [_exact(x) for x in alpha]
        be = _exact(beta)
        k = M.k
        first = -2 * sum((g * x for g, x in zip(M.G1, al)), flint.arb(0)) - 2 * be * M.G0
        na2 = sum((x * x for x in al), flint.arb(0))
        quad = flint.arb(0)
        for i in range(k):
            for j in range(k):
                quad += al[i] * M.AD[i * k + j] * al[j]
        second = quad + M.c * na2 + 2 * be * sum((y * x for y, x in zip(M.b, al)), flint.arb(0)) + M.n * be * be
        # the remainder, from upper bounds of ‖α‖ and |β| and a lower bound of ρ⁻
        na = na2.sqrt().abs_upper()
        nb = be.abs_upper()
        rho = flint.arb(M.rho_min) - na
        if not rho > 0:
            return None
        rho = rho.lower()
        rem = (na + nb) * na * na * M.n / rho + na**3 * (flint.arb(M.S) + M.n * (na + nb)) / (rho * rho)
        total = first + second + flint.arb(0, rem.abs_upper())
        if not total.is_finite():
            return None
        return arb_mid_rad(total)     # exact conversions (no rounding to mpmath's precision)
