"""Scoring the exact criteria: ``height``, ``squared_lengths``, ``quadratic_coefficients`` and the paraboloid.

A fit of one of these criteria (:data:`reference.geometry.linear_models.EXACT`)
is scored with two kinds of numbers:

* **the feature's own measures** (separation, tilt, radius difference), the
  same geometric quantities as for the orthogonal fit, against the
  criterion's reference: :func:`compare` runs the geometric comparison of
  :mod:`.core` for them (they do not depend on the criterion);
* **the criterion's own objective excess** (E_T − E_R)/E_R, E the sum the
  criterion minimises, evaluated **exactly in rationals** (python-flint
  ``fmpq``) at the submitted and at the published reference numbers, which
  are decimals or doubles and so exact rationals themselves:

  - ``height`` (seed 002 §3.1, §3.2, §9): Σ_i (h(x_i) − x_{i,d})², the
    vertical offsets along the last coordinate; h is the submitted line
    y = a x + b (from its point and direction), plane z = a x + b y + c (from
    its point and normal, or its coefficients a·x + b·y + c·z + d = 0) or
    paraboloid;
  - ``squared_lengths`` (seed 002 §5.2, eq. 39): Σ_i (|x_i − C|² − r²)²;
  - ``quadratic_coefficients`` (seed 002 §5.3): fᵀWf / fᵀf, the criterion's
    Σ_i (f·w_i)² at the unit coefficient vector of the submitted circle or
    sphere, f ∝ (|C − Ā|² − r², −2(C − Ā), 1), w_i = (1, Y_i, |Y_i|²),
    Y_i = x_i − Ā about the exact mean Ā (as
    :mod:`reference.geometry.quadratic_coefficients` defines the criterion):
    a Rayleigh quotient of rationals, hence rational too — no enclosure is
    needed.

  Every sum is a quadratic form of exact moment matrices (AᵀA, Aᵀb, bᵀb of
  the criterion's design), built once per point set, so the excess is exact
  and only its final conversion to a 50-digit number rounds.

The **paraboloid** z = p1 x² + p2 xy + p3 y² + p4 x + p5 y + p6 has measures of
its own (:func:`compare_paraboloid`):

* ``separation``: the largest vertical separation max |q_T(x, y) − q_R(x, y)|
  between the two surfaces over the **bounding box** of the data's (x, y)
  (a superset of their convex hull, so never smaller than the maximum over
  the hull).  Δq = q_T − q_R is a quadratic with exact rational coefficients;
  the maximum of |Δq| over the box is attained at a vertex, at a stationary
  point of Δq on an edge, or at the interior stationary point (where the
  Hessian of Δq is singular, the stationary set is a line or plane on which
  Δq is constant, which meets the boundary).  All candidates are evaluated
  exactly, so the value is exact.  Its bound: with coefficient half-widths
  h_j and M_j = max over the box of |monomial_j| (x², xy, y², x, y, 1),
  max|Δq| moves by at most Σ h_j M_j when the coefficients move within their
  boxes (the triangle inequality for the maximum norm); the reference's and
  the submission's half-widths give the reference and quantization bounds.
* digits of agreement per coefficient, each against its own magnitude (the
  coefficients carry different units), capped at the digits the reference
  certifies for it.

References
----------
seed 002 (Eberly, least-squares fitting) §3 (height fields), §5.2 (squared
lengths), §5.3 (quadratic coefficients), §9 (paraboloid, eq. 166–169);
docs/conventions.md, "Comparison measures" and "Objective excess".
"""
from __future__ import annotations

from dataclasses import replace
from decimal import Decimal

from flint import fmpq, fmpq_mat
from mpmath import mp

from ..errors import InputError
from ..numerics.arith import exclusive_precision
from ..geometry.linear_models import EXACT
from ..numerics.numbers import to_decimal
from . import measures as M
from .assess import deviation_kind
from .noise import noise_comparison
from .points import PreparedPoints, prepare
from .submission import Parsed, parse_reference, parse_submission, read_value
from .uncertainty import UNDECIDED, decide, overall, standard_uncertainty

__all__ = ["handles", "compare", "compare_paraboloid", "objective", "paraboloid_separation", "OBJECTIVE_TEXT"]

#: what E is in the objective excess (E_T − E_R)/E_R, per criterion scored here (reports and the CLI's table)
OBJECTIVE_TEXT = {
    "height": "Σ h², h the vertical offset along the last coordinate",
    "squared_lengths": "Σ (|X − C|² − r²)²",
    "quadratic_coefficients": "Σ (f·w)² / |f|², w = (1, Y, |Y|²) about the mean",
    # scored by reference.compare.quadric; named here with the other criteria's objectives
    "quadratic_form": "Σ [(x − c)ᵀ A (x − c) − 1]², A = Σ u uᵀ / (a² |u|²) over the principal axes",
}

#: the warning of the orthogonal comparison about Σd², which does not concern these criteria
_ORTHOGONAL_WARNING = "the result's sum of squared distances is smaller than the reference's"
_WARN_EXCESS = fmpq(1, 10**20)


def handles(feature: str, criterion: str) -> bool:
    """Whether (feature, criterion) is scored here (an exact criterion, or any paraboloid)."""
    return (feature, criterion) in EXACT or feature == "paraboloid"


def _q(d) -> fmpq:
    return fmpq(*Decimal(d).as_integer_ratio())


def _mp(q: fmpq):
    return mp.mpf(int(q.p)) / int(q.q)


def _exact_points(P: PreparedPoints):
    """The points in the data's own frame, exactly (centred decimals plus the exact origin)."""
    def make():
        c0 = [_q(c) for c in P.c0]
        return [[_q(v) + c for v, c in zip(row, c0)] for row in P.rows]
    return P._memoised(("algebraic-exact-points",), make)


def _moments(feature, criterion, P):
    """(N, g, bb) = (AᵀA, Aᵀb, bᵀb) of the criterion's design over the points, or (mean, W) for §5.3."""
    def make():
        X = _exact_points(P)
        if criterion == "quadratic_coefficients":
            n = len(X)
            mean = [sum((x[j] for x in X), fmpq(0)) / n for j in range(P.dim)]
            rows = []
            for x in X:
                y = [v - m for v, m in zip(x, mean)]
                rows.extend([fmpq(1)] + y + [sum((v * v for v in y), fmpq(0))])
            Wr = fmpq_mat(n, P.dim + 2, rows)
            return mean, Wr.transpose() * Wr
        model = EXACT[(feature, criterion)]
        design = [model.design(x) for x in X]
        A = fmpq_mat(len(design), model.n_params, [v for a, _ in design for v in a])
        b = fmpq_mat(len(design), 1, [t for _, t in design])
        At = A.transpose()
        return At * A, At * b, (b.transpose() * b)[0, 0]
    return P._memoised(("algebraic-moments", feature, criterion), make)


def _theta(feature, criterion, values, coefficients=None):
    """The criterion's parameters θ (exact) of a parameter set, or None when it has no such form (a vertical line).

    ``values`` are the parsed exact values; ``coefficients`` a plane's [a, b, c, d] as read (exact), when the
    result gave its plane so (its parsed point is only an enclosure's midpoint).
    """
    if criterion == "height":
        if feature == "paraboloid":
            return [_q(v) for v in values["coefficients"]]
        if feature == "plane" and coefficients is not None:
            a, b, c, d = (_q(v) for v in coefficients)
            if c == 0:
                return None
            return [-a / c, -b / c, -d / c]
        p = [_q(v) for v in values["point"]]
        if feature == "line2d":
            dx, dy = (_q(v) for v in values["direction"])
            if dx == 0:
                return None
            a = dy / dx
            return [a, p[1] - a * p[0]]
        nx, ny, nz = (_q(v) for v in values["normal"])
        if nz == 0:
            return None
        a, b = -nx / nz, -ny / nz
        return [a, b, p[2] - a * p[0] - b * p[1]]
    C = [_q(v) for v in values["center"]]
    r = _q(values["radius"]) if "radius" in values else _q(values["diameter"]) / 2
    return C, r


def objective(feature: str, criterion: str, P: PreparedPoints, values: dict, coefficients=None):
    """The criterion's exact objective (fmpq) at a parameter set, or None where it is undefined (see :func:`_theta`)."""
    th = _theta(feature, criterion, values, coefficients)
    if th is None:
        return None
    if criterion == "quadratic_coefficients":
        mean, W = _moments(feature, criterion, P)
        C, r = th
        y = [c - m for c, m in zip(C, mean)]
        f = fmpq_mat(len(y) + 2, 1, [sum((v * v for v in y), fmpq(0)) - r * r] + [-2 * v for v in y] + [fmpq(1)])
        ft = f.transpose()
        return (ft * W * f)[0, 0] / (ft * f)[0, 0]
    N, g, bb = _moments(feature, criterion, P)
    if criterion == "squared_lengths":
        C, r = th
        th = list(C) + [r * r - sum((c * c for c in C), fmpq(0))]
    t = fmpq_mat(len(th), 1, th)
    return (t.transpose() * N * t)[0, 0] - 2 * (t.transpose() * g)[0, 0] + bb


def _objective_block(feature, criterion, P, R, T, coefficients_T=None):
    """(E_T, E_R, excess) as mp numbers (E_T, excess +inf where the criterion is undefined for T), warnings."""
    ER = objective(feature, criterion, P, R.values)
    ET = objective(feature, criterion, P, T.values, coefficients_T)
    warnings = []
    if ET is None:
        what = "line is vertical" if feature == "line2d" else "plane is vertical"
        warnings.append(f"the result's {what}, so its height offsets and the height objective are not defined")
        return mp.inf, _mp(ER), mp.inf, warnings
    if ER == 0:
        excess = mp.zero if ET == 0 else mp.inf
    else:
        x = (ET - ER) / ER
        excess = _mp(x)
        if x < -_WARN_EXCESS:
            warnings.append(f"the result's {criterion.replace('_', ' ')} objective is smaller than the "
                            f"reference's: check that the result was fitted with the dataset's criterion")
    return _mp(ET), _mp(ER), excess, warnings


def _plane_coefficients(submission):
    """A plane result's [a, b, c, d], each read as the submission's numbers rule reads it (exact), or None."""
    params = submission.get("parameters") if isinstance(submission, dict) else None
    if not isinstance(params, dict) or "coefficients" not in params:
        return None
    return [read_value(x, to_decimal(x, "a plane coefficient"), submission.get("numbers"))[0]
            for x in params["coefficients"]]


def _own_words(sentence, criterion):
    """The assessment's sentence with the criterion's objective named for the orthogonal one's Σd²."""
    if sentence is None:
        return None
    return sentence.replace("its sum of squared distances", f"its {criterion.replace('_', ' ')} objective")


def compare(feature, reference, submission, points, *, criterion, units, coordinates, mpe_length, mpe_angle,
            coverage_factor, exhaustive, geometric):
    """:func:`reference.compare.core.compare` for an exact criterion (``geometric`` is that function).

    The measures come from the geometric comparison (criterion ``orthogonal``:
    the measures do not depend on the criterion); the objective, its excess,
    the deviation's kind and the noise's sentence are the criterion's own.
    """
    if feature == "paraboloid":
        return compare_paraboloid(reference, submission, points, criterion=criterion, units=units,
                                  coordinates=coordinates, mpe_length=mpe_length, coverage_factor=coverage_factor)
    if coordinates != "cartesian":
        raise InputError(f"the {criterion} criterion compares Cartesian points, not {coordinates!r} rows")
    P = points if isinstance(points, PreparedPoints) else prepare(feature, points)
    # the measures only: the objective, its excess, the kind and the noise's sentence are the criterion's own
    base = geometric(feature, reference, submission, P, criterion="orthogonal", units=units, mpe_length=mpe_length,
                     mpe_angle=mpe_angle, coverage_factor=coverage_factor, exhaustive=exhaustive,
                     measures_only=True)
    R = parse_reference(feature, reference)
    T = parse_submission(feature, submission)
    with mp.workdps(50):
        ET, ER, excess, warnings = _objective_block(feature, criterion, P, R, T, _plane_coefficients(submission))
        same = R.names == T.names and R.values == T.values and T.convention == "fitref"
        known = len(reference.get("known") or {})
        kind, sentence = (None, None) if same else deviation_kind(feature, excess, ER, P.n, known)
        sentence = _own_words(sentence, criterion)
        B = M.Arith(mp)
        Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
        # None when the reference carries no usable covariance
        noise = noise_comparison(feature, reference, Rm, Tm, {k: m.value for k, m in base.measures.items()},
                                 P, verdict=base.verdict, kind=kind, kind_sentence=sentence)
    kept = tuple(w for w in base.warnings if not w.startswith(_ORTHOGONAL_WARNING))
    return replace(base, criterion=criterion, objective_submission=ET, objective_reference=ER,
                   objective_excess=excess, objective_excess_plane=None, warnings=kept + tuple(warnings),
                   noise=noise, deviation_kind=kind, deviation_assessment=sentence)


# ---------------------------------------------------------------------------------------------- the paraboloid

_MONOMIALS = ("x²", "xy", "y²", "x", "y", "1")


def parse_coefficients(params, who, halfwidths=None, numbers=None) -> Parsed:
    """A paraboloid's ``coefficients`` (:func:`.submission.parse_parameters` for the paraboloid)."""
    if not isinstance(params, dict) or set(params) != {"coefficients"}:
        raise InputError(f"the parameters of a paraboloid in {who} must be exactly 'coefficients' "
                         f"[p1, …, p6] of z = p1 x² + p2 xy + p3 y² + p4 x + p5 y + p6")
    raw = params["coefficients"]
    if not isinstance(raw, (list, tuple)) or len(raw) != 6:
        raise InputError(f"'coefficients' of a paraboloid in {who} must be a list of 6 numbers p1 … p6")
    vals = [to_decimal(x, f"coefficient p{i + 1} in {who}") for i, x in enumerate(raw)]
    read = [read_value(x, v, numbers) for x, v in zip(raw, vals)]
    values = [r[0] for r in read]
    if halfwidths is None:
        hw = [r[1] for r in read]
    else:
        b = halfwidths.get("coefficients") if isinstance(halfwidths, dict) else None
        if not isinstance(b, (list, tuple)) or len(b) != 6:
            raise InputError(f"{who} carries no certified bounds for the 6 coefficients, so no guaranteed "
                             f"comparison is possible")
        hw = [to_decimal(x, f"the bound of coefficient p{i + 1} in {who}") for i, x in enumerate(b)]
        if any(x < 0 for x in hw):
            raise InputError(f"the bound of 'coefficients' in {who} must not be negative")
    kind = "binary64" if all(r[2] == "binary64" for r in read) else "decimal"
    return Parsed("paraboloid", ("coefficients",), {"coefficients": values}, {"coefficients": hw}, "fitref",
                  {"coefficients": kind})


def _quadratic_at(d, x, y):
    return d[0] * x * x + d[1] * x * y + d[2] * y * y + d[3] * x + d[4] * y + d[5]


def paraboloid_separation(d, box):
    """max |Δq| over the box [x0, x1] × [y0, y1] for the exact coefficients d of Δq (fmpq); exact."""
    (x0, x1), (y0, y1) = box
    cands = [(x, y) for x in (x0, x1) for y in (y0, y1)]
    # edges x = const: Δq(y) = d2 y² + (d1 x + d4) y + …, stationary at y = −(d1 x + d4)/(2 d2)
    if d[2] != 0:
        for x in (x0, x1):
            y = -(d[1] * x + d[4]) / (2 * d[2])
            if y0 < y < y1:
                cands.append((x, y))
    if d[0] != 0:
        for y in (y0, y1):
            x = -(d[1] * y + d[3]) / (2 * d[0])
            if x0 < x < x1:
                cands.append((x, y))
    # interior: [2 d0, d1; d1, 2 d2] (x, y) = −(d3, d4)
    det = 4 * d[0] * d[2] - d[1] * d[1]
    if det != 0:
        x = (-2 * d[2] * d[3] + d[1] * d[4]) / det
        y = (-2 * d[0] * d[4] + d[1] * d[3]) / det
        if x0 < x < x1 and y0 < y < y1:
            cands.append((x, y))
    return max(abs(_quadratic_at(d, x, y)) for x, y in cands)


def _monomial_maxima(box):
    (x0, x1), (y0, y1) = box
    X, Y = max(abs(x0), abs(x1)), max(abs(y0), abs(y1))
    return [X * X, X * Y, Y * Y, X, Y, fmpq(1)]


def _bound(halfwidths, Mj):
    return sum((_q(h) * m for h, m in zip(halfwidths, Mj)), fmpq(0))


def _up(q: fmpq):
    """The rational q ≥ 0 rounded up to the current mp precision."""
    v = mp.mpf(int(q.p)) / int(q.q)
    return v * (1 + mp.mpf(2) ** (4 - mp.prec)) if q else mp.zero


@exclusive_precision
def compare_paraboloid(reference, submission, points, *, criterion="height", units="mm", coordinates="cartesian",
                       mpe_length=None, coverage_factor=2):
    """Score a submitted paraboloid against the certified reference (see the module docstring)."""
    from .core import Comparison, Measure, _mpe
    from .explain import dominant_source

    if criterion != "height":
        raise InputError(f"the criterion {criterion!r} is not available for comparing a paraboloid; available: height")
    if coordinates != "cartesian":
        raise InputError(f"the coordinates {coordinates!r} are not available for comparing a paraboloid")
    if not isinstance(coverage_factor, int) or isinstance(coverage_factor, bool) or coverage_factor < 1:
        raise InputError(f"the coverage factor must be a positive integer, got {coverage_factor!r}")
    mpe = _mpe(mpe_length, "the length MPE")
    R = parse_reference("paraboloid", reference)
    T = parse_submission("paraboloid", submission)
    if isinstance(points, PreparedPoints):
        P = points
        if P.dim != 3 or P.coordinates != "cartesian":
            raise InputError(f"the prepared points are {P.coordinates} rows of {P.dim} coordinates, not "
                             f"cartesian rows for comparing a paraboloid")
    else:
        P = prepare("paraboloid", points)
    if P.n < 6:
        raise InputError(f"comparing a paraboloid needs at least 6 data points, got {P.n}")
    X = _exact_points(P)
    box = ((min(x[0] for x in X), max(x[0] for x in X)), (min(x[1] for x in X), max(x[1] for x in X)))
    rq, tq = [_q(v) for v in R.values["coefficients"]], [_q(v) for v in T.values["coefficients"]]
    Mj = _monomial_maxima(box)
    with mp.workdps(50):
        value = _mp(paraboloid_separation([t - r for t, r in zip(tq, rq)], box))
        b_ref = _up(_bound(R.halfwidths["coefficients"], Mj))
        b_q = _up(_bound(T.halfwidths["coefficients"], Mj))
        G = _up(_bound(R.halfwidths["coefficients"], Mj) + _bound(T.halfwidths["coefficients"], Mj))
        u = standard_uncertainty(b_ref, b_q)
        U = coverage_factor * u
        verdict, by_bound = decide(value, U, mpe), decide(value, G, mpe)
        source = dominant_source(b_ref, {"coefficients": b_q} if b_q > 0 else {})
        why = None
        if verdict == UNDECIDED:
            from .core import _up as up_string
            from .explain import why_undecided
            why = why_undecided("separation", value, U, mpe, source, T.read_as, up_string)
        m = Measure("separation", M.LENGTH, value, G, b_ref, b_q, u, U, mpe, verdict, by_bound, source, why)
        warnings = []
        if reference.get("status") not in (None, "certified"):
            warnings.append(f"the reference's status is {reference.get('status')!r}, not 'certified'; the "
                            f"comparison uses the bounds it carries")
        if mpe is not None and U >= mp.mpf(str(mpe)):
            warnings.append(f"the length MPE {mpe:g} is not larger than the expanded uncertainty of the separation, "
                            f"so conformance cannot be shown whatever the result")
        elif verdict is not None and by_bound != verdict:
            warnings.append(f"the separation verdict {verdict!r} rests on the expanded uncertainty; with the "
                            f"guaranteed bound it would be {by_bound!r}")
        ET, ER, excess, owarn = _objective_block("paraboloid", "height", P, R, T)
        warnings += owarn
        digits = []
        for t, r, h in zip(tq, rq, R.halfwidths["coefficients"]):
            scale = abs(_mp(r)) or mp.one
            cap = mp.log10(scale / mp.mpf(str(h))) if h > 0 else mp.mpf(45)
            err = abs(_mp(t - r))
            lre = cap if err == 0 else min(cap, -mp.log10(err / scale))
            digits.append(f"{float(max(lre, 0)):.1f}")
        same = R.values == T.values
        kind, sentence = (None, None) if same else deviation_kind("paraboloid", excess, ER, P.n)
        sentence = _own_words(sentence, "height")
    return Comparison(
        feature="paraboloid", criterion="height", units=units, measures={"separation": m},
        digits={"coefficients": digits}, objective_submission=ET, objective_reference=ER, objective_excess=excess,
        objective_excess_plane=None, coverage_factor=coverage_factor, verdict=overall([verdict]),
        warnings=tuple(warnings), normalised={"coefficients": [_mp(t) for t in tq]},
        deviation_kind=kind, deviation_assessment=sentence)
