"""The certified reference fit: ``fit(feature, points, ...) -> FitResult``.

Pipeline (docs/architecture.md; the reference's bound: docs/conventions.md, "The reference and its bound"):

1. the points are taken as exact decimals and shifted to an exact decimal
   origin near their centroid;
2. every starting value the feature proposes (closed forms, seed 002) is
   solved in float64, and the lowest minimum kept; on ill-conditioned data more
   starts are tried around it, so that a spurious local minimum is not taken;
3. Newton's method polishes it in mpmath at a working precision well above
   the target (on well-conditioned data first in double-double balls, to a
   centre for the certificate: ``_ddb_route``);
4. Krawczyk's test (:mod:`reference.fitting.certify`) encloses the exact minimiser,
   and the enclosure is mapped to the canonical parameters, whose published
   decimal values carry bounds that include their own rounding;
5. sensitivities by implicit differentiation and the propagated covariance
   (:mod:`reference.fitting.sensitivity`) complete the record.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from decimal import Decimal, Inexact, localcontext

import flint
import gmpy2
import numpy as np
from mpmath import iv, mp

from . import sensitivity
from ..numerics import fastiv
from ..numerics.arith import (ARB, F64, GM, IV, MP, arb_precision, arb_to_iv, exclusive_precision, gm_precision,
                              iv_hi, iv_lo, to_mp)
from .certify import FastEvaluators, krawczyk, krawczyk_balls
from ..errors import InputError, UnknownFeatureError, a_or_an
from ..geometry import CONTACT_PAIRS, FIT_FEATURES, get_feature
from ..geometry.moments import MomentData
from ..numerics.numbers import (ScaledRows, bound_string, centre_scaled, centroid, decimal_or_none, decimals_for, fixed,
                                scaled_decimals, to_decimal)
from .solver import _evaluate, polish, polish_ddb, solve_from, solve_starts, subsample

__all__ = ["FitResult", "fit", "prepare_points", "STATUS_MESSAGES"]

# below this scaled condition number the polish holds Newton's matrix at its float64
# value (each step then gains at least ~5 digits; see reference.fitting.solver.polish)
SIMPLIFIED_NEWTON_CONDITION = 1e10

#: the double-double route is tried below this scaled condition number: above it the two steps stop short of
#: their noise (the second step is ~κu times the first) and the route would only cost time (it took every
#: committed dataset up to 1.2e3, none from 4.9e5)
DDB_CONDITION = 1e5
#: the double-double route's certificate is used only when every half-width of its box is within
#: 10^(this − working digits) of the parameter's scale (the MPFR route's boxes: 10^(1−dps) to 10^(2−dps))
DDB_BOX_DIGITS = 4
#: and only when no bound owes more than this fraction to the box's width: a bound is |string − box| rounded up
#: to 2 digits, so a box as wide as the MPFR route's within a factor of a few changes its string with
#: probability below ~100× this (a parameter the data fix exactly has a bound that is all box: MPFR route)
DDB_BOX_SHARE = 1e-7

STATUS_MESSAGES = {
    "certified": "the minimiser is enclosed and every parameter carries a verified bound",
    "uncertified": "a minimiser was found but its enclosure could not be verified to the requested digits",
    "not-a-minimum": "the solution is a stationary point whose Hessian is not positive definite",
    "not-converged": "the iteration did not converge",
}


@dataclass(frozen=True)
class FitResult:
    """An immutable certified reference fit (cf. scipy's ``OptimizeResult``)."""

    feature: str
    criterion: str
    n_points: int
    parameters: dict            # canonical, decimal strings
    bounds: dict                # same shape, decimal strings: |error| ≤ bound
    certified_digits: int
    rms_residual: str
    objective: str              # Σ d² at the published solution's enclosure midpoint
    condition: float            # scaled condition number of the Hessian
    status: str
    message: str
    covariance: list            # canonical covariance, rows/cols as covariance_parameters
    covariance_parameters: tuple
    sigma: float                # coordinate standard uncertainty used
    sigma_source: str           # "stated" or "residuals"
    working_digits: int
    starts: int
    distinct_minima: int
    mode: str | None
    ill_conditioned: bool
    warnings: tuple = ()
    coordinates: str = "cartesian"  # or "polar": rows d, φ, θ from a scanner at the origin
    known: dict = field(default_factory=dict)  # canonical entries held at given values
    noise_in: tuple = ()            # data coordinates σ applies to (empty: all)
    # contact-based criteria (reference.fitting.contact): "global" or "local", and the contacts' record
    optimality: str | None = None
    contact: dict = field(default_factory=dict)
    trace: tuple = field(default=(), repr=False)
    # for reuse by sensitivities, datasets and comparison (not serialised)
    internal: dict = field(default_factory=dict, repr=False, compare=False)

    def to_dict(self, include_trace: bool = False) -> dict:
        out = {
            "feature": self.feature,
            "criterion": self.criterion,
            "n_points": self.n_points,
            "parameters": self.parameters,
            "bounds": self.bounds,
            "certified_digits": self.certified_digits,
            "rms_residual": self.rms_residual,
            "objective": self.objective,
            "condition": f"{self.condition:.3e}",
            "status": self.status,
            "message": self.message,
            "covariance": {
                "parameters": list(self.covariance_parameters),
                "sigma": f"{self.sigma:.6e}",
                "sigma_source": self.sigma_source,
                "matrix": [[f"{x:.6e}" for x in row] for row in self.covariance],
            },
            "working_digits": self.working_digits,
            "starts": self.starts,
            "distinct_minima": self.distinct_minima,
            "ill_conditioned": self.ill_conditioned,
            "warnings": list(self.warnings),
        }
        if self.coordinates != "cartesian":
            out["coordinates"] = self.coordinates
        if self.known:
            out["known"] = dict(self.known)
        if self.noise_in:
            out["covariance"]["noise_in"] = list(self.noise_in)
        if self.optimality is not None:
            del out["condition"]            # no Hessian: the optimum is a vertex of the contacts' constraints
            out["optimality"] = self.optimality
            out["contacts"] = dict(self.contact)
        if include_trace:
            out["trace"] = [s.__dict__ for s in self.trace]
        return out


def prepare_points(points, dim: int, centre: bool = True):
    """Exact decimals, their exact origin c0, the centred decimals and float64 copies.

    With ``centre=False`` the origin is 0: the data's own frame is kept.
    """
    dec, c0, centred, X64 = _prepare(points, dim, centre)
    return dec(), c0, centred.decimals() if isinstance(centred, ScaledRows) else centred, X64


def _prepare(points, dim: int, centre: bool):
    """(the Decimal rows as a call, c0, the centred rows, float64 copies): :func:`prepare_points` for ``fit``.

    Plain decimal strings with one number of places (:func:`~reference.numerics.numbers.scaled_decimals`)
    are read as integers over a power of ten: c0 from their exact integer column
    sums (:func:`~reference.numerics.numbers.centroid_of_sums`, the same decimals
    as :func:`~reference.numerics.numbers.centroid`), the centred rows as
    :class:`~reference.numerics.numbers.ScaledRows` (the same exact values as
    the Decimal subtraction, which builds its Decimals only when asked) and the
    floats by one correctly rounded division each (``float`` of the Decimal).
    Any other input is read value by value, with its sentence for bad input.
    """
    try:
        rows = list(points)
    except TypeError:
        raise InputError("the points must be a list of coordinate rows") from None
    if not rows:
        raise InputError("there are no points")
    listed, regular = [], True
    for row in rows:
        try:
            vals = list(row)
        except TypeError:
            listed.append(row)      # _read_decimals says which point and why
            regular = False
            continue
        regular = regular and len(vals) == dim
        listed.append(vals)
    scaled = scaled_decimals(listed) if regular else None
    if scaled is None:
        dec = _read_decimals(listed, dim)
        c0 = centroid(dec) if centre else [Decimal(0)] * dim
        with localcontext() as ctx:
            # the shift must be exact: enough digits, and a trap if it ever is not
            ctx.prec = 10000
            ctx.traps[Inexact] = True
            centred = [[x - c for x, c in zip(p, c0)] for p in dec]
        X64 = np.array([[float(x) for x in p] for p in centred])
        return (lambda: dec), c0, centred, X64
    N, k = scaled
    if centre:
        c0, centred = centre_scaled(N, k)
    else:
        c0, centred = [Decimal(0)] * dim, ScaledRows(N, k)
    return (lambda: [[Decimal(v) for v in row] for row in listed]), c0, centred, centred.floats()


def _read_decimals(rows, dim):
    """The rows as exact Decimals, value by value (the first bad point or coordinate raises its sentence)."""
    dec = []
    for i, row in enumerate(rows, 1):
        try:
            vals = list(row)
        except TypeError:
            raise InputError(f"point {i} is not a list of coordinates") from None
        if len(vals) != dim:
            raise InputError(f"point {i} has {len(vals)} coordinates, expected {dim}")
        row_dec = [decimal_or_none(v) for v in vals]
        if None in row_dec:
            row_dec = [to_decimal(v, f"coordinate {j + 1} of point {i}") for j, v in enumerate(vals)]
        dec.append(row_dec)
    return dec


class _Data:
    """The centred decimal points in each arithmetic, converted once per precision.

    ``centred`` is a list of Decimal rows or :class:`~reference.numerics.numbers.ScaledRows`;
    from the latter MPFR, Arb, float64 intervals (and the double-double balls of
    :mod:`reference.fitting.sensitivity`) convert the exact integers instead of
    the Decimals, to the same numbers: N/10^k in MPFR is one correctly rounded
    division of exact operands (what ``mpfr(str)`` rounds to), in Arb the ball of
    the same rational (``fmpq`` reduces it), and the float64 intervals enclose
    the same correctly rounded floats.
    """

    def __init__(self, centred):
        self.centred = centred
        self.scaled = centred if isinstance(centred, ScaledRows) else None
        self._cache = {}

    def _get(self, key, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def _rows(self):
        return self.scaled.decimals() if self.scaled is not None else self.centred

    def mp(self):
        return self._get(("mp", mp.prec), lambda: MP.array(self._rows()))

    def gm(self):
        def make():
            with gm_precision(mp.prec):
                if self.scaled is not None:
                    ints = self.scaled.numerators.astype(object)
                    return np.frompyfunc(gmpy2.div, 2, 1)(ints, gmpy2.mpfr(self.scaled.denominator))
                return GM.array(self.centred)
        return self._get(("gm", mp.prec), make)

    def iv(self):
        return self._get(("iv", iv.prec), lambda: IV.array(self._rows()))

    def arb(self):
        def make():
            with arb_precision(iv.prec):
                if self.scaled is not None:
                    D = self.scaled.denominator
                    ints = self.scaled.numerators.astype(object)
                    return np.frompyfunc(lambda v: flint.arb(flint.fmpq(v, D)), 1, 1)(ints)
                return ARB.array(self.centred)
        return self._get(("arb", iv.prec), make)

    def fiv(self):
        def make():
            if self.scaled is not None:
                x = self.scaled.floats()
                return fastiv.FIV(fastiv._dn(x), fastiv._up(x))     # what fastiv.from_decimals makes of them
            return fastiv.from_decimals(self.centred)
        return self._get(("fiv",), make)

    def ddb(self):
        """The points as double-double balls (:mod:`reference.numerics.ddball`), for the double-double polish."""
        from ..numerics.ddball import DDB

        return self._get(("ddb",), lambda: DDB.array(self.centred))

    def fiv_backend(self):
        """The float64-interval backend for these points: sines and cosines of their bearings enclosed once."""
        return self._get(("fiv-backend",), fastiv.FIVB.remembering)


def _fast_evaluators(feat, chart, data: _Data, seen: dict | None = None) -> FastEvaluators:
    """F(c) in Arb at the working precision, J(X) in float64 intervals (see reference.fitting.certify).

    With ``seen`` (a dict), the enclosure of E(c) that the same Arb evaluation
    yields is kept there as ``seen["E"]`` (an iv interval), for the published objective.
    """

    def gradient(c):
        with arb_precision(iv.prec):
            E, F, _ = feat.system([ARB.number(x) for x in c], chart, data.arb(), ARB, 1)
            if seen is not None:
                seen["E"] = arb_to_iv(E)
            return [arb_to_iv(f) for f in F]

    def jacobian(box):
        _, _, J = feat.system([fastiv.fiv(b) for b in box], chart, data.fiv(), data.fiv_backend(), 2)
        return fastiv.fiv(J)

    return FastEvaluators(gradient, jacobian)


def _distinct(feature, sols, best, X):
    scale = max(float(np.max(np.abs(X))), 1e-300)
    reps = []
    for s in sols:
        if not s.converged:
            continue
        if s.objective > best.objective * (1 + 1e-6) + 1e-24 * scale**2:
            continue
        v = feature.comparable(s.q, s.chart)
        if all(np.max(np.abs(v - r)) > 1e-6 * max(1.0, np.max(np.abs(r))) for r in reps):
            reps.append(v)
    return max(1, len(reps))


def _scaled_condition(H) -> float:
    d = np.sqrt(np.maximum(np.abs(np.diag(H)), 1e-300))
    Hs = H / np.outer(d, d)
    try:
        s = np.linalg.svd(Hs, compute_uv=False)
    except np.linalg.LinAlgError:
        return math.inf
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def _ndim_width(feature, points):
    """(points, their number of coordinates) for an n-D feature (issue 15), else (points, None)."""
    from ..geometry import NDIM_FEATURES

    if feature not in NDIM_FEATURES:
        return points, None
    try:
        points = list(points)
        return points, len(list(points[0]))
    except (TypeError, IndexError):
        return points, None         # prepare_points says what is wrong with the points


@exclusive_precision
def fit(
    feature: str,
    points,
    *,
    criterion: str = "orthogonal",
    coordinates: str = "cartesian",
    radius=None,
    digits: int = 30,
    sigma=None,
    seed: int = 0,
    dimension: int | None = None,
) -> FitResult:
    """Certified least-squares fit of ``feature`` to ``points``.

    Parameters
    ----------
    feature : str
        One of :data:`reference.geometry.FIT_FEATURES`.
    points : sequence of sequences
        Coordinates as decimal strings, ints or floats (a float is taken at its
        shortest repr).  Taken as exact.
    criterion : str
        ``"orthogonal"`` (default); ``"directional"`` for spheres scanned from
        the origin (seed 000 §3); for ``circle3d``, ``"projected"``; the exact
        criteria of :mod:`reference.fitting.linear` and :mod:`reference.fitting.eigen`:
        ``"height"`` (line2d, plane, paraboloid), ``"squared_lengths"`` and
        ``"quadratic_coefficients"`` (circle2d, sphere); where a
        feature's module registers one, ``"minimum_zone"``,
        ``"minimum_circumscribed"`` or ``"maximum_inscribed"``: the contact-based
        fit of :mod:`reference.fitting.contact` (no covariance; ``optimality``).
    coordinates : str
        ``"cartesian"`` (default) or ``"polar"``: rows ``d φ θ`` (range, azimuth,
        elevation from the x-y plane, radians) from a scanner at the origin
        (seed 000 eq. 3.1.1).  Range data are fitted in the scanner's frame and
        their covariance propagates range noise only (seed 000 §2.3).
    radius : decimal string or number, optional
        A known radius, held fixed (range-data spheres: seed 000's case); the
        result still gives the canonical ``radius``, and ``known`` records it.
    digits : int
        Significant digits to certify (default 30).
    sigma : float, optional
        Coordinate standard uncertainty for the covariance (the range's, for
        range data); estimated from the residuals when omitted.
    seed : int
        Seed of the extra starts on ill-conditioned data (reproducibility).
    dimension : int, optional
        A ``flat``'s dimension k (1 to n − 2 for points of n coordinates); required for a flat, refused otherwise.
    """
    if feature not in FIT_FEATURES:
        raise UnknownFeatureError(f"unknown feature {feature!r}; known features: {', '.join(sorted(FIT_FEATURES))}")
    points, width = _ndim_width(feature, points)
    if dimension is not None and feature != "flat":
        raise InputError(f"a dimension is given for {a_or_an(feature)}, but only a flat takes one")
    feat = get_feature(feature, criterion, coordinates, dim=width,
                       k=dimension if width is not None or dimension is not None else None)
    if (feature, criterion) in CONTACT_PAIRS:       # minimum zone, circumscribed, inscribed (issue 14)
        from .contact import contact_fit
        return contact_fit(feature, points, criterion=criterion, coordinates=coordinates, radius=radius,
                           digits=digits, sigma=sigma)
    if radius is not None:
        feat = feat.with_known(radius=radius)
    if not isinstance(digits, int) or isinstance(digits, bool) or not 1 <= digits <= 200:
        raise InputError(f"digits must be an integer from 1 to 200, got {digits!r}")
    if sigma is not None:
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise InputError(f"sigma must be a positive number, got {sigma!r}")
    if getattr(feat, "exact_route", None) is not None:
        # linear least squares or a smallest eigenvector, from exact sums (issue 15)
        from .linear import fit_exact

        return fit_exact(feat, points, digits=digits, sigma=sigma)
    _, c0, centred, X = _prepare(points, feat.dim, feat.centred)
    feat.check_points(X)
    n = X.shape[0]
    size = max(float(np.max(np.abs(X))), 1e-300)

    # line2d, line3d, plane: one exact pass over the points, every later stage from their moments
    rows = feat.point_moments(centred, X) if hasattr(feat, "point_moments") else centred
    Xf, Xs = (X, subsample(X)) if rows is centred else (rows.in_backend(F64), None)

    # --- float64: several starts, keep the lowest minimum -----------------
    sols = solve_starts(feat, Xf, feat.initial_estimates(X), size, Xs)
    good = [s for s in sols if np.isfinite(s.objective)]
    if not good:
        return _failure(feat, criterion, n, "not-converged", "no starting value led to a finite objective", (), coordinates)
    best = min(good, key=lambda s: s.objective)
    cond = _scaled_condition(best.hessian)
    ill = not (cond < 1e8)
    if ill or not best.converged:
        rng = np.random.default_rng(seed)
        base = feat.canonical_f64(best.q, best.chart)
        for _ in range(12):
            s = solve_from(feat, Xf, feat.perturb(base, rng, size), size, Xs)
            sols.append(s)
            if np.isfinite(s.objective) and s.objective < best.objective * (1 - 1e-12):
                best = s
        cond = _scaled_condition(best.hessian)
        ill = not (cond < 1e8)
    distinct = _distinct(feat, sols, best, X)
    # restate the best in its conventional sign and mode
    params = feat.orient(feat.canonical_f64(best.q, best.chart))
    chart = feat.chart_for(params)
    q64 = feat.from_canonical(params, chart)
    scales = feat.scales(q64, size)
    warnings = []
    if distinct > 1:
        warnings.append(f"{distinct} distinct minima with nearly the same objective were found; the lowest is reported")

    # --- mpmath polish and interval certification ---------------------------
    trace = list(best.trace)
    data = _Data(centred) if rows is centred else MomentData(rows)
    outcome = None
    alt = feat.cusp_variant(q64, chart, X)
    if alt is not None:
        # the float64 fit stopped where a scan ray touches the sphere: there E has a cusp, which
        # defeats Newton's method, so certify the Lagrange conditions on that limb first
        # (reference.geometry.sphere_directional.SphereDirectionalCusp); the usual route if that fails
        feat_c, q_c = alt
        got = _polish_and_certify(feat_c, q_c, chart, feat_c.scales(q_c, size), X, data, digits, math.inf, c0, trace)
        if got[0] == "ok" and got[1]["status"] == "certified":
            feat, outcome = feat_c, got
            warnings.append(feat_c.describe_cusp())
    if outcome is None:
        outcome = _polish_and_certify(feat, q64, chart, scales, Xf, data, digits, cond, c0, trace)
    if outcome[0] == "fail":
        status, why = outcome[1], outcome[2]
        if status == "not-converged" and not best.converged and feat.explain_failure(q64, chart, X) is None:
            falling = [s.objective for s in best.trace if s.phase == "float64"]
            if len(falling) > 1 and falling[-1] < falling[0]:
                why += (f"; the objective was still falling after {len(falling)} float64 steps and every "
                        f"Newton step, so these points may have no minimum near any start (a nearly degenerate "
                        f"{feature})")
        return _failure(feat, criterion, n, status, why, trace, coordinates)
    result = outcome[1]
    status = result.pop("status")
    message = result.pop("message")
    q_final = result.pop("q")
    certificate = result.pop("certificate")
    ball_hessian = result.pop("ball_hessian", None)     # only from the double-double route
    # --- sensitivities and covariance ---------------------------------------
    # the conditioning reported is that of the certified minimiser, in the chart it
    # was certified in: it does not depend on which float64 start got there; it and
    # the covariance are computed in extended precision, so no BLAS decides a digit
    bounds = [float(b) for v in result["bounds"].values() for b in (v if isinstance(v, list) else [v])]
    resolution = max(bounds, default=0.0) * max(float(np.max(np.abs(X))), 1.0)
    cov, names, sig, src, cond = sensitivity.canonical_covariance(feat, q_final, chart, rows, sigma,
                                                                  mp.mpf(result["objective"]), resolution,
                                                                  points=None if ball_hessian is None else data.ddb(),
                                                                  hessian=ball_hessian)
    if result["bounds"]:
        # what the digits alone do not say (the ellipse's and ellipsoid's nearly equal semi-axes)
        warnings.extend(feat.result_warnings(result["parameters"], result["bounds"], cov, names))
    if src == "residuals" and sig == 0:
        warnings.append("the residuals vanish within the certified precision, so the noise estimated from them "
                        "and the covariance are 0; state a coordinate uncertainty (sigma) for a covariance")
    ill = not (cond < 1e8)
    if ill:
        warnings.append(f"the problem is ill-conditioned (scaled condition number {cond:.1e})")
    return FitResult(
        feature=feature,
        criterion=criterion,
        n_points=n,
        **_data_record(feat, coordinates),
        condition=cond,
        status=status,
        message=message,
        covariance=cov,
        covariance_parameters=names,
        sigma=sig,
        sigma_source=src,
        starts=len(sols),
        distinct_minima=distinct,
        mode=chart.mode,
        ill_conditioned=ill,
        warnings=tuple(warnings),
        trace=tuple(trace),
        internal={"q": tuple(q_final), "chart": chart, "c0": tuple(c0), "feature": feat,
                  "certificate": certificate},
        **result,
    )


def _polish_and_certify(feat, q64, chart, scales, X, data, digits, cond, c0, trace):
    """Newton in extended precision, then Krawczyk's test, raising the precision up to twice.

    Returns ("ok", published result) — certified, or uncertified with its reason —
    or ("fail", status, message) when Newton does not converge or the verified
    zero is not a minimum.  ``trace`` is extended with the Newton steps.
    """
    n = X.shape[0]
    extra = int(math.ceil(math.log10(cond))) if math.isfinite(cond) and cond > 1 else 0
    dps = digits + 15 + min(extra, 60)
    result = None
    H64 = None
    if cond < SIMPLIFIED_NEWTON_CONDITION:
        H64 = np.asarray(feat.system(q64, chart, X, F64, 2)[2], dtype=float)
        if not np.all(np.isfinite(H64)):
            H64 = None
    saved_iv = iv.prec
    # formulas written in the backend's arithmetic alone run in the fast backends:
    # MPFR for the polish, Arb and float64 intervals for the certificate
    fast = feat.fast_intervals
    Bp = GM if fast else MP
    # well-conditioned data whose formulas run on balls: first the double-double centre (_ddb_route);
    # only for points (_Data): from exact moments (line2d, line3d, plane) every MPFR pass is O(1) already
    ddb_first = (fast and feat.ball_covariance and H64 is not None and cond < DDB_CONDITION
                 and isinstance(data, _Data))
    try:
        for attempt in range(3):
            with mp.workdps(dps):
                iv.prec = mp.prec
                if attempt == 0 and ddb_first:
                    got = _ddb_route(feat, q64, chart, scales, H64, X, data, digits, dps, c0, trace)
                    if got is not None:
                        result = got
                        break
                Xp = data.gm() if fast else data.mp()
                # well-conditioned: Newton's matrix (and Krawczyk's preconditioner) in
                # float64, only E and F in extended precision; otherwise, and on any
                # retry, the full extended-precision Hessian
                simplified = attempt == 0 and H64 is not None
                q, ok, tr, E_mp = polish(feat, Xp, list(q64), chart, scales, tol_digits=dps - 6,
                                         hessian=H64 if simplified else None, with_objective=True, backend=Bp)
                trace.extend(tr)
                if not ok:
                    if attempt == 2:
                        why = "Newton's method did not converge in extended precision"
                        hint = feat.explain_failure(q64, chart, X)
                        return ("fail", "not-converged", f"{why}; {hint}" if hint else why)
                    dps += 20
                    continue
                if simplified:
                    J_approx = H64.tolist()
                else:
                    J_approx = _evaluate(feat, q, chart, Xp, Bp, 2)[2].tolist()
                enc = krawczyk(
                    lambda qq, order: feat.system(qq, chart, data.iv(), IV, order),
                    q, scales, feat.pd_blocks(), J_approx=J_approx,
                    fast=_fast_evaluators(feat, chart, data) if fast else None,
                )
                if enc.success and enc.positive_definite:
                    # conditions a zero of F must meet beyond Krawczyk's test (none for most features;
                    # the points in mpmath.iv are built only if the check asks for them)
                    problem = feat.verify_minimum(enc.box, chart, data.iv)
                    if problem is not None:
                        return ("fail", "not-a-minimum", problem)
                if enc.success and not enc.positive_definite:
                    return ("fail", "not-a-minimum", enc.message)
                if not enc.success:
                    if attempt == 2:
                        hint = feat.explain_failure(q64, chart, X)
                        why = f"{enc.message}; {hint}" if hint else enc.message
                        result = _publish(feat, n, q, chart, None, c0, digits, dps, _gm_extent(Xp),
                                          _rms_string(feat, q, chart, Xp, Bp, n), mp.nstr(E_mp, 25), "uncertified", why)
                        break
                    dps += 20
                    continue
                result = _publish(feat, n, q, chart, enc, c0, digits, dps, _gm_extent(Xp),
                                  _rms_string(feat, q, chart, Xp, Bp, n), mp.nstr(E_mp, 25), None, None)
                if result["certified_digits"] >= digits or attempt == 2:
                    break
                dps += 20
    finally:
        iv.prec = saved_iv
    if result is not None:
        result.pop("box_share", None)
    return ("ok", result)


def _ddb_route(feat, q64, chart, scales, H64, X, data, digits, dps, c0, trace):
    """The first attempt of :func:`_polish_and_certify` on well-conditioned data, or None to take the MPFR route.

    Newton's method in double-double balls (:func:`~reference.fitting.solver.polish_ddb`:
    two steps of simplified Newton from the float64 solution, to ~32 digits,
    the second of which also encloses J over a box of relative half-width
    2⁻⁷⁰ around its point), then Krawczyk's test centred at the result
    (:func:`~reference.fitting.certify.krawczyk_balls`), with F(c) enclosed in
    Arb at the working precision and that enclosure of J for every box tried.
    Its image c − Y F(c) + (I − Y J(X))(X − c) is c − Y F(c) (working-precision
    narrow) plus a term of width ‖I − Y J(X)‖·|X − c| with |X − c| ~ 1e-32:
    with Y refined in double-double and J(X) ~1e-20 narrow, ‖I − Y J(X)‖ is
    ~(κu)², and the box is as narrow as the MPFR route's, which it must be
    (:data:`DDB_BOX_DIGITS`).  (The float64-interval J(X) of the MPFR route,
    whose sums carry γ_n Σ|·| ≈ 1e-12 at 10⁴ points, and a float64 Y, ~κu
    from J⁻¹, would leave that term at ~1e-44: ten to a hundred times the box.)
    The published objective is the midpoint of Arb's E(c) from the same
    evaluation, the rms residual comes from the residuals in double-double
    balls; each is used only when its printed string is the same over the
    whole enclosure.  Anything short of the MPFR route's outcome — the balls
    cannot evaluate a formula, the polish does not settle, the test cannot
    decide, the zero is not a verified minimum, a wider box, fewer than
    ``digits`` digits, an undecided string — returns None, and the caller runs
    the MPFR route from the start, so this route only saves time.  The result
    also carries ``ball_hessian``, the polish's (box_mid, box_rad, J), which
    the covariance's ball route uses for J (:func:`~reference.fitting.sensitivity.canonical_covariance`).
    """
    n = X.shape[0]
    try:
        got = polish_ddb(feat, data.ddb(), list(q64), chart, scales, H64)
    except (TypeError, ValueError, ArithmeticError, ZeroDivisionError):
        return None
    if not got.converged:
        return None
    q = got.q
    # J over every box Krawczyk's test tries: the polish's enclosure, over a box that must hold them
    reach = [(iv_hi(iv.mpf(m) - iv.mpf(r)), iv_lo(iv.mpf(m) + iv.mpf(r))) for m, r in zip(got.box_mid, got.box_rad)]
    seen = {}
    enc = krawczyk_balls(_fast_evaluators(feat, chart, data, seen).gradient, q, scales, feat.pd_blocks(), got.J,
                         reach, H64)
    if not (enc.success and enc.positive_definite and enc.method == "fast") or "E" not in seen:
        return None
    # as narrow as the MPFR route's box (~10^-dps of each parameter's scale): on ill-conditioned data the
    # centre's error, and with it the box, grows with the condition number; there the MPFR route decides
    limit = mp.mpf(10) ** (DDB_BOX_DIGITS - dps)
    if any(hi - lo > 2 * limit * (abs(x) + s) for lo, hi, x, s in zip(enc.lo, enc.hi, q, scales)):
        return None
    if feat.verify_minimum(enc.box, chart, data.iv) is not None:
        return None
    objective = _decided_string(iv_lo(seen["E"]), iv_hi(seen["E"]), 25, n)
    if objective is None:
        return None
    rms = _ddb_rms_string(feat, q, chart, data, n)
    if rms is None:
        return None
    # the certified minimiser's best estimate: the box's midpoint (the centre q is ~1e-32 from it)
    q_mid = [(lo + hi) / 2 for lo, hi in zip(enc.lo, enc.hi)]
    result = _publish(feat, n, q_mid, chart, enc, c0, digits, dps, _decimal_extent(data.centred, X), rms, objective,
                      None, None)
    # a bound that the box's own width sets (a parameter the data fix exactly, whose string is its value)
    # is the box's width printed: only the MPFR route's box prints the MPFR route's bound
    if result.pop("box_share") > DDB_BOX_SHARE or result["certified_digits"] < digits:
        return None
    trace.extend(got.trace)
    # the polish's enclosure of J over a box holding the certified minimiser: the covariance's J
    result["ball_hessian"] = (got.box_mid, got.box_rad, got.J)
    return result


def _decided_string(lo, hi, digits, n):
    """mp.nstr(x, digits) for every x in [lo, hi] widened, or None if that is not one string.

    The MPFR route prints the same quantity, a sum of n terms, as evaluated in
    MPFR at the working precision: its rounding error is at most about n ulps
    of the sum plus the terms' own errors, which are of the order of an
    enclosure's width at that precision (the same formulas, the same
    precision).  The interval is widened by 16 times its own width and 16n
    ulps of its ends before the two ends are printed, so that a decided string
    is also the one the MPFR route prints.
    """
    if not (mp.isfinite(lo) and mp.isfinite(hi)) or lo > hi:
        return None
    width = hi - lo
    slack = 16 * max(n, 1) * mp.mpf(2) ** (-mp.prec)
    lo = lo - 16 * width - abs(lo) * slack
    hi = hi + 16 * width + abs(hi) * slack
    a, b = mp.nstr(lo, digits), mp.nstr(hi, digits)
    return a if a == b else None


def _ddb_rms_string(feat, q, chart, data, n):
    """The published rms residual (20 digits) from the residuals at q in double-double balls, or None if undecided."""
    from ..numerics.ddball import DDB, ddb, mid_rad_mpf

    try:
        res = feat.residuals([ddb(x) for x in q], chart, data.ddb(), DDB)
        ss = (res**2).sum()
    except (TypeError, ValueError, ArithmeticError, ZeroDivisionError):
        return None
    mid, rad = mid_rad_mpf(ss)
    with mp.workprec(mp.prec + 20):
        lo = iv.mpf(mid) - iv.mpf(rad)
        hi = iv.mpf(mid) + iv.mpf(rad)
    lo_v, hi_v = iv_lo(lo), iv_hi(hi)
    if not lo_v > 0:
        return None
    r = iv.sqrt(iv.mpf([lo_v, hi_v]) / n)
    return _decided_string(iv_lo(r), iv_hi(r), 20, n)


def _gm_extent(Xp):
    """The largest |coordinate| of the centred points as held in the polish's backend (an mpf; 1 if all are 0)."""
    return to_mp(max(abs(x) for x in Xp.flatten())) or mp.mpf(1)


def _decimal_extent(centred, X):
    """:func:`_gm_extent` without the MPFR points: the exact largest |decimal| rounded to ``mp.prec`` bits.

    Rounding to nearest is monotone and odd, so the largest |x| rounded is the
    largest of the rounded |x|; its float64 value is the largest float64 |x|,
    so only the coordinates with that float64 value are compared as decimals.
    """
    A = np.abs(X)
    top = float(np.max(A))
    rows, cols = np.nonzero(A == top)
    m = max(abs(centred[i][j]) for i, j in zip(rows, cols))
    with gm_precision(mp.prec):
        return to_mp(GM.number(m)) or mp.mpf(1)


def _data_record(feat, coordinates) -> dict:
    """What the result says about its data: kind of rows, known values, noisy coordinates."""
    noisy = feat.noise_coordinates
    names = getattr(feat, "data_coordinates", None)
    return {
        "coordinates": coordinates,
        "known": feat.known_parameters(),
        "noise_in": () if noisy is None or names is None else tuple(names[i] for i in noisy),
    }


def _failure(feat, criterion, n, status, message, trace=(), coordinates="cartesian"):
    return FitResult(
        **_data_record(feat, coordinates),
        feature=feat.name, criterion=criterion, n_points=n, parameters={}, bounds={}, certified_digits=0,
        rms_residual="", objective="", condition=math.inf, status=status,
        message=f"{STATUS_MESSAGES[status]}: {message}", covariance=[], covariance_parameters=(),
        sigma=math.nan, sigma_source="", working_digits=0, starts=0, distinct_minima=0, mode=None,
        ill_conditioned=True, trace=tuple(trace),
    )


def _residual_square_sum(feat, q, chart, Xp, Bp):
    """Σ r_i² of the signed residuals at the mpf point q, evaluated in Bp (MP or GM), as an mpf."""
    if Bp is MP:
        return sum(r**2 for r in feat.residuals(q, chart, Xp, MP))
    with gm_precision(mp.prec):
        res = feat.residuals([GM.number(x) for x in q], chart, Xp, GM)
        return to_mp(sum(r**2 for r in res))


def _rms_string(feat, q, chart, Xp, Bp, n):
    """The published rms residual: √(Σ r_i²/n) at q in Bp (Xp: the points in Bp), 20 digits."""
    return mp.nstr(mp.sqrt(_residual_square_sum(feat, q, chart, Xp, Bp) / n), 20)


def _publish(feat, n, q, chart, enc, c0, digits, dps, extent, rms, objective, status, message):
    """Decimal values and verified bounds for the canonical parameters.

    ``extent`` is the largest |centred coordinate| (an mpf), ``rms`` and
    ``objective`` the published strings of the rms residual and of E.
    """
    sig = digits + 6
    if enc is not None:
        canon_iv = feat.canonical(list(enc.box), chart, IV)
    else:
        canon_iv = feat.canonical([iv.mpf(x) for x in q], chart, IV)
    positions = feat.position_entries
    values, bounds, digs = {}, {}, []
    share = mp.mpf(0)       # the largest half-width of a canonical interval, as a fraction of its bound
    for name, val in canon_iv.items():
        vec = val if isinstance(val, list) else [val]
        if name in positions:
            vec = [x + iv.mpf(str(c)) for x, c in zip(vec, c0)]
        mids = [(iv_lo(x) + iv_hi(x)) / 2 for x in vec]
        # the magnitude that significant digits refer to: a position near the
        # origin is judged against the data's extent, a unit vector against 1
        if name in positions:
            scale = max(max(abs(m) for m in mids), extent)
        elif name == feat.direction_entry:
            scale = mp.mpf(1)
        else:
            scale = max(abs(m) for m in mids) or extent
        places = decimals_for(scale, sig)
        strs = [fixed(m, places) for m in mids]
        bs = []
        for s, x in zip(strs, vec):
            diff = iv.mpf(s) - x
            bs.append(max(abs(iv_lo(diff)), abs(iv_hi(diff))))
            half = (iv_hi(x) - iv_lo(x)) / 2
            share = max(share, half / bs[-1] if bs[-1] > 0 else (mp.inf if half > 0 else 0))
        worst = max(bs)
        digs.append(int(math.floor(float(mp.log10(scale / worst)))) if worst > 0 else sig)
        bstr = [bound_string(b) for b in bs]
        values[name] = strs if isinstance(val, list) else strs[0]
        bounds[name] = bstr if isinstance(val, list) else bstr[0]
    certified = min(digs) if enc is not None else 0
    if status is None:
        status = "certified" if certified >= digits else "uncertified"
        message = STATUS_MESSAGES[status] + (
            "" if status == "certified" else f" (certified {certified} of {digits} digits)"
        )
    else:
        message = f"{STATUS_MESSAGES[status]}: {message}"
        if enc is None:
            bounds = {}
    return {
        "parameters": values,
        "bounds": bounds,
        "certified_digits": certified,
        "rms_residual": rms,
        "objective": objective,
        "working_digits": dps,
        "status": status,
        "message": message,
        "q": q,
        "certificate": enc.method if enc is not None else None,
        "box_share": share,
    }
