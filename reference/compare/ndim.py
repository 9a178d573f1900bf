"""Scoring the n-D features (issue 15): ``hyperplane`` (orthogonal, height), ``hypersphere`` (orthogonal,
squared_lengths, quadratic_coefficients) and ``flat`` (orthogonal).

Measures (docs/conventions.md, "Comparison measures"), in n dimensions:

* hypersphere: ``separation`` ‖C_T − C_R‖ and ``radius_difference`` r_T − r_R;
* hyperplane: ``separation``, the largest distance along R's normal from
  hyperplane R to hyperplane T over the feet of the data points on R (the
  plane's measure in n-D): with f_i = x_i − ((x_i − a_R)·n̂_R) n̂_R,
  max_i |(f_i − a_T)·n_T| / |n̂_R·n_T|; and ``tilt``, the angle between the
  normals atan2(√(|n_R|²|n_T|² − (n_R·n_T)²), |n_R·n_T|) in [0, π/2];
  a ``height`` result's coefficients (s, t) of x_n = s·x' + t give the
  normal (−s, 1) and the point (0, …, 0, t);
* flat (basis-free): ``separation``, the largest distance from flat T of the
  feet of the data points on R, and ``tilt``, the largest principal angle
  asin σ_max((I − P_T) B_R); the tilt's bound by Weyl's inequality
  (σ_max moves by at most the Frobenius norm of the interval widths).

Every measure is evaluated in ``mpmath.iv`` interval arithmetic three times:
with the submission's values as points and the reference's as intervals of
their certified bounds (the reference bound), the reverse (the submission's
quantization), and both as intervals (the guaranteed bound); each bound is
the enclosure's largest distance from the value at the published numbers.

The criterion's **objective excess** (E_T − E_R)/E_R:

* ``orthogonal`` hyperplane: Σ ((x_i − a)·n)²/|n|² = (nᵀSn + N((m − a)·n)²)/|n|²
  from the exact mean m and scatter S of the points: exact in rationals;
* ``height``: Σ (s·x_i' + t − x_{i,n})², from the exact moments of the design;
* ``squared_lengths`` and ``quadratic_coefficients``: the 2D/3D formulas of
  :func:`reference.compare.algebraic.objective` in n dimensions, exact;
* ``orthogonal`` flat: Σ ‖(I − P)(x_i − a)‖², P = D(DᵀD)⁻¹Dᵀ from the result's
  directions D: exact;
* ``orthogonal`` hypersphere: Σ (‖x_i − C‖ − r)², at 60 significant digits
  (square roots are not rational; the excess is good to about 10⁻⁴⁰ of E).

References
----------
seed 002 (Eberly, least-squares fitting) §3.3, §4.2, §5; docs/conventions.md.
"""
from __future__ import annotations

from decimal import Decimal

from flint import fmpq, fmpq_mat
from mpmath import iv, mp

from ..errors import InputError, a_or_an
from ..fitting.scatter import scatter_matrix
from ..geometry.ndim import NDIM_CRITERIA, check_dim
from ..numerics.arith import exclusive_precision
from ..numerics.numbers import to_decimal
from . import measures as M
from .assess import deviation_kind
from .submission import read_value
from .uncertainty import UNDECIDED, decide, enclosure_bound, overall, standard_uncertainty

__all__ = ["MEASURES", "compare", "handles", "OBJECTIVE_TEXT"]

MEASURES = {"hyperplane": ("separation", "tilt"), "hypersphere": ("separation", "radius_difference"),
            "flat": ("separation", "tilt")}
OBJECTIVE_TEXT = {
    "orthogonal": "Σ d², d the orthogonal distance",
    "height": "Σ h², h the offset along the last coordinate",
    "squared_lengths": "Σ (|X − C|² − r²)²",
    "quadratic_coefficients": "Σ (f·w)² / |f|², w = (1, Y, |Y|²) about the mean",
}
_DPS = 60
_WARN_EXCESS = fmpq(1, 10**20)


def handles(feature: str) -> bool:
    return feature in NDIM_CRITERIA


def _q(d) -> fmpq:
    return fmpq(*Decimal(d).as_integer_ratio())


def _mp(q: fmpq):
    return mp.mpf(int(q.p)) / int(q.q)


def _shape(feature, criterion, n, k=None):
    if feature == "flat":
        return {"point": n, "directions": n * k}
    if feature == "hypersphere":
        return {"center": n, "radius": 0}
    return {"coefficients": n} if criterion == "height" else {"point": n, "normal": n}


def _rows_of(raw, n, k, what, who):
    """A flat's ``directions`` (k rows of n numbers) flattened, or one sentence."""
    if not isinstance(raw, (list, tuple)) or not raw or not all(isinstance(r, (list, tuple)) for r in raw):
        raise InputError(f"{what} in {who} must be a list of rows of {n} numbers")
    if k is not None and len(raw) != k:
        raise InputError(f"{what} in {who} must have {k} rows (the flat's dimension), got {len(raw)}")
    if any(len(r) != n for r in raw):
        raise InputError(f"every row of {what} in {who} must have {n} numbers, one per coordinate of the points")
    return [x for r in raw for x in r]


def _parse(feature, criterion, n, params, who, bounds=None, numbers=None, k=None):
    """(values, half-widths, read_as) as Decimals, checked against the criterion's canonical shape."""
    if feature == "flat" and isinstance(params, dict) and set(params) == {"point", "directions"}:
        k = len(params["directions"]) if k is None and isinstance(params["directions"], list) else k
        params = {**params, "directions": _rows_of(params["directions"], n, k, "'directions'", who)}
        if isinstance(bounds, dict) and "directions" in bounds:
            bounds = {**bounds, "directions": _rows_of(bounds["directions"], n, k, "the bound of 'directions'", who)}
    shape = _shape(feature, criterion, n, k or 1)
    names = " and ".join(f"'{k}'" + (f" ({m} numbers)" if m else "") for k, m in shape.items())
    if not isinstance(params, dict) or set(params) != set(shape):
        raise InputError(f"the parameters of a {feature} fitted by the {criterion} criterion in {n} dimensions in "
                         f"{who} must be exactly {names}")
    values, hw, how = {}, {}, {}
    for k, m in shape.items():
        raw = params[k]
        vec = raw if m else [raw]
        if m and (not isinstance(raw, (list, tuple)) or len(raw) != m):
            raise InputError(f"'{k}' in {who} must be a list of {m} numbers, one per coordinate of the points")
        read = [read_value(x, to_decimal(x, f"'{k}' in {who}"), numbers) for x in vec]
        values[k] = [r[0] for r in read]
        how[k] = "binary64" if all(r[2] == "binary64" for r in read) else "decimal"
        if bounds is None:
            hw[k] = [r[1] for r in read]
        else:
            b = bounds.get(k) if isinstance(bounds, dict) else None
            bv = b if m else [b]
            if b is None or (m and (not isinstance(b, (list, tuple)) or len(b) != m)):
                raise InputError(f"{who} carries no certified bounds for '{k}', so no guaranteed comparison is "
                                 f"possible")
            hw[k] = [to_decimal(x, f"the bound of '{k}' in {who}") for x in bv]
            if any(x < 0 for x in hw[k]):
                raise InputError(f"the bound of '{k}' in {who} must not be negative")
    return values, hw, how


def _box(values, hw, widen):
    """Each value as an iv interval: ±its half-width when ``widen``, else the point."""
    out = {}
    for k, vs in values.items():
        # the endpoints in interval arithmetic (a Decimal v ± h would round to the decimal context's 28 digits)
        out[k] = [iv.mpf(str(v)) + (iv.mpf([-iv.mpf(str(h)).b, iv.mpf(str(h)).b]) if widen and h else 0)
                  for v, h in zip(vs, hw[k])]
    return out


def _plane(criterion, p):
    """(point, normal) intervals of a hyperplane's parameters."""
    if criterion != "height":
        return p["point"], p["normal"]
    c = p["coefficients"]
    return [iv.mpf(0)] * (len(c) - 1) + [c[-1]], [-x for x in c[:-1]] + [iv.mpf(1)]


def _dot(a, b):
    s = iv.mpf(0)
    for x, y in zip(a, b):
        s += x * y
    return s


def _norm2(a):
    """Σ a_k² over intervals, each square taken as a square (never negative)."""
    s = iv.mpf(0)
    for x in a:
        s += x**2
    return s


def _measures(feature, criterion, R, T, X):
    """{name: iv enclosure} for interval parameter sets R and T; X the points as iv rows."""
    if feature == "hypersphere":
        d = [a - b for a, b in zip(T["center"], R["center"])]
        return {"separation": iv.sqrt(_norm2(d)), "radius_difference": T["radius"][0] - R["radius"][0]}
    aR, nR = _plane(criterion, R)
    aT, nT = _plane(criterion, T)
    nRu = [x / iv.sqrt(_norm2(nR)) for x in nR]
    c = _dot(nRu, nT)
    sep = iv.mpf(0)
    for x in X:
        h = _dot([a - b for a, b in zip(x, aR)], nRu)
        f = [a - h * u for a, u in zip(x, nRu)]
        v = abs(_dot([a - b for a, b in zip(f, aT)], nT) / c)
        sep = iv.mpf([max(sep.a, v.a), max(sep.b, v.b)])
    # ‖n_R ∧ n_T‖² by Lagrange's identity, Σ_{i<j} (a_i b_j − a_j b_i)²: no cancellation of wide intervals
    cross = iv.mpf(0)
    for i in range(len(nR)):
        for j in range(i + 1, len(nR)):
            cross += (nR[i] * nT[j] - nR[j] * nT[i]) ** 2
    tilt = iv.atan2(iv.sqrt(cross), abs(_dot(nR, nT)))
    return {"separation": sep, "tilt": tilt}


def _gs(rows, B):
    """Gram–Schmidt of rows (lists of B-numbers) into an orthonormal list; B = iv or mp."""
    out = []
    for r in rows:
        v = list(r)
        for b in out:
            c = sum((x * y for x, y in zip(b, r)), B.mpf(0))
            v = [x - c * y for x, y in zip(v, b)]
        nv = B.sqrt(sum((x**2 for x in v), B.mpf(0)))
        out.append([x / nv for x in v])
    return out


def _flat_measures(R, T, X, n, k):
    """A flat's separation (iv) and the matrix W = (I − P_T) B_Rᵀ (iv) whose largest singular value is sin(tilt)."""
    BR = _gs([R["directions"][m * n:(m + 1) * n] for m in range(k)], iv)
    BT = _gs([T["directions"][m * n:(m + 1) * n] for m in range(k)], iv)

    def off_T(v):
        for b in BT:
            c = _dot(b, v)
            v = [x - c * y for x, y in zip(v, b)]
        return v

    aR, aT = R["point"], T["point"]
    sep = iv.mpf(0)
    for x in X:
        d = [a - b for a, b in zip(x, aR)]
        f = list(aR)
        for b in BR:
            c = _dot(b, d)
            f = [u + c * w for u, w in zip(f, b)]
        v = iv.sqrt(_norm2(off_T([a - b for a, b in zip(f, aT)])))
        sep = iv.mpf([max(sep.a, v.a), max(sep.b, v.b)])
    W = [off_T(b) for b in BR]          # k rows: (I − P_T) b_m
    return sep, W


def _largest_singular(W):
    """σ_max of the (k × n) mp matrix W, by the eigenvalues of W Wᵀ (k × k)."""
    k = len(W)
    G = mp.matrix([[mp.fsum(a * b for a, b in zip(W[i], W[j])) for j in range(k)] for i in range(k)])
    E = mp.eigsy(G, eigvals_only=True)
    return mp.sqrt(max(max(E[i] for i in range(k)), mp.zero))


def _tilt(W_at, W_box):
    """The tilt asin(σ_max) at the published numbers and its bound over the box (Weyl: σ moves by ≤ ‖ΔW‖_F)."""
    sig = _largest_singular([[(mp.mpf(x.a) + mp.mpf(x.b)) / 2 for x in row] for row in W_at])
    spread = mp.sqrt(mp.fsum((mp.mpf(x.b) - mp.mpf(x.a)) ** 2 for row in W_box for x in row))
    spread += mp.mpf(10) ** -(_DPS - 10)        # the eigenvalue's own rounding at _DPS digits
    value = mp.asin(min(sig, mp.one))
    lo, hi = mp.asin(max(sig - spread, mp.zero)), mp.asin(min(sig + spread, mp.one))
    return value, max(hi - value, value - lo)


def _flat_objective(X, mean, S, values, n, k):
    """Σ ‖(I − P)(x_i − a)‖² = tr((I − P)S) + N‖(I − P)(m − a)‖², P the projector onto the rows' span: exact."""
    D = fmpq_mat(k, n, [_q(v) for v in values["directions"]])
    G = D * D.transpose()
    if G.det() == 0:
        return None
    P = D.transpose() * G.inv() * D
    I_P = fmpq_mat(n, n, [(1 if i == j else 0) - P[i, j] for i in range(n) for j in range(n)])
    tr = sum((M_ij for M_ij in ((I_P * S)[i, i] for i in range(n))), fmpq(0))
    off = I_P * fmpq_mat(n, 1, [m - _q(a) for m, a in zip(mean, values["point"])])
    return tr + len(X) * (off.transpose() * off)[0, 0]


def _canonical_directions(values, n, k):
    """The rows of a flat's ``directions`` (Decimals) put in the reference's canonical basis (mp, 60 digits)."""
    from ..fitting.scatter import _canonical_basis

    class _MP:
        mpf = staticmethod(mp.mpf)
        sqrt = staticmethod(mp.sqrt)

    B = _gs([[mp.mpf(str(v)) for v in values["directions"][m * n:(m + 1) * n]] for m in range(k)], _MP)
    P = [[mp.fsum(B[m][i] * B[m][j] for m in range(k)) for j in range(n)] for i in range(n)]
    rows, _ = _canonical_basis(P, n, k, _MP)
    return [x for r in rows for x in r]


def _objective(feature, criterion, X, mean, S, values):
    """The criterion's objective at decimal parameters: an fmpq (exact) or an mp number (orthogonal hypersphere)."""
    N, n = len(X), len(X[0])
    if feature == "hyperplane":
        if criterion == "height":
            c = [_q(v) for v in values["coefficients"]]
            return sum(((sum((a * b for a, b in zip(c[:-1], x[:-1])), fmpq(0)) + c[-1] - x[-1]) ** 2 for x in X),
                       fmpq(0))
        a = [_q(v) for v in values["point"]]
        nv = [_q(v) for v in values["normal"]]
        nn = sum((v * v for v in nv), fmpq(0))
        if nn == 0:
            return None
        col = fmpq_mat(n, 1, nv)
        off = sum(((m - p) * v for m, p, v in zip(mean, a, nv)), fmpq(0))
        return ((col.transpose() * S * col)[0, 0] + N * off * off) / nn
    C = [_q(v) for v in values["center"]]
    r = _q(values["radius"][0])
    if criterion == "squared_lengths":
        return sum(((sum(((a - c) ** 2 for a, c in zip(x, C)), fmpq(0)) - r * r) ** 2 for x in X), fmpq(0))
    if criterion == "quadratic_coefficients":
        y = [c - m for c, m in zip(C, mean)]
        f = [sum((v * v for v in y), fmpq(0)) - r * r] + [-2 * v for v in y] + [fmpq(1)]
        num = fmpq(0)
        for x in X:
            yy = [a - m for a, m in zip(x, mean)]
            w = [fmpq(1)] + yy + [sum((v * v for v in yy), fmpq(0))]
            num += sum((a * b for a, b in zip(f, w)), fmpq(0)) ** 2
        return num / sum((v * v for v in f), fmpq(0))
    Cm, rm = [_mp(c) for c in C], _mp(r)
    return mp.fsum((mp.sqrt(mp.fsum((_mp(a) - c) ** 2 for a, c in zip(x, Cm))) - rm) ** 2 for x in X)


def _as_mp(v):
    return v if not isinstance(v, fmpq) else _mp(v)


@exclusive_precision
def compare(feature, reference, submission, points, *, criterion="orthogonal", units="mm", coordinates="cartesian",
            mpe_length=None, mpe_angle=None, coverage_factor=2):
    """Score an n-D result against its certified reference (see the module docstring)."""
    from .core import Comparison, Measure, _mpe, _up as up_string
    from .explain import dominant_source, why_undecided
    from .points import PreparedPoints

    if criterion not in NDIM_CRITERIA[feature]:
        raise InputError(f"the criterion {criterion!r} is not available for comparing a {feature}; available: "
                         f"{', '.join(NDIM_CRITERIA[feature])}")
    if coordinates != "cartesian":
        raise InputError(f"a {feature} compares Cartesian points, not {coordinates!r} rows")
    if not isinstance(coverage_factor, int) or isinstance(coverage_factor, bool) or coverage_factor < 1:
        raise InputError(f"the coverage factor must be a positive integer, got {coverage_factor!r}")
    mpes = {M.LENGTH: _mpe(mpe_length, "the length MPE"), M.ANGLE: _mpe(mpe_angle, "the angle MPE")}
    if isinstance(points, PreparedPoints):
        X = points._memoised(("ndim-exact-points",), lambda: [[_q(v) + _q(c) for v, c in zip(row, points.c0)]
                                                               for row in points.rows])
    else:
        try:
            X = [[_q(to_decimal(v, "a coordinate of the points")) for v in row] for row in points]
        except TypeError:
            raise InputError("the points must be a list of coordinate rows") from None
    if not X:
        raise InputError("there are no points")
    n = check_dim(feature, len(X[0]))
    if any(len(x) != n for x in X):
        raise InputError(f"every point must have {n} coordinates, as the first has")
    if not isinstance(reference, dict) or "parameters" not in reference:
        raise InputError("the reference must be a fit result with 'parameters' and 'bounds'")
    if not isinstance(submission, dict):
        raise InputError("the result must be a JSON object with 'feature' and 'parameters'")
    if submission.get("feature", feature) != feature:
        raise InputError(f"the result is for {a_or_an(submission.get('feature'))}, but the dataset holds a {feature}")
    if "parameters" not in submission:
        raise InputError("the result has no 'parameters' object")
    sub, numbers = submission["parameters"], submission.get("numbers")
    Rv, Rh, _ = _parse(feature, criterion, n, reference["parameters"], "the reference", bounds=reference.get("bounds"))
    k = len(Rv["directions"]) // n if feature == "flat" else None
    if k is not None and not 1 <= k <= n - 2:
        raise InputError(f"the reference's flat has {k} directions in {n} coordinates; a flat has 1 to {n - 2}")
    Tv, Th, read_as = _parse(feature, criterion, n, sub, "the result", numbers=numbers, k=k)
    mean, _, S = (points._memoised(("ndim-scatter",), lambda: scatter_matrix(X))
                  if isinstance(points, PreparedPoints) else scatter_matrix(X))
    measures, verdicts, warnings = {}, [], []
    saved = iv.prec
    try:
        with mp.workdps(_DPS):
            iv.prec = mp.prec
            Xi = [[iv.mpf([_mp(v), _mp(v)]) for v in x] for x in X] if feature != "hypersphere" else None
            boxes = [(_box(Rv, Rh, wr), _box(Tv, Th, wt)) for wr, wt in ((False, False), (True, False), (False, True),
                                                                        (True, True))]
            if feature == "flat":
                flat = [_flat_measures(r, t, Xi, n, k) for r, t in boxes]
                tilts = [_tilt(flat[0][1], f[1]) for f in flat]
            else:
                at, ref_only, sub_only, both = (_measures(feature, criterion, r, t, Xi) for r, t in boxes)
            for name in MEASURES[feature]:
                kind = M.ANGLE if name == "tilt" else M.LENGTH
                if feature == "flat" and name == "tilt":
                    value = tilts[0][0]
                    b_ref, b_q, G = tilts[1][1], tilts[2][1], tilts[3][1]
                elif feature == "flat":
                    value = (mp.mpf(flat[0][0].a) + mp.mpf(flat[0][0].b)) / 2
                    b_ref, b_q, G = (enclosure_bound(value, f[0]) for f in flat[1:])
                else:
                    value = (mp.mpf(at[name].a) + mp.mpf(at[name].b)) / 2
                    b_ref = enclosure_bound(value, ref_only[name])
                    b_q = enclosure_bound(value, sub_only[name])
                    G = enclosure_bound(value, both[name])
                u = standard_uncertainty(b_ref, b_q)
                U = coverage_factor * u
                mpe = mpes[kind]
                verdict, by_bound = decide(value, U, mpe), decide(value, G, mpe)
                source = dominant_source(b_ref, {"parameters": b_q} if b_q > 0 else {})
                why = (why_undecided(name, value, U, mpe, source, read_as, up_string) if verdict == UNDECIDED
                       else None)
                measures[name] = Measure(name, kind, value, G, b_ref, b_q, u, U, mpe, verdict, by_bound, source, why)
                verdicts.append(verdict)
                if verdict is not None and by_bound != verdict:
                    warnings.append(f"the {name} verdict {verdict!r} rests on the expanded uncertainty; with the "
                                    f"guaranteed bound it would be {by_bound!r}")
            digits = {}
            # a flat's result in the reference's canonical basis (any orthonormal basis of the same span is the
            # same flat)
            Tn = {**Tv, "directions": _canonical_directions(Tv, n, k)} if feature == "flat" else Tv
            for name_, vs in Rv.items():
                row = []
                for t, r, h in zip(Tn[name_], vs, Rh[name_]):
                    scale = abs(mp.mpf(str(r))) or mp.one
                    if name_ in ("point", "center"):
                        scale = max(scale, max(abs(mp.mpf(str(x))) for x in vs), mp.one)
                    if name_ in ("normal", "directions"):
                        scale = mp.one
                    cap = mp.log10(scale / mp.mpf(str(h))) if h > 0 else mp.mpf(45)
                    err = abs(mp.mpf(str(t)) - mp.mpf(str(r)))
                    lre = cap if err == 0 else min(cap, -mp.log10(err / scale))
                    row.append(f"{float(max(lre, 0)):.1f}")
                digits[name_] = row if _shape(feature, criterion, n, k)[name_] else row[0]
            if feature == "flat":
                digits["directions"] = [digits["directions"][m * n:(m + 1) * n] for m in range(k)]
            if feature == "hyperplane" and criterion != "height":
                # a free normal's sign: the submission's may be the opposite of the reference's
                dotp = sum(mp.mpf(str(a)) * mp.mpf(str(b)) for a, b in zip(Tv["normal"], Rv["normal"]))
                if dotp < 0:
                    flipped = [-x for x in Tv["normal"]]
                    digits["normal"] = []
                    for t, r, h in zip(flipped, Rv["normal"], Rh["normal"]):
                        cap = mp.log10(1 / mp.mpf(str(h))) if h > 0 else mp.mpf(45)
                        err = abs(mp.mpf(str(t)) - mp.mpf(str(r)))
                        lre = cap if err == 0 else min(cap, -mp.log10(err))
                        digits["normal"].append(f"{float(max(lre, 0)):.1f}")
            if feature == "flat":
                ER, ET = (_flat_objective(X, mean, S, v, n, k) for v in (Rv, Tv))
            else:
                ER = _objective(feature, criterion, X, mean, S, Rv)
                ET = _objective(feature, criterion, X, mean, S, Tv)
            if ET is None:
                warnings.append("the result's normal is zero (or its directions are dependent), so its objective is "
                                "not defined")
                excess, ETm = mp.inf, mp.inf
            else:
                ETm = _as_mp(ET)
                if ER == 0:
                    excess = mp.zero if ET == 0 else mp.inf
                else:
                    x = (ET - ER) / ER
                    excess = _as_mp(x)
                    if x < (-_WARN_EXCESS if isinstance(x, fmpq) else -mp.mpf(10) ** -20):
                        warnings.append(f"the result's {criterion.replace('_', ' ')} objective is smaller than the "
                                        f"reference's: check that the result was fitted with the dataset's criterion")
            ERm = _as_mp(ER)
            p = (k + 1) * (n - k) if feature == "flat" else n + (1 if feature == "hypersphere" else 0)
            same = Rv == Tv
            kind, sentence = (None, None) if same else deviation_kind(feature, excess, ERm, len(X) - p)
            if sentence is not None and criterion != "orthogonal":
                sentence = sentence.replace("its sum of squared distances",
                                            f"its {criterion.replace('_', ' ')} objective")
    finally:
        iv.prec = saved
    if reference.get("status") not in (None, "certified"):
        warnings.insert(0, f"the reference's status is {reference.get('status')!r}, not 'certified'; the comparison "
                           f"uses the bounds it carries")
    return Comparison(
        feature=feature, criterion=criterion, units=units, measures=measures, digits=digits,
        objective_submission=ETm, objective_reference=ERm, objective_excess=excess, objective_excess_plane=None,
        coverage_factor=coverage_factor, verdict=overall(verdicts), warnings=tuple(warnings),
        normalised={name: [mp.mpf(str(v)) for v in vs] for name, vs in Tn.items()},
        deviation_kind=kind, deviation_assessment=sentence)
