"""Tight enclosures of a submitted direction's unit vector over its quantization box (a mean-value form).

Every measure uses a direction only through its unit vector û = n/‖n‖.  Interval
arithmetic on the box of n's components treats them as independent, and
normalising afterwards loses the correlation between a component and the norm:
with n = (1e-9, 1 ± 0.05, 5e-9) — a normal's largest component written with
few digits — the naive enclosure of n (or of n/‖n‖) is 0.05 wide along the
normal, and a plane's separation over points 100 mm away grows by 100 × 0.05,
although scaling n does not move the plane at all.

The mean-value theorem, applied per component on the segment from the written
value n₀ to any n in the box N (which lies in N, N being convex), gives

.. math::
   û_i(n) \\in û_i(n_0) + \\sum_j J_{ij}(N)\\,[-h_j, h_j], \\qquad
   J_{ii} = \\frac{\\sum_{k \\ne i} n_k^2}{\\lVert n\\rVert^3}, \\quad
   J_{ij} = -\\frac{n_i n_j}{\\lVert n\\rVert^3},

the Jacobian of n ↦ n/‖n‖ enclosed over N in ``mpmath.iv``.  Written this way
(the diagonal as a sum of the *other* squares, not 1 − û_i²) J is tight even on
a box long along n: J_ii is then tiny and so is û_i's width, which is the true
spread to first order.  The result encloses û(n) for every n in N (rigorous:
outward rounding throughout), so every bound computed from it stays a bound;
it is intersected with the naive quotient n_i/‖n‖ over N, which is also an
enclosure and the tighter one for a box alike in every component.
When N contains 0 the direction is undetermined and the naive box is returned.

References
----------
R. E. Moore, R. B. Kearfott, M. J. Cloud, *Introduction to Interval Analysis*
(SIAM, 2009), §6.4 (the mean value form).
"""
from __future__ import annotations

from mpmath import iv

from ..numerics.arith import iv_hi, iv_lo
from .interval import GIV, GIV_CONTEXT, from_mpf

__all__ = ["unit_box", "axial_offset", "intersect"]


def _interval(lo, hi, like):
    """The interval [lo, hi] of two mpf (exact endpoints, as ``iv.mpf([lo, hi])`` takes them), a
    :class:`.interval.GIV` when ``like`` is one."""
    if isinstance(like, GIV):
        assert lo <= hi, "endpoints must be properly ordered"
        return GIV(from_mpf(lo), from_mpf(hi))
    return iv.mpf([lo, hi])


def _sqrt(x):
    return GIV_CONTEXT.sqrt(x) if isinstance(x, GIV) else iv.sqrt(x)


def intersect(a, b):
    """The intersection of two enclosures of the same quantity (both hold, so it does)."""
    return _interval(max(iv_lo(a), iv_lo(b)), min(iv_hi(a), iv_hi(b)), a)


def _half(box, mid):
    d = box - mid
    return max(abs(iv_lo(d)), abs(iv_hi(d)))


def axial_offset(w_box: list, w0: list, n_box: list, n0: list):
    """An enclosure of n̂·w = (n·w)/‖n‖ over the boxes of w and n, by the mean-value form about (w₀, n₀).

    ∂/∂w_i = n̂_i and ∂/∂n_i = (w_i Σ_{k≠i} n_k² − n_i Σ_{k≠i} n_k w_k)/‖n‖³,
    enclosed over the boxes (the second written so that it stays tight along
    n, as in :func:`unit_box`).  Unlike a box of n̂, it keeps the correlation
    of n̂'s components through their common scale: a cone's radius at the
    data's centroid, r + (g − a)·n̂ tan(α/2), needs it when n is written with
    one long axis.
    """
    dim = len(n_box)
    sq = [x**2 for x in n_box]
    norm2 = sq[0]
    for x in sq[1:]:
        norm2 = norm2 + x
    if not iv_lo(norm2) > 0:
        return None
    norm = _sqrt(norm2)
    cube = norm2 * norm
    c2 = n0[0] ** 2
    for x in n0[1:]:
        c2 = c2 + x**2
    acc = n0[0] * w0[0]
    for a, b in zip(n0[1:], w0[1:]):
        acc = acc + a * b
    acc = acc / _sqrt(c2)
    for i in range(dim):
        hw, hn = _half(w_box[i], w0[i]), _half(n_box[i], n0[i])
        if hw > 0:
            acc = acc + (n_box[i] / norm) * _interval(-hw, hw, norm)
        if hn > 0:
            others = [k for k in range(dim) if k != i]
            s_sq = sq[others[0]]
            s_nw = n_box[others[0]] * w_box[others[0]]
            for k in others[1:]:
                s_sq = s_sq + sq[k]
                s_nw = s_nw + n_box[k] * w_box[k]
            acc = acc + ((w_box[i] * s_sq - n_box[i] * s_nw) / cube) * _interval(-hn, hn, cube)
    return acc


def unit_box(n0: list, box: list) -> list:
    """An enclosure of n/‖n‖ over ``box`` (intervals), about the thin enclosures ``n0`` of the written n."""
    sq = [x**2 for x in box]
    norm2 = sq[0]
    for s in sq[1:]:
        norm2 = norm2 + s
    if not iv_lo(norm2) > 0:
        return list(box)
    cube = norm2 * _sqrt(norm2)          # ‖n‖³ over the box
    c2 = n0[0] ** 2
    for x in n0[1:]:
        c2 = c2 + x**2
    c_norm = _sqrt(c2)
    out = []
    dim = len(box)
    hs = [_half(box[j], n0[j]) for j in range(dim)]
    for i in range(dim):
        acc = n0[i] / c_norm
        for j in range(dim):
            h = hs[j]
            if h == 0:
                continue
            if i == j:
                others = [sq[k] for k in range(dim) if k != i]
                num = others[0]
                for s in others[1:]:
                    num = num + s
            else:
                num = -(box[i] * box[j])
            acc = acc + (num / cube) * _interval(-h, h, cube)
        # the naive quotient is an enclosure too, and the tighter one where the components are alike (the mean-value
        # form sums |J_ij| h_j over every j): both hold, so their intersection does
        naive = box[i] / _sqrt(norm2)
        out.append(_interval(max(iv_lo(acc), iv_lo(naive)), min(iv_hi(acc), iv_hi(naive)), naive))
    return out
