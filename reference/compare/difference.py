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
* torus: the 3D circle's :math:`Δs` less :math:`δr_{minor}`.

An axis feature's point is first moved along T's axis to the foot of a_R (and a
cone's radius with it), and a free direction's sign turned toward R's, so
that δa and δn are as small as the two geometries allow; the moved parameters
describe the same feature.  Every rounding is carried in the double-double
error bounds (:mod:`reference.compare.fast`), so the sum's bound is rigorous.

References
----------
DESIGN.md, "Comparison" (the objective excess); seed 002, §4 and §7–8
(orthogonal distances to cylinders, cones and circles).
"""
from __future__ import annotations

from mpmath import mp

from . import fast as F

__all__ = ["FEATURES", "distance_differences"]

FEATURES = ("sphere", "circle2d", "circle3d", "cylinder", "cone", "torus")
_MOVABLE = ("cylinder", "cone")      # the axis point is any point on the axis
_ORIENTED = ("cone",)                # the direction's sign is part of the feature


def _dot(u, v):
    s = u[0] * v[0]
    for a, b in zip(u[1:], v[1:]):
        s = s + a * b
    return s


def _unit(v):
    n = mp.sqrt(mp.fsum(x * x for x in v))
    return [x / n for x in v]


def _reference_side(feature, Rm, cols, rel):
    """u = x − a_R and R's own h, ρ (and e, s) over every point (double-double), kept per dataset and reference."""
    dd = F.DDArith(rel_err=rel)
    aR = [F.DD.from_mpf(x, rel) for x in Rm["pos"]]
    u = [x - a for x, a in zip(cols, aR)]
    side = {"u": u, "uu": _dot(u, u)}
    if Rm["dir"] is not None:
        nR = [F.DD.from_mpf(x, rel) for x in _unit(Rm["dir"])]
        side["h"] = _dot(u, nR)
        side["rho"] = dd.cross_norm(u, nR)
        if feature in ("circle3d", "torus"):
            side["e"] = side["rho"] - F.DD.from_mpf(Rm["r"], rel)
            side["s"] = (side["h"] * side["h"] + side["e"] * side["e"]).sqrt()
    return side


def _small(x, scale, rel):
    """An mpmath difference as a double-double, its rounding bounded by rel × the size of what was subtracted."""
    return F.DD.from_mpf(x, rel, abs_err=float(rel * scale))


def distance_differences(feature, criterion, Rm, Tm, P, memo_key, rel):
    """The per-stage d_T − d_R over every point (a list of :class:`~reference.compare.fast.DD`), or None.

    ``Rm``, ``Tm`` are the two geometries in mpmath (centred frame,
    :func:`reference.compare.measures.geometry`), ``P`` the prepared points,
    ``memo_key`` names the reference for the per-dataset memo, ``rel`` the
    relative rounding of the mpmath geometry.  None for a feature or
    criterion this module does not cover.
    """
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
        duu = _dot(da, da) - 2 * _dot(u, da)
        norm_T = (side["uu"] + duu).sqrt()
        return [duu / (norm_T + side["uu"].sqrt()) - _small(rT - Rm["r"], abs(rT) + abs(Rm["r"]), rel)]
    nR, nT = _unit(Rm["dir"]), _unit(Tm["dir"])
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
    dh = _dot(u, dn) - _dot(da, nTd)
    h, rho = side["h"], side["rho"]
    drho2 = _dot(da, da) - 2 * _dot(u, da) - dh * (2 * h + dh)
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
