"""Per-point distance differences d_T − d_R written in the parameters' differences, in double-double.

The objective excess needs :math:`E_T - E_R = \\sum_i (d_{T,i} - d_{R,i})(d_{T,i} + d_{R,i})`.
Computing :math:`d_T` and :math:`d_R` separately and subtracting loses the
digits they share: a float64 fitter that found the minimum gives a T equal to R
to 15 or 16 digits, so the difference of two double-double distances keeps
about 16 of its own digits, too few to settle the printed excess, and the
comparison fell back to an mpmath sum over every point (about a second at
10 000 points).

Here each difference is instead an algebraic identity in the *differences* of
the parameters, :math:`δa = a_T - a_R`, :math:`δn = \\hat n_T - \\hat n_R`,
:math:`δr = r_T - r_R` (made once per submission in mpmath, with bounds on
their rounding), so that no two nearly equal per-point quantities are ever
subtracted.  With :math:`u = x - a_R` and the reference's own
:math:`h_R = u\\cdot\\hat n_R`, :math:`ρ_R = \\lVert u\\times\\hat n_R\\rVert`:

.. math::
   Δh = u\\cdot δn - δa\\cdot\\hat n_T, \\qquad
   Δ(ρ^2) = -2\\,u\\cdot δa + δa\\cdot δa - Δh\\,(2h_R + Δh), \\qquad
   Δρ = \\frac{Δ(ρ^2)}{ρ_T + ρ_R},

and per feature (β a cone's half angle, :math:`e = ρ - r`,
:math:`s = \\sqrt{h^2 + e^2}`):

* sphere, 2D circle: :math:`Δd = Δ(\\lVert u\\rVert^2)/(\\lVert u_T\\rVert + \\lVert u\\rVert) - δr`;
* cylinder: :math:`Δd = Δρ - δr`;
* cone: :math:`Δd = Δρ\\cos β_T + ρ_R\\,δ\\!\\cos - Δh \\sin β_T - h_R\\,δ\\!\\sin - δr\\cos β_T - r_R\\,δ\\!\\cos`;
* 3D circle: :math:`Δd = (Δh(2h_R + Δh) + Δe(2e_R + Δe))/(s_T + s_R)` with :math:`Δe = Δρ - δr`;
  for the two-stage (``projected``) criterion the stages' differences are
  :math:`Δh` and :math:`Δe`;
* torus: the 3D circle's :math:`Δs` less :math:`δr_{minor}`;
* sphere from range data (``directional``): the scan-ray errors' differences,
  ray by ray on the branch both spheres take (:func:`_directional`).

An axis feature's point is first moved along T's axis to the foot of a_R (and a
cone's radius with it), and a free direction's sign turned toward R's, so
that δa and δn are as small as the two geometries allow; the moved parameters
describe the same feature.  Every rounding is carried in the double-double
error bounds (:mod:`reference.compare.fast`), so the sum's bound is rigorous.

References
----------
docs/conventions.md, "Objective excess"; seed 002, §4 and §7–8
(orthogonal distances to cylinders, cones and circles).
"""
from __future__ import annotations

import numpy as np
from mpmath import mp

from . import fast as F
from .measures import Arith

__all__ = ["FEATURES", "distance_differences"]

FEATURES = ("sphere", "circle2d", "circle3d", "cylinder", "cone", "torus")
_MOVABLE = ("cylinder", "cone")      # the axis point is any point on the axis
_ORIENTED = ("cone",)                # the direction's sign is part of the feature


# the measures' vector algebra: in mpmath for the geometry, and (dot products) over double-double columns
_V = Arith(mp)


def _reference_side(feature, Rm, cols, rel):
    """u = x − a_R and R's own h, ρ (and e, s) over every point (double-double), kept per dataset and reference."""
    dd = F.DDArith(rel_err=rel)
    aR = [F.DD.from_mpf(x, rel) for x in Rm["pos"]]
    u = [x - a for x, a in zip(cols, aR)]
    side = {"u": u, "uu": _V.dot(u, u)}
    if Rm["dir"] is not None:
        nR = [F.DD.from_mpf(x, rel) for x in _V.unit(Rm["dir"])]
        side["h"] = _V.dot(u, nR)
        side["rho"] = dd.cross_norm(u, nR)
        if feature in ("circle3d", "torus"):
            side["e"] = side["rho"] - F.DD.from_mpf(Rm["r"], rel)
            side["s"] = (side["h"] * side["h"] + side["e"] * side["e"]).sqrt()
    return side


def _small(x, scale, rel):
    """An mpmath difference as a double-double, its rounding bounded by rel × the size of what was subtracted."""
    return F.DD.from_mpf(x, rel, abs_err=float(rel * scale))


def distance_differences(feature, criterion, Rm, Tm, P, memo_key, rel, origin=None):
    """The per-stage d_T − d_R over every point (a list of :class:`~reference.compare.fast.DD`), or None.

    ``Rm``, ``Tm`` are the two geometries in mpmath (centred frame,
    :func:`reference.compare.measures.geometry`), ``P`` the prepared points,
    ``memo_key`` names the reference for the per-dataset memo, ``rel`` the
    relative rounding of the mpmath geometry, ``origin`` the scanner's
    position for the ``directional`` criterion.  None for a feature or
    criterion this module does not cover.
    """
    if criterion == "directional":
        return [_directional(Rm, Tm, P, memo_key, rel, origin)]
    if feature not in FEATURES or criterion not in ("orthogonal", "projected"):
        return None
    side = P._memoised(("difference-reference",) + memo_key,
                       lambda: _reference_side(feature, Rm, P.columns(), rel))
    u = side["u"]
    aR, aT = Rm["pos"], list(Tm["pos"])
    rT = Tm["r"]
    big = mp.fsum(abs(x) for x in aR) + mp.fsum(abs(x) for x in aT) + 1
    if Rm["dir"] is None:
        da = [_small(t - r, big, rel) for t, r in zip(aT, aR)]
        duu = _V.dot(da, da) - 2 * _V.dot(u, da)
        norm_T = (side["uu"] + duu).sqrt()
        return [duu / (norm_T + side["uu"].sqrt()) - _small(rT - Rm["r"], abs(rT) + abs(Rm["r"]), rel)]
    nR, nT = _V.unit(Rm["dir"]), _V.unit(Tm["dir"])
    if feature not in _ORIENTED and mp.fsum(a * b for a, b in zip(nR, nT)) < 0:
        nT = [-x for x in nT]
    r_scale = abs(rT) + abs(Rm["r"]) if rT is not None else None
    if feature in _MOVABLE:
        s = mp.fsum((r - t) * n for r, t, n in zip(aR, aT, nT))
        aT = [t + s * n for t, n in zip(aT, nT)]
        if feature == "cone":
            shift = s * mp.tan(Tm["half"])
            rT = rT + shift
            r_scale += 2 * abs(shift)
        big += 2 * abs(s)
    da = [_small(t - r, big, rel) for t, r in zip(aT, aR)]
    dn = [_small(t - r, 2, rel) for t, r in zip(nT, nR)]
    nTd = [F.DD.from_mpf(x, rel) for x in nT]
    dh = _V.dot(u, dn) - _V.dot(da, nTd)
    h, rho = side["h"], side["rho"]
    drho2 = _V.dot(da, da) - 2 * _V.dot(u, da) - dh * (2 * h + dh)
    rho_T = (rho * rho + drho2).sqrt()
    drho = drho2 / (rho_T + rho)
    dr = _small(rT - Rm["r"], r_scale, rel) if rT is not None else None
    if feature == "cylinder":
        return [drho - dr]
    if feature == "cone":
        cR, cT = mp.cos(Rm["half"]), mp.cos(Tm["half"])
        sR, sT = mp.sin(Rm["half"]), mp.sin(Tm["half"])
        dc, ds = _small(cT - cR, 2, rel), _small(sT - sR, 2, rel)
        cTd, sTd = F.DD.from_mpf(cT, rel), F.DD.from_mpf(sT, rel)
        rR = F.DD.from_mpf(Rm["r"], rel)
        return [drho * cTd + rho * dc - dh * sTd - h * ds - dr * cTd - rR * dc]
    de = drho - dr
    if criterion == "projected":
        return [dh, de]
    e, s_R = side["e"], side["s"]
    ds2 = dh * (2 * h + dh) + de * (2 * e + de)
    s_T = (s_R * s_R + ds2).sqrt()
    dd = ds2 / (s_T + s_R)
    if feature == "torus":
        return [dd - _small(Tm["rminor"] - Rm["rminor"], abs(Tm["rminor"]) + abs(Rm["rminor"]), rel)]
    return [dd]


def _directional(Rm, Tm, P, memo_key, rel, origin):
    """e_T − e_R along every scan ray (the formulas of :func:`reference.compare.fast.directional_errors`).

    With δU = c_T − c_R and δR = R_T − R_R: Δp = δU·A, ΔV = δU − Δp A,
    Δ(q²) = ΔV·(2V_R + ΔV), Δq = Δ(q²)/(q_T + q_R); on a ray that both spheres
    hit, with S = √(R² − q²), Δe = Δp − (δR(2R_R + δR) − Δ(q²))/(S_T + S_R); on
    one both miss, with f = p − d and g = q − R,
    Δe = (Δp(2f_R + Δp) + Δg(2g_R + Δg))/(e_T + e_R), Δg = Δq − δR.  A ray
    whose branch differs between the two, or is not certain for either, is
    evaluated in mpmath for both and subtracted there.
    """
    side = P._memoised(("difference-rays",) + memo_key, lambda: F.scan_rays(
        {"pos": [F.DD.from_mpf(x, rel) for x in Rm["pos"]], "r": F.DD.from_mpf(Rm["r"], rel)}, P.columns(),
        [F.DD.from_mpf(x, rel) for x in origin]))
    big = mp.fsum(abs(x) for x in Rm["pos"]) + mp.fsum(abs(x) for x in Tm["pos"]) + 1
    dU = [_small(t - r, big, rel) for t, r in zip(Tm["pos"], Rm["pos"])]
    dR = _small(Tm["r"] - Rm["r"], abs(Tm["r"]) + abs(Rm["r"]), rel)
    RR = F.DD.from_mpf(Rm["r"], rel)
    A, V, q = side["A"], side["V"], side["q"]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        dp = _V.dot(dU, A)
        dV = [a - dp * b for a, b in zip(dU, A)]
        dq2 = _V.dot(dV, [2 * v + x for v, x in zip(V, dV)])
        q_T = (q * q + dq2).sqrt()
        dq = dq2 / (q_T + q)
        gap_T = side["gap"] + dR - dq
        hit = side["hit"] & F.certainly_positive(gap_T)
        miss = side["miss"] & F.certainly_positive(-gap_T)
        n = hit.size
        out = F.DD(np.zeros(n), np.zeros(n), np.zeros(n))
        # each branch on its own rays only (a one-sided scan has few misses, often none)
        idx = np.flatnonzero(hit)
        if idx.size:
            S = F.take(side["S"], idx)
            dS2 = dR * (2 * RR + dR) - F.take(dq2, idx)
            S_T = (S * S + dS2).sqrt()
            F.put(out, idx, F.take(dp, idx) - dS2 / (S_T + S))
        idx = np.flatnonzero(miss)
        if idx.size:
            dp_m, dg = F.take(dp, idx), F.take(dq, idx) - dR
            f, g, e_R = (F.take(side[k], idx) for k in ("f", "g", "e_miss"))
            de2 = dp_m * (2 * f + dp_m) + dg * (2 * g + dg)
            e_T = (e_R * e_R + de2).sqrt()
            F.put(out, idx, de2 / (e_T + e_R))
    mixed = np.flatnonzero(~(hit | miss))
    if mixed.size:
        out = F.patched_rays(out, mixed, P.mp_points(mixed.tolist()), origin, Tm, minus=Rm)
    return out
