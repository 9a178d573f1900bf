"""``compare``: a submitted fit against the certified reference, over the data.

Pure: reference, submission and points in, a :class:`Comparison` out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from decimal import Decimal

from mpmath import iv, mp

import mpmath
import numpy as np

from ..numerics.arith import exclusive_precision, iv_hi, iv_lo
from ..errors import InputError, UnknownFeatureError, a_or_an
from ..geometry import CONTACT_PAIRS
from ..numerics.numbers import bound_string, to_decimal
from . import fast as F
from . import measures as M
from . import screen as S
from . import difference as D
from . import quadratic as Q
from . import taylor as TY
from . import expansion as EX
from . import algebraic as A
from . import ndim as ND
from .assess import deviation_kind
from .explain import dominant_source, why_undecided
from .noise import noise_comparison
from .interval import GIV_CONTEXT, giv_points
from .points import PreparedPoints, prepare
from .submission import CANONICAL, FEATURE_SPECS, parse_reference, parse_submission
from .uncertainty import UNDECIDED, decide, enclosure_bound, overall, standard_uncertainty

__all__ = ["Measure", "Comparison", "compare", "compare_dataset", "COVERAGE_FACTOR"]

COVERAGE_FACTOR = 2
# criteria other than orthogonal, and the feature each applies to
_CRITERIA = {"projected": "circle3d", "directional": "sphere"}
WORKING_DIGITS = 50
UNITS = {M.LENGTH: None, M.ANGLE: "rad"}


@dataclass(frozen=True)
class Measure:
    """One measure with its uncertainty and verdict (values are mpmath numbers)."""

    name: str
    kind: str                    # "length" or "angle"
    value: object
    bound: object                # guaranteed: |true − value| ≤ bound
    bound_reference: object      # the reference's bounds alone
    bound_quantization: object   # the submission's quantization alone
    uncertainty: object          # standard uncertainty u
    expanded: object             # U = k·u
    mpe: Decimal | None
    verdict: str | None
    verdict_by_bound: str | None  # the same rule with the guaranteed bound in place of U
    dominant_source: str | None = None   # "reference bound" or "quantization of parameters.<name>" (.explain)
    why_undecided: str | None = None     # one sentence when the verdict is undecided

    def to_dict(self, unit: str) -> dict:
        return {
            "value": _value_string(self.value, self.bound),
            "uncertainty": _up(self.uncertainty),
            "expanded_uncertainty": _up(self.expanded),
            "bound": _up(self.bound),
            "bound_reference": _up(self.bound_reference),
            "bound_quantization": _up(self.bound_quantization),
            "unit": unit,
            "mpe": None if self.mpe is None else f"{self.mpe:g}",
            "verdict": self.verdict,
            "dominant_source": self.dominant_source,
            "why_undecided": self.why_undecided,
        }


@dataclass(frozen=True)
class Comparison:
    """The scored comparison: measures, digits of agreement, objective excess, verdict."""

    feature: str
    criterion: str
    units: str
    measures: dict                # name -> Measure, in the feature's order
    digits: dict                  # canonical name -> str or list of str
    objective_submission: object
    objective_reference: object
    objective_excess: object      # (E_T − E_R)/E_R; for "projected" the circle stage
    objective_excess_plane: object | None
    coverage_factor: int
    verdict: str | None
    warnings: tuple = ()
    normalised: dict = field(default_factory=dict)   # the submission in the reference's representation
    noise: dict | None = None     # the deviations beside the uncertainty from the data's noise (.noise)
    deviation_kind: str | None = None        # "numerical error" | "different answer" (.assess), or None
    deviation_assessment: str | None = None  # the sentence that says which, and why

    def to_dict(self, dataset_id: str | None = None) -> dict:
        unit = {M.LENGTH: self.units, M.ANGLE: "rad"}
        out = {
            "dataset_id": dataset_id,
            "feature": self.feature,
            "criterion": self.criterion,
            "measures": {k: self._measure_dict(k, m, unit[m.kind]) for k, m in self.measures.items()},
            "digits": self.digits,
            "objective_excess": _num(self.objective_excess),
            "deviation_kind": self.deviation_kind,
            "deviation_assessment": self.deviation_assessment,
            "objective": {"submission": _num(self.objective_submission),
                          "reference": _num(self.objective_reference)},
            "coverage_factor": self.coverage_factor,
            "verdict": self.verdict,
            "warnings": list(self.warnings),
            "uncertainty_sources": "the reference's certified bounds and the submission's quantization; "
                                   "the data points are taken as exact",
        }
        if self.objective_excess_plane is not None:
            out["objective_excess_plane"] = _num(self.objective_excess_plane)
        if self.noise is not None:
            n = self.noise
            out["measurement_noise"] = {
                "noise": n["noise"],
                "sigma": _num(n["sigma"]),
                "sigma_source": n["sigma_source"],
                "largest_ratio": _num(n["largest_ratio"], 3),
                "assessment": n["assessment"],
            }
        return out

    def _measure_dict(self, name, m, unit) -> dict:
        d = m.to_dict(unit)
        if self.noise is not None:
            u, ratio = self.noise["per_measure"].get(name, (None, None))
            d["noise_uncertainty"] = None if u is None else _num(u, 3)
            d["deviation_to_noise"] = None if ratio is None else _num(ratio, 3)
        return d


def _up(x) -> str:
    if not mp.isfinite(x):
        return "inf"
    return bound_string(x)


def _num(x, digits: int = 6) -> str:
    if x is None:
        return None
    if not mp.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return mp.nstr(x, digits)


def _value_string(v, bound) -> str:
    """Enough significant digits that the last one shown lies below the bound."""
    if v == 0:
        return "0"
    if not mp.isfinite(bound) or bound == 0:
        n = 3 if not mp.isfinite(bound) else 40
    else:
        n = _ceil_log10(abs(v) / bound) + 2
    return mp.nstr(v, max(3, min(n, 40)), min_fixed=-4, max_fixed=6)


def _ceil_log10(x) -> int:
    """ceil(float(mp.log10(x))) for a positive mpf x: in float64 when that is more than 1e-9 from an integer."""
    f = float(x)
    if 1e-300 < f < 1e300:
        lf = math.log10(f)
        if abs(lf - round(lf)) > 1e-9:
            return int(math.ceil(lf))
    return int(math.ceil(float(mp.log10(x))))


def _lre_string(err, scale, cap) -> str:
    """f"{float(max(min(cap, −log10(err/scale)), 0)):.1f}" for err > 0 (the digits of agreement), the logarithm in
    float64 when it is more than 1e-9 from the cap and from 0 and its first decimal more than 1e-6 from a rounding
    boundary (float64's own error in it is ~1e-15), else in mpmath."""
    f = float(err / scale)
    if 1e-300 < f < 1e300:
        y = -math.log10(f)
        c = float(cap)
        if c - y > 1e-9 and abs(y) > 1e-9:
            t = y * 10
            if abs((t - math.floor(t)) - 0.5) > 1e-6:
                return f"{max(y, 0.0):.1f}"
        elif y - c > 1e-9:
            return f"{float(max(cap, 0)):.1f}"
    lre = min(cap, -mp.log10(err / scale))
    return f"{float(max(lre, 0)):.1f}"


def _mpe(x, what):
    if x is None:
        return None
    d = to_decimal(x, what)
    if d <= 0:
        raise InputError(f"{what} must be positive, got {x}")
    return d


@exclusive_precision
def compare(feature: str, reference, submission, points, *, criterion: str = "orthogonal", units: str = "mm",
            coordinates: str = "cartesian", mpe_length=None, mpe_angle=None,
            coverage_factor: int = COVERAGE_FACTOR, exhaustive: bool = False,
            measures_only: bool = False) -> Comparison:
    """Score a submitted fit against the certified reference over the data points.

    Parameters
    ----------
    feature : str
        The dataset's feature (:data:`reference.compare.measures.MEASURES`).
    reference : dict
        The dataset's reference block: canonical ``parameters`` and their
        certified ``bounds`` (decimal strings).
    submission : dict
        ``{"feature", "parameters", "convention"}`` in any representation of
        :mod:`reference.compare.submission`.
    points : sequence of rows, or PreparedPoints
        The data points as published (decimal strings; taken as exact), or
        the same read once by :func:`reference.compare.prepare` (for many
        comparisons on one dataset).
    criterion : str
        The dataset's fit criterion (``orthogonal``; ``projected`` for a 3D
        circle; ``directional`` for a sphere from range data); it changes only
        the objective excess.
    coordinates : str
        ``cartesian`` rows, or ``polar`` range rows (d, φ, θ) of a scanner at
        the origin (sphere only).
    mpe_length, mpe_angle : number or decimal string, optional
        Maximum permissible errors for the length measures (data units) and the
        angle measures (radians).
    coverage_factor : int
        k in U = k·u (2, ISO 14253-1 practice).
    exhaustive : bool
        Evaluate every data point in mpmath and ``mpmath.iv`` (the direct
        path, slow; kept as the oracle the fast path is tested against).
    measures_only : bool
        Leave out what a criterion's own module replaces (``.zone``,
        ``.algebraic``): the least-squares objective and its excess, the
        deviation's kind and the noise comparison are not computed (None in
        the Comparison).

    Returns
    -------
    Comparison
        Measures with value, standard and expanded uncertainty, guaranteed
        bound and verdict; digits of agreement; objective excess; the overall
        verdict and warnings.

    Notes
    -----
    Digits of agreement are NIST StRD's log relative error,
    :math:`\\mathrm{LRE} = -\\log_{10}(|T - R| / s)`, after the submission is
    restated in the reference's representation (unit direction, the sign of the
    reference's where the sign is free, the axis point nearest the reference's
    point, a cone's radius there).  The scale s is the largest magnitude in the
    parameter's vector (a scalar's own magnitude), as for the reference's
    certified digits, so that a zero component of a direction is not scored
    against itself; LRE is capped at the digits the reference certifies for
    that component and floored at 0.

    The objective excess is :math:`(E_T - E_R)/E_R` with
    :math:`E = \\sum_i d_i^2` over the data.  It is ≥ 0 up to the
    reference's rounding when R is the minimiser; for the two-stage
    ``projected`` 3D circle it is given per stage (plane: Σh², circle:
    Σ(ρ − r)² about each fit's own axis).  The difference is summed directly,
    :math:`E_T - E_R = \\sum_i (d_{T,i} - d_{R,i})(d_{T,i} + d_{R,i})`, in
    double-double arithmetic with a running error bound
    (:mod:`reference.compare.fast`); for a sphere or 2D circle it comes
    first from the dataset's moments at R and a rigorous Taylor remainder
    (:mod:`reference.compare.taylor`), for a plane or a line exactly from the
    data's second moments (:mod:`reference.compare.quadratic`), and for
    cylinders, cones, 3D circles, tori and range data from the dataset's
    gradient at R and the Hessian enclosed over a box around it
    (:mod:`reference.compare.expansion`), without a pass over the points; for
    range data (``directional``) each scan ray takes its hit or miss branch
    only where the bounds show it, and the few rays left undecided are
    evaluated in mpmath (:func:`reference.compare.fast.directional_errors`).  A
    result is used when its bounds show E_T and E_R to 20 significant digits,
    the excess to 1e-20 and all the digits the report prints; otherwise (e.g.
    E_R = 0, or T equal to R to more digits than double-double resolves)
    every distance is evaluated in mpmath, at 50 digits and then at 100 and
    200 until the sums' rounding leaves the excess's printed digits settled
    (past that a warning says they are not).  Identical parameters
    give an excess of exactly 0.

    Performance.  The separations' maxima over the data are found by a
    float64 screen of every point with a rigorous error bound
    (:mod:`reference.compare.screen`); only the points that can attain them
    are evaluated in ``mpmath.iv``.  The bounds are enclosures exactly as in
    the exhaustive path.

    References
    ----------
    docs/conventions.md, "Digits of agreement" and "Objective excess"; NIST StRD, "Certification Method & Definitions"
    (LRE); ISO 14253-1:2017.
    """
    # --- hook: the quadratic-form ellipse and ellipsoid (issue 15) are scored by .quadric ---
    from . import quadric as QF
    if QF.handles(feature):
        return QF.compare_quadric(feature, reference, submission, points, criterion=criterion, units=units,
                                  coordinates=coordinates, mpe_length=mpe_length, mpe_angle=mpe_angle,
                                  coverage_factor=coverage_factor)
    # --- end of hook ---
    # the n-D features (issue 15: hyperplane, hypersphere): .ndim
    if ND.handles(feature):
        return ND.compare(feature, reference, submission, points, criterion=criterion, units=units,
                          coordinates=coordinates, mpe_length=mpe_length, mpe_angle=mpe_angle,
                          coverage_factor=coverage_factor)
    # the exact criteria (height, squared_lengths, quadratic_coefficients) and the paraboloid: .algebraic
    if A.handles(feature, criterion):
        return A.compare(feature, reference, submission, points, criterion=criterion, units=units,
                         coordinates=coordinates, mpe_length=mpe_length, mpe_angle=mpe_angle,
                         coverage_factor=coverage_factor, exhaustive=exhaustive, geometric=compare)
    if feature not in M.MEASURES:
        raise UnknownFeatureError(
            f"unknown feature {feature!r}; known features: {', '.join(sorted(M.MEASURES))}")
    if (feature, criterion) in CONTACT_PAIRS:      # minimum zone, circumscribed, inscribed: reference.compare.zone
        from .zone import compare_contact
        return compare_contact(compare, feature, reference, submission, points, criterion=criterion, units=units,
                               coordinates=coordinates, mpe_length=mpe_length, mpe_angle=mpe_angle,
                               coverage_factor=coverage_factor, exhaustive=exhaustive)
    if criterion != "orthogonal" and _CRITERIA.get(criterion) != feature:
        raise UnknownFeatureError(f"the criterion {criterion!r} is not available for comparing {a_or_an(feature)}")
    if coordinates not in ("cartesian", "polar") or (coordinates == "polar" and feature != "sphere"):
        raise InputError(f"the coordinates {coordinates!r} are not available for comparing {a_or_an(feature)}")
    if not isinstance(coverage_factor, int) or isinstance(coverage_factor, bool) or coverage_factor < 1:
        raise InputError(f"the coverage factor must be a positive integer, got {coverage_factor!r}")
    mpes = {M.LENGTH: _mpe(mpe_length, "the length MPE"), M.ANGLE: _mpe(mpe_angle, "the angle MPE")}
    R = parse_reference(feature, reference)
    T = parse_submission(feature, submission)
    if isinstance(points, PreparedPoints):
        P = points
        if P.dim != FEATURE_SPECS[feature][0] or P.coordinates != coordinates:
            raise InputError(f"the prepared points are {P.coordinates} rows of {P.dim} coordinates, not "
                             f"{coordinates} rows for comparing {a_or_an(feature)}")
    else:
        P = prepare(feature, points, coordinates=coordinates)
    if P.n < 2 and M._SEPARATION[feature] != "centre":
        raise InputError(f"comparing {a_or_an(feature)} needs at least 2 data points, got {P.n}")

    saved = (mp.prec, iv.prec)
    try:
        mp.dps = WORKING_DIGITS
        iv.prec = mp.prec   # equal precisions: interval endpoints convert to mpf exactly
        return _compare(feature, criterion, units, R, T, P, mpes, coverage_factor, reference.get("status"),
                        exhaustive, reference, measures_only)
    finally:
        mp.prec, iv.prec = saved


def _compare(feature, criterion, units, R, T, P, mpes, k, status, exhaustive, reference, measures_only=False):
    # the enclosures in mpmath.iv's arithmetic on MPFR numbers (.interval): the same endpoints, faster
    B, I = M.Arith(mp), M.Arith(GIV_CONTEXT)
    c0 = P.c0
    origin = [-mp.mpf(str(c)) for c in c0]    # the data frame's origin (a scanner's position), centred
    # the reference's side is the same for every submission on these points: made once
    rkey = (repr(R.names), repr(R.values), repr(R.halfwidths), R.convention, mp.prec)
    Rm, Rbox, Rpt = P._memoised(
        ("reference-geometry",) + rkey,
        lambda: (M.geometry(R, B, c0, False), M.geometry(R, I, c0, True), M.geometry(R, I, c0, False)))
    conversions = {}        # the submission's numbers converted once for all its geometries (measures.geometry)
    Tm, Tbox, Tpt = (M.geometry(T, B, c0, False, conversions), M.geometry(T, I, c0, True, conversions),
                     M.geometry(T, I, c0, False, conversions))
    if exhaustive:
        pts, ipts = P.mp_points(), (P.iv_points(range(P.n)) if P.coordinates == "cartesian" else [])
        values = M.measures(feature, Rm, Tm, pts, B)
        joint = M.measures(feature, Rbox, Tbox, ipts, I)
        ref_only = M.measures(feature, Rbox, Tpt, ipts, I)
        sub_only = M.measures(feature, Rpt, Tbox, ipts, I)
    else:
        screens = {}
        # what the reference's side makes once per dataset: R's box (Rbox), its written point (Rpt), its mp value
        box, point, value = (("box",) + rkey, ("point",) + rkey, ("value",) + rkey)
        joint = _screened_measures(feature, P, Rbox, Tbox, I, Rbox, Tbox, screens, reference_key=box)
        ref_only = _screened_measures(feature, P, Rbox, Tpt, I, Rbox, Tpt, screens, reference_key=box)
        sub_only = _screened_measures(feature, P, Rpt, Tbox, I, Rpt, Tbox, screens, reference_key=point)
        # the reported separation need only be good to far below its bound
        width = iv_hi(joint["separation"]) - iv_lo(joint["separation"])
        values = _screened_measures(feature, P, Rm, Tm, B, Rpt, Tpt, screens, tol=width * mp.mpf(10) ** -6,
                                    reference_key=value, screen_key=point)

    # the quantization's half-width per submitted parameter (its box alone): which one dominates (.explain)
    per_parameter = {name: {} for name in M.MEASURES[feature]}
    for pname in T.names:
        alone = {n: (h if n == pname else ([Decimal(0)] * len(h) if isinstance(h, list) else Decimal(0)))
                 for n, h in T.halfwidths.items()}
        if not any(x > 0 for x in (alone[pname] if isinstance(alone[pname], list) else [alone[pname]])):
            continue
        Tj = M.geometry(replace(T, halfwidths=alone), I, c0, True, conversions)
        if exhaustive:
            only = M.measures(feature, Rpt, Tj, ipts, I)
        else:
            only = _screened_measures(feature, P, Rpt, Tj, I, Rpt, Tj, screens, reference_key=point)
        for name in per_parameter:
            per_parameter[name][pname] = enclosure_bound(values[name], only[name])

    warnings = []
    if status not in (None, "certified"):
        warnings.append(f"the reference's status is {status!r}, not 'certified'; the comparison uses the bounds "
                        f"it carries")
    out = {}
    for name in M.MEASURES[feature]:
        kind = M.KIND[name]
        v = values[name]
        G = enclosure_bound(v, joint[name])
        b_ref = enclosure_bound(v, ref_only[name])
        b_q = enclosure_bound(v, sub_only[name])
        u = standard_uncertainty(b_ref, b_q)
        U = k * u
        mpe = mpes[kind]
        verdict = decide(v, U, mpe)
        by_bound = decide(v, G, mpe)
        label = name.replace("_", " ")
        source = dominant_source(b_ref, per_parameter[name])
        why = why_undecided(label, v, U, mpe, source, T.read_as, _up) if verdict == UNDECIDED else None
        out[name] = Measure(name, kind, v, G, b_ref, b_q, u, U, mpe, verdict, by_bound, source, why)
        if not mp.isfinite(G):
            warnings.append(f"the {label} cannot be bounded: the result's values are written with too few digits")
        if mpe is not None and mp.isfinite(U) and U >= mp.mpf(str(mpe)):
            warnings.append(
                f"the {kind} MPE {mpe:g} is not larger than the expanded uncertainty {_up(U)} of the {label}, "
                f"so conformance cannot be shown whatever the result")
        elif verdict is not None and by_bound != verdict:
            warnings.append(
                f"the {label} verdict {verdict!r} rests on the expanded uncertainty U = {_up(U)}; "
                f"with the guaranteed bound {_up(G)} it would be {by_bound!r}")

    # objective excess (not when the criterion's own module supplies its objective)
    same = R.names == T.names and R.values == T.values and T.convention == "fitref"
    if measures_only:
        stages = [(None, None, None)]
    else:
        stages, start = (None, WORKING_DIGITS) if exhaustive else _objectives_fast(
            feature, criterion, P, R, T, Rm, Tm, rkey, origin, same)
        if stages is None:
            stages, settled = _objectives_mp(feature, criterion, P, R, T, same, start)
            if not settled:
                warnings.append(f"the result equals the reference so closely that {_MP_DIGITS[-1]}-digit sums do "
                                f"not settle the objective excess: its printed digits are not significant")
    plane_excess = stages[0][2] if len(stages) == 2 else None
    ET, ER, excess = stages[-1]
    if plane_excess is None and excess is not None and excess < -_WARN_EXCESS:
        warnings.append("the result's sum of squared distances is smaller than the reference's: "
                        "check that the result was fitted with the dataset's criterion")
    if feature == "cone":
        g = P.centroid(B)
        n = B.unit(Tm["dir"])
        r_g = Tm["r"] + B.dot([a - b for a, b in zip(g, Tm["pos"])], n) * mp.tan(Tm["half"])
        if r_g < 0:
            warnings.append("the result's cone has a negative radius at the data: its direction seems to point "
                            "toward decreasing radius; if so, say \"convention\": \"tracim\"")

    normalised = _normalise(feature, R, Rm, Tm, c0, B)
    digits = _digits(P._memoised(("digits",) + rkey, lambda: _digits_reference(R)), normalised)
    verdict = overall(m.verdict for m in out.values())
    known = len((reference.get("known") or {}) if isinstance(reference, dict) else {})
    kind, kind_sentence = deviation_kind(feature, excess, ER, P.n, known) if not (same or measures_only) \
        else (None, None)
    return Comparison(
        feature=feature, criterion=criterion, units=units, measures=out, digits=digits,
        objective_submission=ET, objective_reference=ER, objective_excess=excess,
        objective_excess_plane=plane_excess, coverage_factor=k,
        verdict=verdict, warnings=tuple(warnings), normalised=normalised,
        noise=None if measures_only else noise_comparison(feature, reference, Rm, Tm, values, P, verdict=verdict,
                                                          kind=kind, kind_sentence=kind_sentence),
        deviation_kind=kind, deviation_assessment=kind_sentence,
    )


_WARN_EXCESS = mp.mpf(10) ** -20
# the float64 ends of unevaluated candidates may widen an enclosure by at most this fraction of its width
_CAP_WIDENING = mp.mpf(10) ** -6
# the fast objective is used when E_T and E_R are known to this relative accuracy and the excess to this absolute one
_OBJECTIVE_REL = mp.mpf(10) ** -20
_EXCESS_ABS = mp.mpf(10) ** -20


def _screened_measures(feature, P, Rg, Tg, B, Rs, Ts, screens, tol=None, reference_key=None, screen_key=None):
    """:func:`measures.measures` over the points that can attain the maxima over the data.

    ``Rs``, ``Ts`` are ``mpmath.iv`` geometries (boxes) that contain ``Rg``,
    ``Tg``; the float64 screen over them (:mod:`.screen`) keeps every point
    that can be the maximiser anywhere in the boxes, so the maxima over the
    kept points are the maxima over all of them.  Of more than
    :data:`.screen.MAX_EXACT` candidates only that many are evaluated: in
    intervals the others enter the enclosure by their float64 ends when that
    widens it by at most a millionth of its width; for the reported value
    (mpmath, ``tol`` given) the others may change the maximum by at most the
    gap to their float64 upper ends, and when that gap exceeds ``tol``.  Else
    all candidates are evaluated.

    ``reference_key`` names ``Rg`` and ``Rs`` (the reference's geometry and
    box, and the working precision) for the prepared points' memo: what
    depends on the reference alone (the axial screen and the candidates'
    positions, n̂_R, a cone's radius at the centroid, the
    points' feet on a plane) is then computed once per dataset and reference,
    not per submission; None computes it here.  ``screen_key`` names ``Rs``
    the same way (default: ``reference_key``, when ``Rs`` is ``Rg``).
    """
    if screen_key is None and Rs is Rg:
        screen_key = reference_key
    kind = M._SEPARATION[feature]
    g = P.centroid(B) if feature == "cone" else None

    def reference_parts():
        make = lambda: M.reference_parts(feature, Rg, [], B, centroid=g)   # noqa: E731
        return make() if reference_key is None else P._memoised(("parts", B.interval) + reference_key, make)

    def submission_parts():
        # n̂_T and a cone's radius at the centroid: once per geometry of this submission (``screens`` is per request)
        key = ("submission-parts", id(Tg), B.interval)
        if key not in screens:
            screens[key] = (Tg, M.submission_parts(feature, Tg, B, centroid=g))
        return screens[key][1]

    if kind == "centre":
        return M.measures(feature, Rg, Tg, [], B)
    pts_of = (lambda idx: giv_points(P, idx)) if B.interval else P.mp_points
    I_ = M.Arith(GIV_CONTEXT)
    cap = S.MAX_EXACT
    if kind == "axis":
        def ends(attempt):
            # the reference's side only (the screen over R's box, the candidates' positions along R's axis)
            key = ("axis", id(Rs))
            if key not in screens:
                screens[key] = S.axial(P, Rs)
            sc = screens[key]
            top, bottom = sc.max_candidates(), sc.min_candidates()
            ktop, kbot = top[:attempt], bottom[:attempt]
            idx = np.union1d(ktop, kbot)
            pos = dict(zip(idx.tolist(), M.axial_positions(Rg, pts_of(idx), B)))
            tmax = B.max([pos[i] for i in ktop.tolist()])
            tmin = B.min([pos[i] for i in kbot.tolist()])
            rest_hi = mp.mpf(float(np.max(sc.hi[top[cap:]]))) if len(top) > cap and attempt else None
            rest_lo = mp.mpf(float(np.min(sc.lo[bottom[cap:]]))) if len(bottom) > cap and attempt else None
            return tmax, tmin, rest_hi, rest_lo

        for attempt in (cap, None):
            tmax, tmin, rest_hi, rest_lo = ends(attempt) if reference_key is None else P._memoised(
                ("axis-ends", attempt, B.interval) + reference_key, lambda: ends(attempt))
            if attempt is None or (rest_hi is None and rest_lo is None):
                break
            if B.interval:
                # the rest by their float64 ends (rigorous, see screen), unless that widens the ends noticeably
                hi_end, lo_end = iv_hi(tmax), iv_lo(tmin)
                gap = max(rest_hi - hi_end if rest_hi is not None else 0, lo_end - rest_lo if rest_lo is not None else 0)
                if gap <= _CAP_WIDENING * min(hi_end - iv_lo(tmax), iv_hi(tmin) - lo_end):
                    if rest_hi is not None:
                        tmax = iv.mpf([iv_lo(tmax), max(hi_end, rest_hi)])
                    if rest_lo is not None:
                        tmin = iv.mpf([min(lo_end, rest_lo), iv_hi(tmin)])
                    break
                continue
            # |d sep/dt| ≤ ‖n̂_R × n̂_T‖ ≤ 1: the separation moves no more than the extent's ends
            gap = max(rest_hi - tmax if rest_hi is not None else 0, tmin - rest_lo if rest_lo is not None else 0)
            if gap <= tol:
                break
        parts = reference_parts()
        tparts = submission_parts()
        sep = M.axis_separation(Rg, Tg, tmin, tmax, B, parts.get("nR"), tparts.get("nT"))
        return M.measures(feature, Rg, Tg, [], B, centroid=g, separation=sep, parts=parts, tparts=tparts)
    key = ("plane", id(Rs), id(Ts))
    if key not in screens:
        # n̂_R and a_R·n̂_R over R's box: the reference's side of the screen, once per dataset and reference
        side = None if screen_key is None else P._memoised(("plane-screen",) + screen_key,
                                                             lambda: S.plane_reference(Rs))
        screens[key] = S.plane(P, Rs, Ts, side)
    sc, w, k, den = screens[key]
    top = sc.max_candidates()
    dlo = min(abs(iv_lo(den)), abs(iv_hi(den))) if not (iv_lo(den) <= 0 <= iv_hi(den)) else mp.zero
    for attempt in (cap, None):
        if B.interval:
            # the screen's affine form num_i = p_i·w + k, enclosed over the same boxes (see screen.plane)
            seps = [abs(I_.dot(p, w) + k) / abs(den) for p in pts_of(top[:attempt])]
        else:
            idx = top[:attempt].tolist()
            if reference_key is None:
                seps = M.plane_separations(Rg, Tg, pts_of(idx), B)
            else:
                # the points' feet on R, each made once per dataset and reference
                nR = reference_parts()["nR"]
                feet = [P._memoised(("foot", i) + reference_key, lambda i=i: M.plane_feet(Rg, pts_of([i]), B, nR)[0])
                        for i in idx]
                seps = M.plane_separations(Rg, Tg, [], B, nR=nR, feet=feet)
        if seps is None:
            sep = B.ctx.inf
            break
        sep = B.max(seps)
        if len(top) <= cap or attempt is None:
            break
        rest = mp.mpf(float(np.max(sc.hi[top[cap:]])))
        up = mpmath.fdiv(rest, dlo, rounding="u") if dlo > 0 else mp.inf
        if B.interval:
            if up - iv_hi(sep) <= _CAP_WIDENING * (iv_hi(sep) - iv_lo(sep)):
                sep = iv.mpf([iv_lo(sep), max(iv_hi(sep), up)])
                break
        elif up - sep <= tol:
            break
    return M.measures(feature, Rg, Tg, [], B, centroid=g, separation=sep, parts=reference_parts())


def _digits_known(v, e) -> bool:
    """Whether every number within ±e of v prints as v does in the report (six significant digits)."""
    return _num(v - e) == _num(v) == _num(v + e)


def _objectives_fast(feature, criterion, P, R, T, Rm, Tm, rkey, origin, same):
    """([(E_T, E_R, excess)] per stage, None) from sums with error bounds; or (None, digits) when not resolved.

    ``digits`` is where the mpmath sums should start: above the working
    precision when the bounds already show the excess too small for it.

    For the distance ‖x − a‖ − r (sphere, 2D circle) E_T − E_R first comes from
    the dataset's moments at R and a Taylor remainder bound
    (:mod:`.taylor`), for planes and lines exactly from the data's second
    moments (:mod:`.quadratic`), with no pass over the points; when that does
    not settle the printed digits, from the double-double sum over the points.
    Cylinders, cones, 3D circles, tori and range data take their derivatives at R
    (:mod:`.expansion`) first.
    """
    key = (feature, criterion) + rkey
    tiny = mp.mpf(2) ** (8 - mp.prec)
    rel = float(mp.mpf(2) ** (12 - mp.prec))    # the relative rounding of the mpmath geometry

    def reference_stages():
        # per stage: R's distances, E_R ± er_e, and whether E_R is known well enough to go on
        out = []
        for d in _dd_objective(feature, criterion, P, Rm, origin):
            er, er_e = F.mp_value((d * d).sum())
            er_e += tiny * abs(er)
            out.append((d, er, er_e, er_e <= _OBJECTIVE_REL * er and _digits_known(er, er_e)))
        return out

    ref = P._memoised(("objective",) + key, reference_stages)
    out = []
    test = diffs = None
    for j, (dR, er, er_e, known) in enumerate(ref):
        if not known:
            return None, WORKING_DIGITS
        if same:
            out.append((er, er, mp.zero))
            continue
        stage = dv = None
        delta = _sphere_delta(R, T) if feature in TY.FEATURES and criterion == "orthogonal" else None
        if delta is not None:
            moments = P._memoised(("moments",) + key, lambda: TY.sphere_moments(P.columns(), Rm["pos"], Rm["r"], rel))
            dv = TY.sphere_excess(moments, *delta)
            stage = _resolved(er, er_e, dv, tiny)
            if stage is None and dv is not None:
                # T equal to R to more digits than the double-double gradient resolves: the gradient, exactly
                precise = P._memoised(("moments-precise",) + key, lambda: TY.precise_gradient(
                    moments, P.exact_points(), _centred(R.values["center"], P.c0), R.values["radius"]))
                dv = TY.sphere_excess(precise, *delta)
                stage = _resolved(er, er_e, dv, tiny)
        elif feature in Q.FEATURES:
            moments = P._memoised(("second-moments",), lambda: Q.second_moments(P.rows))
            dv = Q.objective_difference(moments, feature, R.values, T.values, P.c0)
            stage = _resolved(er, er_e, dv, tiny)
        elif (feature, criterion) in EX.CASES:
            stage, dv = _expansion_stage(feature, criterion, P, R, T, key, rel, j, er, er_e, tiny)
        if stage is None:
            if diffs is None:
                diffs = D.distance_differences(feature, criterion, Rm, Tm, P, key, rel, origin)
            if diffs:
                delta = diffs[j]       # d_T − d_R, without the cancellation of subtracting them
                dv = F.mp_value((delta * (2 * dR + delta)).sum())
            else:
                if test is None:
                    test = _dd_objective(feature, criterion, P, Tm, origin)
                dT = test[j]
                dv = F.mp_value(((dT - dR) * (dT + dR)).sum())
            stage = _resolved(er, er_e, dv, tiny)
        if stage is None:
            return None, _start_digits(er, er_e, dv)
        out.append(stage)
    return out, None


def _expansion_stage(feature, criterion, P, R, T, key, rel, j, er, er_e, tiny):
    """(stage or None, E_T − E_R enclosure or None) of stage ``j`` from the dataset's derivatives at R (.expansion).

    The double-double gradient first; when that does not settle the printed
    digits (T equal to R to more digits than it resolves), the gradient in Arb
    from the exact points, made once per dataset and reference.
    """
    delta = EX.parameter_delta(feature, R, T)
    if delta is None:
        return None, None
    made = P._memoised(("expansion",) + key, lambda: EX.expansion(feature, criterion, R, P, rel) or False)
    if not made:
        return None, None
    dv = EX.excess(made[0], delta, j)
    stage = _resolved(er, er_e, None if dv is None else dv[:2], tiny)
    # the precise gradient only where the double-double one is what leaves the digits unsettled
    if stage is None and dv is not None and 2 * dv[2] >= dv[1]:
        precise = P._memoised(("expansion-precise",) + key,
                              lambda: EX.expansion(feature, criterion, R, P, rel, previous=made))
        dv = EX.excess(precise[0], delta, j)
        stage = _resolved(er, er_e, None if dv is None else dv[:2], tiny)
    return stage, None if dv is None else dv[:2]


# the mpmath sums' working precisions, in turn, until their rounding leaves the printed excess settled (a cap:
# each pass over 10 000 points costs about a second, and more digits than this no published result carries)
_MP_DIGITS = (WORKING_DIGITS, 100, 200)


def _objectives_mp(feature, criterion, P, R, T, same, start=WORKING_DIGITS):
    """[(E_T, E_R, excess)] per stage, every distance in mpmath, and whether the precision settled the excess.

    Each distance is a few operations on numbers no larger than S (the
    largest coordinate sum of the points plus the parameters' magnitudes), so
    its rounding error is below 2^(8−prec)·S, and that of E_T − E_R below
    2^(10−prec)·S·Σ(|d_T| + |d_R|).  When that is not a millionth of
    |E_T − E_R| (a submission equal to the reference to more digits than half
    the working precision) the sums are made again at a higher precision, up
    to :data:`_MP_DIGITS`; past that the last sums are returned, unsettled.
    """
    reach = P._memoised(("reach",), lambda: max(sum(abs(float(x)) for x in row) for row in P.rows) + 1.0)
    for digits in (d for d in _MP_DIGITS if d >= start):
        with mp.workdps(digits):
            B = M.Arith(mp)
            origin = [-mp.mpf(str(c)) for c in P.c0]
            Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
            pts = P.mp_points()
            dT = M.distances(feature, Tm, pts, B, criterion, origin)
            dR = M.distances(feature, Rm, pts, B, criterion, origin)
            if not isinstance(dT, tuple):
                dT, dR = (dT,), (dR,)
            size = mp.mpf(reach) + sum(abs(x) for G in (Rm, Tm) for x in _magnitudes(G))
            stages, settled = [], True
            for t, r in zip(dT, dR):
                ET, ER = mp.fsum(x * x for x in t), mp.fsum(x * x for x in r)
                if same:        # the very same parameters: the same sums, exactly
                    stages.append((ER, ER, _excess(ER, ER)))
                    continue
                err = mp.mpf(2) ** (10 - mp.prec) * size * mp.fsum(abs(a) + abs(b) for a, b in zip(t, r))
                settled = settled and abs(ET - ER) >= 10**6 * err
                stages.append((ET, ER, _excess(ET, ER)))
        if settled:
            return stages, True
    return stages, False


def _magnitudes(G):
    for v in G.values():
        if isinstance(v, list):
            yield from v
        elif v is not None:
            yield v


# below this the excess is out of reach of sums at the working precision (their rounding is ~1e-45 of E)
_OUT_OF_REACH = mp.mpf(10) ** -40


def _start_digits(er, er_e, dv):
    """The mpmath sums' first precision: past the working one when |excess| is certainly below what it resolves."""
    if dv is None or not er - er_e > 0:
        return WORKING_DIGITS
    value, err = dv
    if (abs(value) + err) / (er - er_e) < _OUT_OF_REACH:
        return next(d for d in _MP_DIGITS if d > WORKING_DIGITS)
    return WORKING_DIGITS


def _resolved(er, er_e, diff, tiny):
    """(E_T, E_R, excess) from E_R ± er_e and E_T − E_R = dv ± dv_e (``diff``), or None when the printed digits are
    not settled (or ``diff`` is None: no enclosure)."""
    if diff is None:
        return None
    dv, dv_e = diff
    et, et_e = er + dv, er_e + dv_e + tiny * (abs(er) + abs(dv))
    x = dv / er
    x_e = (dv_e + abs(x) * er_e) / (er - er_e) + tiny * abs(x)
    if not (et_e <= _OBJECTIVE_REL * abs(et) and _digits_known(et, et_e) and x_e <= _EXCESS_ABS
            and _digits_known(x, x_e) and (x - x_e < -_WARN_EXCESS) == (x + x_e < -_WARN_EXCESS)):
        return None
    return et, er, x


def _centred(values, c0):
    """Exact decimals minus the exact frame origin (exactly)."""
    return [M._exact_sub(x, c) for x, c in zip(values, c0)]


def _sphere_delta(R, T):
    """(a_T − a_R, r_T − r_R) as exact decimals, or None when they are not exact within 1000 digits."""
    from decimal import Inexact, InvalidOperation, localcontext

    with localcontext() as ctx:
        ctx.prec = 1000
        ctx.traps[Inexact] = True
        try:
            rt = T.values["radius"] if "radius" in T.values else T.values["diameter"] / 2
            alpha = [t - r for t, r in zip(T.values["center"], R.values["center"])]
            return alpha, rt - R.values["radius"]
        except (Inexact, InvalidOperation):
            return None


def _dd_objective(feature, criterion, P, G, origin):
    """The distances d per stage, in double-double over every point, for the mpmath geometry G.

    ``origin`` is the scanner's position (centred frame) for the directional
    criterion.  A scan ray whose hit or miss the double-double bounds cannot
    tell is evaluated in mpmath, as the exhaustive path does, with a bound of
    2^(20 − prec) times the magnitudes in its formula.
    """
    B = F.DDArith(rel_err=float(mp.mpf(2) ** (12 - mp.prec)))

    def dd(x):
        if x is None:
            return None
        if isinstance(x, list):
            return [F.DD.from_mpf(v, B.rel_err) for v in x]
        return F.DD.from_mpf(x, B.rel_err)

    Gd = {k: dd(v) for k, v in G.items()}
    if criterion == "directional":
        d, undecided = F.directional_errors(Gd, P.columns(), [dd(o) for o in origin])
        if undecided.size:
            d = F.patched_rays(d, undecided, P.mp_points(undecided.tolist()), origin, G)
        return [d]
    d = M.distances(feature, Gd, [P.columns()], B, criterion)
    return [x[0] for x in d] if isinstance(d, tuple) else [d[0]]


def _excess(ET, ER):
    if ER == 0:
        return mp.zero if ET == 0 else mp.inf
    return (ET - ER) / ER


def _normalise(feature, R, Rm, Tm, c0, B) -> dict:
    """The submission in the reference's canonical representation (mp, uncentred)."""
    names = CANONICAL[feature]
    out = {}
    pos = list(Tm["pos"])
    r = Tm["r"]
    n = None
    if Tm["dir"] is not None:
        n = B.unit(Tm["dir"])
        if feature != "cone" and B.dot(n, Rm["dir"]) < 0:
            n = [-x for x in n]
        kind = M._SEPARATION[feature]
        s = B.dot([a - b for a, b in zip(Rm["pos"], pos)], n)
        if kind == "axis":
            pos = [a + s * x for a, x in zip(pos, n)]
            if feature == "cone":
                r = r + s * mp.tan(Tm["half"])
        elif kind == "plane":
            pos = [a - s * x for a, x in zip(Rm["pos"], n)]
    for name in names:
        if name in ("center", "point"):
            out[name] = [a + mp.mpf(str(c)) for a, c in zip(pos, c0)]
        elif name in ("direction", "normal"):
            out[name] = n
        elif name in ("radius", "major_radius"):
            out[name] = r
        elif name == "minor_radius":
            out[name] = Tm["rminor"]
        elif name == "apex_angle_deg":
            out[name] = 2 * Tm["half"] * 180 / mp.pi
    return out


def _digits_reference(R) -> dict:
    """The reference's side of the digits of agreement: per name its values, scale and LRE caps (mp)."""
    out = {}
    for name in R.names:
        ref, bnd = R.values[name], R.halfwidths[name]
        vec = isinstance(ref, list)
        rs = [mp.mpf(str(x)) for x in (ref if vec else [ref])]
        bs = [mp.mpf(str(x)) for x in (bnd if vec else [bnd])]
        scale = max(abs(x) for x in rs) or mp.one
        caps = [mp.log10(scale / bj) if bj > 0 else mp.mpf(WORKING_DIGITS - 5) for bj in bs]
        out[name] = (vec, rs, scale, caps)
    return out


def _digits(ref_side, normalised) -> dict:
    out = {}
    for name, t in normalised.items():
        vec, rs, scale, caps = ref_side[name]
        ts = t if vec else [t]
        lres = []
        for tj, rj, cap in zip(ts, rs, caps):
            err = abs(tj - rj)
            lres.append(f"{float(max(cap, 0)):.1f}" if err == 0 else _lre_string(err, scale, cap))
        out[name] = lres if vec else lres[0]
    return out


def compare_dataset(dataset: dict, submission, *, mpe_length=None, mpe_angle=None,
                    coverage_factor: int = COVERAGE_FACTOR, points=None) -> Comparison:
    """:func:`compare` with the feature, criterion, units, points and reference taken from a dataset document.

    ``points`` may hand over the dataset's points already read by
    :func:`reference.compare.prepare` (a cache of them saves re-reading the
    decimal strings on every comparison); by default ``dataset["points"]``.
    """
    if not isinstance(dataset, dict):
        raise InputError("the dataset must be an object with 'feature', 'points' and 'reference'")
    for key in ("feature", "points", "reference"):
        if key not in dataset:
            raise InputError(f"the dataset has no {key!r}")
    return compare(dataset["feature"], dataset["reference"], submission,
                   dataset["points"] if points is None else points,
                   criterion=dataset.get("criterion", "orthogonal"), units=dataset.get("units", "mm"),
                   coordinates=dataset.get("coordinates", dataset["reference"].get("coordinates", "cartesian"))
                   if isinstance(dataset["reference"], dict) else "cartesian",
                   mpe_length=mpe_length, mpe_angle=mpe_angle, coverage_factor=coverage_factor)
