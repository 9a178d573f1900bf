"""Scoring an ellipse or ellipsoid (seed 002 §6.1's quadratic-form criterion) against its certified reference.

Measures, each with a guaranteed bound and a verdict as for the other features:

* ``separation``: the distance between the centres, |c_T − c_R|; the reference's contribution to the bound is
  the norm of the centre's bounds vector, the submission's the norm of its quantization half-widths;
* ``tilt`` (ellipse: of the major axis) or ``tilt_1``, ``tilt_2``, ``tilt_3`` (ellipsoid: of each principal axis,
  in the order of the semi-axes): the angle between the two lines, sign-free,
  atan2(|u_T × u_R|, |u_T · u_R|) of the normalised directions.  A published direction within ε (the norm of its
  bounds vector) of a unit vector is within asin(ε) of it in angle, and angles between lines obey the triangle
  inequality, so asin(ε) bounds each side's contribution;
* ``semi_axis_1`` … : the semi-axis differences |a_T − a_R|, bounded by the entries' own bounds.

The objective excess (E_T − E_R)/E_R of the criterion is evaluated in mpmath at 60 digits from the exact decimal
points: for ``quadratic_form`` E = Σ[(x − c)ᵀ A (x − c) − 1]² with A = Σ_m u_m u_mᵀ / (a_m² |u_m|²) (the minor
axis of an ellipse is the major one turned by 90°), for ``orthogonal`` E = Σ d_i² with each foot point's root
found by Newton's method (:func:`reference.geometry.quadric_distance.foot_root`) in the frame of the normalised
directions.

References
----------
seed 002 §6.1; docs/conventions.md, "Ellipses and ellipsoids".
"""
from __future__ import annotations

from decimal import Decimal

from mpmath import mp

from ..errors import InputError
from ..numerics.numbers import to_decimal
from .points import PreparedPoints, prepare
from .submission import read_value
from .uncertainty import UNDECIDED, decide, overall, standard_uncertainty

__all__ = ["handles", "compare_quadric", "parse_quadric", "NAMES", "MEASURE_NAMES"]

NAMES = {"ellipse": ("center", "semi_axes", "axis"), "ellipsoid": ("center", "semi_axes", "axes")}
#: the measures reported, in order (the catalogue lists them)
MEASURE_NAMES = {"ellipse": ("separation", "tilt", "semi_axis_1", "semi_axis_2"),
                 "ellipsoid": ("separation", "tilt_1", "tilt_2", "tilt_3", "semi_axis_1", "semi_axis_2", "semi_axis_3")}
_DIM = {"ellipse": 2, "ellipsoid": 3}


def handles(feature: str) -> bool:
    return feature in NAMES


def parse_quadric(feature, params, who, numbers=None, halfwidths=None):
    """(values, half-widths) as Decimal lists per canonical name, checked, for a submission or a reference."""
    d = _DIM[feature]
    if not isinstance(params, dict):
        raise InputError(f"the parameters of {who} must be an object of named values")
    names = NAMES[feature]
    extra = sorted(set(params) - set(names))
    if extra:
        raise InputError(f"unknown parameter {extra[0]!r} for an {feature} in {who}; expected "
                         f"{', '.join(names)}")
    lengths = {"center": d, "semi_axes": d, "axis": 2, "axes": 9}
    values, hw = {}, {}
    for name in names:
        if name not in params:
            raise InputError(f"{who} is missing the parameter {name!r} of an {feature}")
        raw = params[name]
        n = lengths[name]
        if name == "axes" and isinstance(raw, (list, tuple)) and len(raw) == 3 \
                and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in raw):
            raw = [x for r in raw for x in r]      # three rows of three: the same axes, row after row
        if not isinstance(raw, (list, tuple)) or len(raw) != n:
            raise InputError(f"{name!r} of an {feature} in {who} must be a list of {n} numbers"
                             + (" (or three rows of three)" if name == "axes" else ""))
        vals = [to_decimal(x, f"entry {i + 1} of {name!r} in {who}") for i, x in enumerate(raw)]
        if name == "semi_axes" and any(v <= 0 for v in vals):
            raise InputError(f"the semi-axes of an {feature} in {who} must be positive")
        if halfwidths is None:
            read = [read_value(x, v, numbers) for x, v in zip(raw, vals)]
            values[name] = [r[0] for r in read]
            hw[name] = [r[1] for r in read]
        else:
            values[name] = vals
            b = halfwidths.get(name)
            if not isinstance(b, (list, tuple)) or len(b) != n:
                raise InputError(f"the reference's bounds lack {name!r}")
            hw[name] = [to_decimal(x, f"the bound of {name!r}") for x in b]
    rows = [values["axis"]] if feature == "ellipse" else [values["axes"][3 * m : 3 * m + 3] for m in range(3)]
    if any(all(v == 0 for v in r) for r in rows):
        raise InputError(f"an axis of the {feature} in {who} has zero length")
    return values, hw


def _m(x):
    return mp.mpf(str(x)) if isinstance(x, Decimal) else mp.mpf(x)


def _norm(v):
    return mp.sqrt(mp.fsum(_m(x) ** 2 for x in v))


def _dirs(feature, values):
    if feature == "ellipse":
        u = [_m(x) for x in values["axis"]]
        return [u, [-u[1], u[0]]]
    a = [_m(x) for x in values["axes"]]
    return [a[3 * m : 3 * m + 3] for m in range(3)]


def _dir_bounds(feature, hw):
    if feature == "ellipse":
        e = _norm(hw["axis"])
        return [e, e]
    return [_norm(hw["axes"][3 * m : 3 * m + 3]) for m in range(3)]


def _dir_halfwidths(feature, hw):
    """The quantization half-widths of each principal direction's components (the ellipse's minor axis: the major's,
    swapped)."""
    if feature == "ellipse":
        h = [_m(x) for x in hw["axis"]]
        return [h, [h[1], h[0]]]
    a = [_m(x) for x in hw["axes"]]
    return [a[3 * m : 3 * m + 3] for m in range(3)]


def _angle(u, v):
    nu, nv = mp.sqrt(mp.fsum(x * x for x in u)), mp.sqrt(mp.fsum(x * x for x in v))
    u = [x / nu for x in u]
    v = [x / nv for x in v]
    dot = abs(mp.fsum(x * y for x, y in zip(u, v)))
    if len(u) == 2:
        cross = abs(u[0] * v[1] - u[1] * v[0])
    else:
        cross = mp.sqrt((u[1] * v[2] - u[2] * v[1]) ** 2 + (u[2] * v[0] - u[0] * v[2]) ** 2
                        + (u[0] * v[1] - u[1] * v[0]) ** 2)
    return mp.atan2(cross, dot)


def _asin_bound(eps, length=mp.one):
    r = eps / (length - eps) if eps < length else mp.inf
    return mp.asin(r) if r < 1 else mp.pi / 2


def _tilt_quantization(u, h):
    """A bound on the angle between u and any u + e with |e_i| ≤ h_i: only e's part across u turns it.

    |e⊥| ≤ Σ h_i |ê_i⊥| = Σ h_i √(1 − û_i²) (the triangle inequality over the components) and |u + e| ≥ |u| − |h|,
    so sin θ ≤ Σ h_i √(1 − û_i²) / (|u| − |h|): a box long along u itself hardly tilts it.
    """
    length = mp.sqrt(mp.fsum(x * x for x in u))
    spread = mp.fsum(hi * mp.sqrt(max(mp.zero, 1 - (x / length) ** 2)) for x, hi in zip(u, h))
    room = length - _norm(h)
    if room <= 0:
        return mp.pi / 2
    r = spread / room * (1 + mp.mpf(2) ** -150)
    return mp.asin(r) if r < 1 else mp.pi / 2


def objective(feature, P: PreparedPoints, values) -> "mp.mpf":
    """Σ[(x − c)ᵀ A (x − c) − 1]² over the prepared points (mpmath, current precision)."""
    d = _DIM[feature]
    c = [_m(x) for x in values["center"]]
    semi = [_m(x) for x in values["semi_axes"]]
    dirs = _dirs(feature, values)
    A = [[mp.fsum(dirs[m][j] * dirs[m][k] / (semi[m] ** 2 * mp.fsum(x * x for x in dirs[m])) for m in range(d))
          for k in range(d)] for j in range(d)]
    total = []
    c = [c[j] - mp.mpf(str(P.c0[j])) for j in range(d)]          # in the points' centred frame
    for row in P.rows:
        y = [mp.mpf(str(row[j])) - c[j] for j in range(d)]
        g = mp.fsum(y[j] * A[j][k] * y[k] for j in range(d) for k in range(d)) - 1
        total.append(g * g)
    return mp.fsum(total)


def orthogonal_objective(feature, P: PreparedPoints, values) -> "mp.mpf":
    """Σ d_i² of the orthogonal distances (the foot-point root of :mod:`reference.geometry.quadric_distance`, mpmath)."""
    import numpy as np

    from ..geometry.quadric_distance import distance_terms
    from ..numerics.arith import MP

    d = _DIM[feature]
    c = [_m(x) - mp.mpf(str(P.c0[j])) for j, x in enumerate(values["center"])]
    dirs = [[x / _norm(u) for x in u] for u in _dirs(feature, values)]
    rows = P.mp_points()
    Y = [np.array([mp.fsum(dirs[j][k] * (r[k] - c[k]) for k in range(d)) for r in rows], dtype=object)
         for j in range(d)]
    _, phi, _, _ = distance_terms(Y, [_m(x) for x in values["semi_axes"]], MP, 0)
    return mp.fsum(phi)


def compare_quadric(feature, reference, submission, points, *, criterion="quadratic_form", units="mm",
                    coordinates="cartesian", mpe_length=None, mpe_angle=None, coverage_factor=2):
    """Score a submitted ellipse or ellipsoid against the certified reference (see the module docstring)."""
    from .core import Comparison, Measure, _mpe
    from . import measures as M
    from .assess import deviation_kind
    from .explain import dominant_source

    if criterion not in ("orthogonal", "quadratic_form"):
        raise InputError(f"the criterion {criterion!r} is not available for comparing an {feature}; "
                         f"available: orthogonal, quadratic_form")
    if coordinates != "cartesian":
        raise InputError(f"the coordinates {coordinates!r} are not available for comparing an {feature}")
    if not isinstance(coverage_factor, int) or isinstance(coverage_factor, bool) or coverage_factor < 1:
        raise InputError(f"the coverage factor must be a positive integer, got {coverage_factor!r}")
    mpes = {M.LENGTH: _mpe(mpe_length, "the length MPE"), M.ANGLE: _mpe(mpe_angle, "the angle MPE")}
    if not isinstance(reference, dict) or "parameters" not in reference:
        raise InputError("the reference must be an object with 'parameters' and 'bounds'")
    Rv, Rh = parse_quadric(feature, reference["parameters"], "the reference", halfwidths=reference.get("bounds") or {})
    if not isinstance(submission, dict) or "parameters" not in submission:
        raise InputError("the result has no 'parameters' object")
    if submission.get("feature", feature) != feature:
        raise InputError(f"the result is for a {submission.get('feature')}, but the dataset holds an {feature}")
    Tv, Th = parse_quadric(feature, submission["parameters"], "the result", numbers=submission.get("numbers"))
    P = points if isinstance(points, PreparedPoints) else prepare(feature, points)
    d = _DIM[feature]
    with mp.workdps(60):
        raw = []   # (name, kind, value, reference bound, quantization bound)
        dc = [_m(t) - _m(r) for t, r in zip(Tv["center"], Rv["center"])]
        raw.append(("separation", M.LENGTH, mp.sqrt(mp.fsum(x * x for x in dc)), _norm(Rh["center"]),
                    _norm(Th["center"])))
        dR, dT = _dirs(feature, Rv), _dirs(feature, Tv)
        bR, bT = _dir_bounds(feature, Rh), _dir_bounds(feature, Th)
        count = 1 if feature == "ellipse" else 3
        for m in range(count):
            name = "tilt" if feature == "ellipse" else f"tilt_{m + 1}"
            raw.append((name, M.ANGLE, _angle(dT[m], dR[m]), _asin_bound(bR[m]),
                        _tilt_quantization(dT[m], _dir_halfwidths(feature, Th)[m])))
        for m in range(d):
            raw.append((f"semi_axis_{m + 1}", M.LENGTH, abs(_m(Tv["semi_axes"][m]) - _m(Rv["semi_axes"][m])),
                        _m(Rh["semi_axes"][m]), _m(Th["semi_axes"][m])))
        measures, verdicts = {}, []
        for name, kind, value, b_ref, b_q in raw:
            G = b_ref + b_q
            u = standard_uncertainty(b_ref, b_q)
            U = coverage_factor * u
            mpe = mpes[kind]
            verdict, by_bound = decide(value, U, mpe), decide(value, G, mpe)
            entry = "center" if name == "separation" else "semi_axes" if name.startswith("semi") else NAMES[feature][2]
            source = dominant_source(b_ref, {entry: b_q} if b_q > 0 else {})
            measures[name] = Measure(name, kind, value, G, b_ref, b_q, u, U, mpe, verdict, by_bound, source, None)
            verdicts.append(verdict)
        fn = objective if criterion == "quadratic_form" else orthogonal_objective
        ER, ET = fn(feature, P, Rv), fn(feature, P, Tv)
        excess = (ET - ER) / ER if ER != 0 else (mp.zero if ET == 0 else mp.inf)
        digits = {}
        for name in NAMES[feature]:
            out = []
            for t, r, h in zip(Tv[name], Rv[name], Rh[name]):
                scale = max(abs(_m(r)), mp.one) if name in ("axis", "axes") else (abs(_m(r)) or mp.one)
                cap = mp.log10(scale / _m(h)) if h > 0 else mp.mpf(45)
                err = abs(_m(t) - _m(r))
                lre = cap if err == 0 else min(cap, -mp.log10(err / scale))
                out.append(f"{float(max(lre, 0)):.1f}")
            digits[name] = out
        warnings = []
        if reference.get("status") not in (None, "certified"):
            warnings.append(f"the reference's status is {reference.get('status')!r}, not 'certified'; the "
                            f"comparison uses the bounds it carries")
        same = Rv == Tv
        kind, sentence = (None, None) if same else deviation_kind(feature, excess, ER, P.n)
        if sentence is not None and criterion == "quadratic_form":
            sentence = sentence.replace("its sum of squared distances", "its quadratic form objective")
    return Comparison(
        feature=feature, criterion=criterion, units=units, measures=measures, digits=digits,
        objective_submission=ET, objective_reference=ER, objective_excess=excess, objective_excess_plane=None,
        coverage_factor=coverage_factor, verdict=overall(verdicts), warnings=tuple(warnings),
        normalised={k: [_m(x) for x in v] for k, v in Tv.items()}, deviation_kind=kind,
        deviation_assessment=sentence)
