"""Scoring a submission against a contact-based reference (issue 14).

For ``minimum_zone``, ``minimum_circumscribed`` and ``maximum_inscribed`` the
geometric measures (separation, tilt, size) are those of least squares,
computed by :func:`reference.compare.core.compare` against the contact-based
reference's feature.  This module adds what the criterion changes:

* ``zone_difference`` (minimum zone only): the submitted zone − the reference
  zone.  A submission that omits ``zone`` is scored by the zone of its own
  feature over the data, max sᵢ − min sᵢ of the signed distances sᵢ to it
  (for a line in space, twice the largest distance), enclosed in interval
  arithmetic over every point and the submission's quantization box;
* the objective is the criterion's own at the submitted feature — the zone;
  for circumscribed features the radius needed about the submitted centre or
  axis to contain every point (r + max sᵢ); for inscribed ones the radius
  free of points (r + min sᵢ) — and the objective excess is how much worse
  than the reference's it is (relative; ≥ 0 when the reference is optimal).

References
----------
docs/conventions.md, "Contact-based criteria"; ISO 1101 (form tolerances as
minimum zones), ISO 14405-1 (sizes by the inscribed and circumscribed
features).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from mpmath import iv, mp

from ..errors import InputError
from . import measures as M
from .assess import DIFFERENT_ANSWER, NUMERICAL_ERROR
from .core import Measure, _mpe, _up
from .explain import why_undecided
from .points import PreparedPoints, prepare
from .submission import parse_reference, parse_submission, read_value
from .uncertainty import UNDECIDED, decide, enclosure_bound, overall, standard_uncertainty

__all__ = ["compare_contact", "ZONE_MEASURE"]

ZONE_MEASURE = "zone_difference"
# below this relative objective excess a submission is taken for the same optimum, numerically perturbed
_SAME_OPTIMUM = mp.mpf(10) ** -9
# ... and below this fraction of the data's largest coordinate, whatever the relative excess: 2^-44 is 512 units
# of float64 rounding of the coordinates, the least a float64 solver can be expected to leave in a contact-decided
# objective (a 3e-5 mm roundness zone at 500 mm from the origin is only resolved to about 1e-13 mm, i.e. 3e-9 of it)
_FLOAT64_FLOOR = mp.mpf(2) ** -44


def _split(doc):
    """(the document without ``zone`` among its parameters, the zone's raw value or None)."""
    if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), dict):
        return doc, None, None
    params = dict(doc["parameters"])
    z = params.pop("zone", None)
    out = {**doc, "parameters": params}
    zb = None
    if isinstance(doc.get("bounds"), dict):
        bounds = dict(doc["bounds"])
        zb = bounds.pop("zone", None)
        out["bounds"] = bounds
    return out, z, zb


def _signed(feature, G, pts, B):
    """The signed distances whose spread is the zone (line3d: the distances, a zone about the line)."""
    if feature == "line2d":
        a, n = G["pos"], B.unit(G["dir"])
        return [(p[0] - a[0]) * n[1] - (p[1] - a[1]) * n[0] for p in pts]
    return M.distances(feature, G, pts, B)


def _zone(feature, s, B):
    if feature == "line3d":
        return 2 * _max(s, B)
    return _max(s, B) - _min(s, B)


def _max(xs, B):
    """The largest value; over intervals the interval of the largest (ends: the largest ends)."""
    if B.interval:
        return iv.mpf([max(iv.mpf(x).a for x in xs), max(iv.mpf(x).b for x in xs)])
    return max(xs)


def _min(xs, B):
    if B.interval:
        return iv.mpf([min(iv.mpf(x).a for x in xs), min(iv.mpf(x).b for x in xs)])
    return min(xs)


def _read_zone(raw, numbers):
    """(value, half-width) of a submitted zone, read like every submitted number."""
    from ..numerics.numbers import to_decimal

    d = to_decimal(raw, "the result's zone")
    if d < 0:
        raise InputError(f"the result's zone must not be negative, got {raw}")
    value, half, _ = read_value(raw, d, numbers)
    return mp.mpf(str(value)), mp.mpf(str(half))


def compare_contact(compare, feature, reference, submission, points, *, criterion, units="mm",
                    coordinates="cartesian", mpe_length=None, mpe_angle=None, coverage_factor=2,
                    exhaustive=False):
    """:func:`reference.compare.core.compare` for a contact-based criterion (``compare`` is that function)."""
    if coordinates != "cartesian":
        raise InputError(f"the {criterion} criterion is compared on cartesian points, not {coordinates} rows")
    ref, z_ref, z_ref_bound = _split(reference)
    sub, z_sub, _ = _split(submission)
    if criterion == "minimum_zone" and z_ref is None:
        raise InputError("a minimum-zone reference must give its 'zone'")
    if criterion != "minimum_zone" and z_sub is not None:
        raise InputError(f"the {criterion} criterion has no zone; leave 'zone' out of the result")
    P = points if isinstance(points, PreparedPoints) else prepare(feature, points, coordinates=coordinates)
    # the least-squares measures only: the objective, its excess, the kind and the noise are this module's own
    base = compare(feature, ref, sub, P, criterion="orthogonal", units=units, coordinates=coordinates,
                   mpe_length=mpe_length, mpe_angle=mpe_angle, coverage_factor=coverage_factor,
                   exhaustive=exhaustive, measures_only=True)
    saved = (mp.prec, iv.prec)
    try:
        mp.dps = 50
        iv.prec = mp.prec
        return _finish(base, feature, criterion, ref, sub, z_ref, z_ref_bound, z_sub, P, mpe_length,
                       coverage_factor)
    finally:
        mp.prec, iv.prec = saved


def _finish(base, feature, criterion, ref, sub, z_ref, z_ref_bound, z_sub, P, mpe_length, k):
    B, I = M.Arith(mp), M.Arith(iv)
    c0 = P.c0
    R = parse_reference(feature, ref)
    T = parse_submission(feature, sub)
    Tm, Tbox = M.geometry(T, B, c0, False), M.geometry(T, I, c0, True)
    pts = P.mp_points()
    ipts = P.iv_points(range(P.n))
    s_T = _signed(feature, Tm, pts, B)
    measures = dict(base.measures)
    warnings = [w for w in base.warnings if "sum of squared distances" not in w]
    if criterion == "minimum_zone":
        zR = mp.mpf(str(z_ref))
        bR = mp.mpf(str(z_ref_bound)) if z_ref_bound is not None else mp.zero
        if z_sub is not None:
            zT, hq = _read_zone(z_sub, sub.get("numbers"))
            zT_box = iv.mpf([zT - hq, zT + hq])
        else:
            zT = _zone(feature, s_T, B)
            zT_box = _zone(feature, _signed(feature, Tbox, ipts, I), I)
            hq = enclosure_bound(zT, zT_box)
        value = zT - zR
        joint = zT_box - iv.mpf([zR - bR, zR + bR])
        G = enclosure_bound(value, joint)
        b_q = hq
        u = standard_uncertainty(bR, b_q)
        U = k * u
        mpe = _mpe(mpe_length, "the length MPE")
        verdict, by_bound = decide(value, U, mpe), decide(value, G, mpe)
        source = "reference bound" if bR >= b_q else ("quantization of parameters.zone" if z_sub is not None
                                                       else "quantization of the result's feature")
        why = why_undecided("zone difference", value, U, mpe, source, T.read_as, _up) if verdict == UNDECIDED \
            else None
        measures[ZONE_MEASURE] = Measure(
            ZONE_MEASURE, M.LENGTH, value, G, bR, b_q, u, U, mpe, verdict, by_bound, source, why)
        obj_T, obj_R = zT, zR
        excess = (obj_T - obj_R) / obj_R if obj_R > 0 else mp.nan
        if z_sub is None:
            warnings.append("the result gives no zone: the zone of its feature over the data is scored")
    else:
        r_T = Tm["r"]
        obj_T = r_T + (max(s_T) if criterion == "minimum_circumscribed" else min(s_T))
        obj_R = mp.mpf(str(ref["parameters"]["radius"]))
        sign = 1 if criterion == "minimum_circumscribed" else -1
        excess = sign * (obj_T - obj_R) / obj_R
    name = {"minimum_zone": "zone", "minimum_circumscribed": "circumscribed radius about its centre",
            "maximum_inscribed": "inscribed radius about its centre"}[criterion]
    if feature in ("cylinder", "line3d", "cone"):
        name = name.replace("centre", "axis")
    # the data's largest coordinate in its own frame (the frame a float64 solver rounds in)
    scale = P._memoised(("largest-coordinate",),
                        lambda: float(np.max(np.abs(P.hi + np.array([float(c) for c in P.c0])))))
    floor = _FLOAT64_FLOOR * mp.mpf(scale)
    kind, sentence = _kind(excess, name, obj_T - obj_R, floor)
    if excess < -_SAME_OPTIMUM and abs(obj_T - obj_R) > floor:
        optimality = ref.get("optimality") if ref.get("optimality") in ("global", "local") else \
            ("global" if criterion == "minimum_circumscribed" else "local")
        warnings.append(f"the result's {name} is better than the reference's, which is a certified "
                        f"{optimality} optimum: check that "
                        f"the result was fitted with the dataset's criterion, or report the dataset")
    verdict = overall(m.verdict for m in measures.values())
    return replace(base, criterion=criterion, measures=measures, objective_submission=obj_T,
                   objective_reference=obj_R, objective_excess=excess, objective_excess_plane=None,
                   verdict=verdict, warnings=tuple(warnings), noise=None, deviation_kind=kind,
                   deviation_assessment=sentence)


def _kind(excess, name, difference, floor):
    """Numerical error or different answer, from the relative excess and the absolute difference of the objective:
    within 1e-9 (relative) or within what float64 coordinates of the data's size resolve (``floor``)."""
    if not mp.isfinite(excess):
        return None, None
    x = mp.nstr(excess, 3)
    if abs(excess) <= _SAME_OPTIMUM:
        return NUMERICAL_ERROR, (f"The result's {name} equals the reference's within {x} (relative): the same "
                                 f"optimum, so its deviation is a numerical error.")
    if abs(difference) <= floor:
        return NUMERICAL_ERROR, (f"The result's {name} differs from the reference's by {mp.nstr(difference, 3)}, "
                                 f"within what float64 coordinates of this size resolve ({mp.nstr(floor, 3)}): the "
                                 f"same optimum, so its deviation is a numerical error.")
    return DIFFERENT_ANSWER, (f"The result's {name} differs from the reference's by {x} (relative): a different "
                              f"answer (another criterion, another local optimum, an unconverged search), not a "
                              f"numerical error of this one.")
