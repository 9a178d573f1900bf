"""Sensitivities by implicit differentiation and propagated covariance.

At a minimiser the gradient vanishes identically as a function of the data,
so differentiating ∇E(q(x), x) ≡ 0 gives (seed 000 §2.2, eq. 2.2.5–2.2.7)

.. math::
   \\frac{\\partial q}{\\partial x_i} = -J^{-1} \\frac{\\partial F}{\\partial x_i},
   \\qquad J = \\nabla^2_q E,\\; F = \\nabla_q E,

one small linear system per coordinate with the same matrix.  With
independent coordinate errors of standard uncertainty σ the first-order
covariance (seed 000 §2.3, eq. 2.3.1–2.3.2; GUM §5) is

.. math::
   \\mathrm{cov}(q) = σ^2 \\sum_i S_i S_i^T, \\qquad S_i = \\partial q/\\partial x_i,

and that of the canonical parameters c(q) is G cov(q) Gᵀ with G = ∂c/∂q.
When only some data coordinates are random (``Feature.noise_coordinates``:
the ranges of scanner data, seed 000 §2.3), the sum runs over those alone.
When no σ is stated the feature estimates it from the residuals
(``Feature.residual_sigma``): σ̂² = E/(k n − p), k the feature's codimension
(2 for space curves, whose squared distances each hold two components of the
coordinate noise, 1 otherwise).

Everything published from here (the covariance, σ̂, the scanned suite's
sensitivities, the condition number) is computed at :data:`WORK_BITS` bits
(MPFR, or mpmath for a feature whose formulas need it) from the certified
minimiser and the exact decimals, and only then rounded: float64 sums and
LAPACK kernels round differently from one BLAS build, CPU and thread count to
the next, and a 7-digit entry would then change between machines (float64 gave
4.328705e-12 for an entry of plane-higher-003's covariance that is
4.328704009e-12).  The float64 :func:`sensitivities` remain for the
generator's first-order rounding budget, a publication gate with a margin
that prints nothing.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import gmpy2
import numpy as np
from mpmath import mp

from ..numerics.arith import F64, GM, MP, gm_precision, to_mp
from ..numerics.numbers import ScaledRows

__all__ = ["WORK_BITS", "CORRELATION_FLOOR", "sensitivities", "canonical_sensitivities", "canonical_jacobian", "canonical_covariance",
           "canonical_names", "scaled_condition"]

#: MPFR precision of the published sensitivities, covariance and condition number: far beyond the
#: 7 digits printed, so that every machine rounds the same value
WORK_BITS = 128


def _extended(feat):
    """The backend the feature's formulas run in at :data:`WORK_BITS`: MPFR when they allow it, else mpmath."""
    return GM if feat.fast_intervals else MP


@contextmanager
def _working_precision():
    """mpmath and MPFR at :data:`WORK_BITS` bits (within the caller's precision lock)."""
    with mp.workprec(WORK_BITS), gm_precision(WORK_BITS):
        yield


def _points(rows, B):
    """The decimal rows in backend B; or exact moments standing for them (reference.geometry.moments), in B."""
    convert = getattr(rows, "in_backend", None)
    return B.array(rows) if convert is None else convert(B)


def _extended_inputs(feat, q_mp, rows):
    """(backend, minimiser, points) in the feature's extended backend at the current precision.

    ``rows`` are Decimal rows or :class:`~reference.numerics.numbers.ScaledRows`, whose
    integers N/10^k MPFR converts by one correctly rounded division (the value ``mpfr(str)`` gives).
    """
    B = _extended(feat)
    if getattr(rows, "in_backend", None) is not None:       # exact moments (reference.geometry.moments)
        X = rows.in_backend(B)
    elif isinstance(rows, ScaledRows):
        if B is GM:
            X = np.frompyfunc(gmpy2.div, 2, 1)(rows.numerators.astype(object), gmpy2.mpfr(rows.denominator))
        else:
            X = B.array(rows.decimals())
    else:
        X = B.array(rows)
    return B, [B.number(x) for x in q_mp], X


def _extended_jacobian(feat, q_mp, chart, B) -> np.ndarray:
    return np.array([[B.number(x) for x in row] for row in _canonical_jacobian_mp(feat, q_mp, chart)], dtype=object)


def _mp_matrix(A):
    return mp.matrix([[to_mp(x) for x in row] for row in A])


def _backend_array(M, B):
    return np.array([[B.number(x) for x in row] for row in M.tolist()], dtype=object)


def sensitivities(feat, q, chart, X, B=F64) -> np.ndarray:
    """∂q/∂x_i for every point: an (n, p, d) array in backend ``B``.

    With ``B = F64`` (the default) ``q`` and ``X`` are float64 arrays and the
    matrix is inverted by LAPACK; with an extended backend they are that
    backend's numbers and the p×p inverse is taken in mpmath.
    """
    if B is F64:
        _, _, J = feat.system(np.asarray(q, float), chart, X, F64, 2)
        Bm = feat.mixed(np.asarray(q, float), chart, X)
        return -np.einsum("pq,nqd->npd", np.linalg.inv(J), Bm)
    _, _, J = feat.system(q, chart, X, B, 2)
    Bm = feat.mixed(q, chart, X, B)
    Jinv = _backend_array(mp.inverse(_mp_matrix(J)), B)
    return -np.einsum("pq,nqd->npd", Jinv, Bm)


def canonical_names(feat) -> tuple:
    names = []
    for k, m in feat.canonical_shape.items():
        names.extend([f"{k}[{i}]" for i in range(m)] if m else [k])
    return tuple(names)


def _flat(feat, canon):
    out = []
    for k, m in feat.canonical_shape.items():
        v = canon[k]
        out.extend(v if m else [v])
    return out


def _canonical_jacobian_mp(feat, q_mp, chart) -> list:
    """G = ∂c/∂q by central differences at 60 digits (the map has no data), as rows of mpf.

    With h = 1e-20 the truncation (h² times the third derivative) and the rounding
    (1e-60/h) are both about 1e-40, far below what :data:`WORK_BITS` resolves.
    """
    with mp.workdps(60):
        q = [mp.mpf(x) for x in q_mp]
        h = mp.mpf(10) ** -20
        cols = []
        for j in range(len(q)):
            qp = list(q)
            qm = list(q)
            qp[j] += h
            qm[j] -= h
            fp = _flat(feat, feat.canonical(qp, chart, MP))
            fm = _flat(feat, feat.canonical(qm, chart, MP))
            cols.append([(a - b) / (2 * h) for a, b in zip(fp, fm)])
    return [list(r) for r in zip(*cols)]


def canonical_jacobian(feat, q_mp, chart) -> np.ndarray:
    """G = ∂c/∂q (float64) by central differences at 60 digits."""
    return np.array([[float(x) for x in row] for row in _canonical_jacobian_mp(feat, q_mp, chart)])


def canonical_sensitivities(feat, q_mp, chart, rows) -> np.ndarray:
    """∂c/∂x_i of the canonical parameters (flattened as ``canonical_names``): (n, c, d) float64.

    Computed at :data:`WORK_BITS` bits from the mpf minimiser ``q_mp`` and the
    decimal ``rows`` (in the minimiser's frame), then rounded once to float64.
    """
    with _working_precision():
        B, q, X = _extended_inputs(feat, q_mp, rows)
        S = sensitivities(feat, q, chart, X, B)
        Sc = np.einsum("cp,npd->ncd", _extended_jacobian(feat, q_mp, chart, B), S)
        return np.vectorize(float, otypes=[float])(Sc)


def canonical_covariance(feat, q_mp, chart, rows, sigma, objective=None, resolution: float = 0.0, balls: bool = True,
                         points=None, hessian=None):
    """(covariance as nested float lists, names, σ used, 'stated' | 'residuals', condition number).

    cov(c) = σ² G (Σ_i S_i S_iᵀ) Gᵀ, every step at :data:`WORK_BITS` bits; with
    no σ stated it is estimated from the residuals (``Feature.residual_sigma``,
    from ``objective``, the fit's Σ at the minimiser, when given).  An estimate
    below ``resolution`` (how far a residual can move while the parameters stay
    within their certified bounds) is noise of the minimiser's last digits, not
    of the data, and would differ from one solver path to the next: the
    residuals vanish to the certified precision, and σ̂ is 0.  Correlations
    below :data:`CORRELATION_FLOOR` are 0 (a point at the centroid and the
    direction of a line, exactly uncorrelated, came out as ±6e-46).  The scaled
    condition number of ``Feature.condition_matrix`` comes from the same
    extended evaluation.

    With ``balls`` (the default) the sums over the points are first evaluated
    as double-double balls (:func:`_ball_covariance`), whose result is used
    when their radii decide every published string; ``balls=False`` takes the
    MPFR route directly (the tests' independent evaluation).  ``points`` (the
    rows already as double-double balls) and ``hessian`` (an enclosure of J
    over a box, ``(mid, rad, J)``: the double-double polish's, which holds the
    certified minimiser) only spare the ball route work.
    """
    with _working_precision():
        fast = _ball_covariance(feat, q_mp, chart, rows, sigma, objective, resolution, points, hessian) \
            if balls else None
        if fast is not None:
            return fast
        B, q, X = _extended_inputs(feat, q_mp, rows)
        if sigma is None:
            sigma = feat.residual_sigma(q, chart, X, B, objective)
            if sigma < resolution:
                sigma = 0.0
            source = "residuals"
        else:
            source = "stated"
        # Σ_i S_i S_iᵀ = J⁻¹ (Σ_i B_i B_iᵀ) J⁻ᵀ with B_i = ∂F/∂x_i: one pass over the points
        # only the noise coordinates are random (range data: the ranges, seed 000 §2.3)
        J, gram = feat.hessian_and_mixed_gram(q, chart, X, B, feat.noise_coordinates)
        Jinv = mp.inverse(_mp_matrix(J))
        G = _mp_matrix(_canonical_jacobian_mp(feat, q_mp, chart)) * Jinv
        cov = G * _mp_matrix(gram) * G.T
        s2 = mp.mpf(sigma) ** 2
        matrix = [[float(_resolved(cov, i, j) * s2) for j in range(cov.cols)] for i in range(cov.rows)]
        cond = scaled_condition(feat.condition_matrix(q, chart, X, B, J))
        return matrix, canonical_names(feat), float(sigma), source, cond


def _ball_covariance(feat, q_mp, chart, rows, sigma, objective, resolution, points=None, hessian=None):
    """:func:`canonical_covariance`'s result from double-double balls, or None where they cannot decide it.

    J and Σ_i B_i B_iᵀ are evaluated by the feature's own formulas in
    :data:`~reference.numerics.ddball.DDB` (each entry a midpoint with a
    rigorous radius, at numpy speed), the p×p algebra on their midpoints at
    :data:`WORK_BITS` bits as in the MPFR route, and the entries' errors are
    bounded from the radii (:func:`_covariance_bounds`).  The result is
    returned only when every published string is decided by its bound: each
    entry's 7-digit string (the same at both ends of its interval), each
    correlation's side of :data:`CORRELATION_FLOOR`, the condition number's
    4-digit and 2-digit strings and its side of the ill-conditioning limit.
    Otherwise (or when a formula cannot run on balls: a comparison, an
    enclosure reaching a square root's or quotient's singularity) the caller
    takes the MPFR route, which then decides the strings.  Published bytes are
    those of the exact quantity rounded once either way.

    ``points`` is ``DDB.array(rows)`` when the caller has it.  ``hessian`` =
    ``(mid, rad, J)``, J enclosed over the box [mid ± rad] (the double-double
    polish's second step, :func:`~reference.fitting.solver.polish_ddb`: ~1e-21
    relative, far narrower than the 7 digits need), is used for J when the box
    holds q_mp (:func:`_box_holds`), and then only Σ_i B_i B_iᵀ is summed over
    the points (``mixed_gram``, about 60 % of ``hessian_and_mixed_gram``'s
    time); a wider J only makes the strings less often decided.
    """
    from ..numerics.ddball import DDB, ddb
    if not (feat.fast_intervals and feat.ball_covariance):
        return None
    try:
        q = [ddb(x) for x in q_mp]
        X = _points(rows, DDB) if points is None else points
        if sigma is None:
            if objective is None:
                return None
            sig = feat.residual_sigma(q, chart, X, DDB, objective)
            if sig < resolution:
                sig = 0.0
            source = "residuals"
        else:
            sig, source = sigma, "stated"
        if hessian is not None and _box_holds(hessian[0], hessian[1], q_mp):
            J = hessian[2]
            gram = feat.mixed_gram(q, chart, X, DDB, feat.noise_coordinates)
        else:
            J, gram = feat.hessian_and_mixed_gram(q, chart, X, DDB, feat.noise_coordinates)
        Jm, Jr = _mid_rad(J)
        Sm, Sr = _mid_rad(gram)
        Hm, Hr = (Jm, Jr) if feat.condition_matrix(q, chart, X, DDB, J) is J else \
            _mid_rad(feat.condition_matrix(q, chart, X, DDB, J))
    except (TypeError, ValueError, ArithmeticError, ZeroDivisionError):
        return None
    Gc = _mp_matrix(_canonical_jacobian_mp(feat, q_mp, chart))
    try:
        bounds = _covariance_bounds(Jm, Jr, Sm, Sr, Gc)
    except ZeroDivisionError:
        return None
    if bounds is None:
        return None
    cov, err = bounds
    s2 = mp.mpf(sig) ** 2
    if not (s2 > 0 and all(mp.isfinite(x) for x in list(cov) + list(err))):
        return None     # σ̂ = 0 (exact data) or a singular J: the MPFR route says what is printed then
    matrix = []
    for i in range(cov.rows):
        row = []
        for j in range(cov.cols):
            got = _decided_entry(cov, err, i, j, s2)
            if got is None:
                return None
            row.append(got)
        matrix.append(row)
    cond = _decided_condition(Hm, Hr)
    if cond is None:
        return None
    return matrix, canonical_names(feat), float(sig), source, cond


def _box_holds(mid, rad, q) -> bool:
    """Whether every q_j lies in [mid_j − rad_j, mid_j + rad_j], the differences rounded outwards."""
    if len(mid) != len(q) or len(rad) != len(q):
        return False
    for m, r, x in zip(mid, rad, q):
        r = mp.mpf(r)
        if not (mp.fsub(x, m, rounding="u") <= r and mp.fsub(x, m, rounding="d") >= -r):
            return False
    return True


def _mid_rad(A):
    """(midpoints, radii) of a matrix of balls (a DDBall or an object array of ball scalars) as mp matrices."""
    from ..numerics.ddball import ddb, mid_rad_mpf
    A = ddb(np.asarray(A, dtype=object) if not hasattr(A, "hi") else A)
    n, m = A.shape
    mid, rad = mp.matrix(n, m), mp.matrix(n, m)
    for i in range(n):
        for j in range(m):
            mid[i, j], rad[i, j] = mid_rad_mpf(A[i, j])
    return mid, rad


def _abs_matrix(A):
    return mp.matrix([[abs(A[i, j]) for j in range(A.cols)] for i in range(A.rows)])


def _covariance_bounds(Jm, Jr, Sm, Sr, Gc):
    """(cov, err): the covariance (unscaled by σ²) from the midpoints and an elementwise bound of its error.

    With J* = Jm + ΔJ, |ΔJ| ≤ Jr, and S* = Sm + ΔS, |ΔS| ≤ Sr (the balls),
    J*⁻¹ − Jm⁻¹ = −Jm⁻¹ ΔJ Jm⁻¹ + Jm⁻¹ ΔJ Jm⁻¹ ΔJ J*⁻¹, so elementwise
    |J*⁻¹ − Jm⁻¹| ≤ |Jm⁻¹| Jr |Jm⁻¹| + ‖Jm⁻¹‖∞ η²/(1 − η) with
    η = ‖ |Jm⁻¹| Jr ‖∞ (required < 1/2); then with G = Gc Jm⁻¹ and
    |G* − G| ≤ |Gc| |J*⁻¹ − Jm⁻¹| =: D, every term of G* S* G*ᵀ − G Sm Gᵀ has
    a Δ factor, so the error is at most (|G| + D)(|Sm| + Sr)(|G| + D)ᵀ − |G||Sm||G|ᵀ.
    The rounding of the p×p algebra itself at :data:`WORK_BITS` bits is covered
    by adding 2⁻¹⁰⁰ · (1 + Skeel's condition ‖|Jm⁻¹||Jm|‖∞) of |G||Sm||G|ᵀ
    (the computed inverse's backward error is a few units of 2⁻¹²⁸ of |Jm|).
    None when η is not small.
    """
    Jinv = mp.inverse(Jm)
    Ai = _abs_matrix(Jinv)
    X = Ai * Jr
    eta = mp.mnorm(X, "inf")
    if not eta < mp.mpf("1e-6"):
        return None
    second = mp.mnorm(Jinv, "inf") * eta**2 / (1 - eta)
    p = Jm.rows
    dJinv = Ai * Jr * Ai + mp.matrix([[second] * p for _ in range(p)])
    G = Gc * Jinv
    Ga = _abs_matrix(G)
    D = _abs_matrix(Gc) * dJinv
    Sa = _abs_matrix(Sm)
    base = Ga * Sa * Ga.T
    wide = (Ga + D) * (Sa + Sr) * (Ga + D).T
    skeel = mp.mnorm(Ai * _abs_matrix(Jm), "inf")
    rnd = mp.mpf(2) ** -100 * (1 + skeel)
    cov = G * Sm * G.T
    err = mp.matrix(cov.rows, cov.cols)
    for i in range(cov.rows):
        for j in range(cov.cols):
            err[i, j] = (wide[i, j] - base[i, j]) * (1 + mp.mpf(2) ** -90) + rnd * base[i, j]
    return cov, err


def _decided_entry(cov, err, i, j, s2):
    """The published float of entry (i, j) scaled by s2, or None when its bound does not decide its string."""
    c, e = cov[i, j], err[i, j]
    if i != j:
        lo_ii = mp.fsub(abs(cov[i, i]), err[i, i], rounding="d")
        lo_jj = mp.fsub(abs(cov[j, j]), err[j, j], rounding="d")
        hi_ii = mp.fadd(abs(cov[i, i]), err[i, i], rounding="u")
        hi_jj = mp.fadd(abs(cov[j, j]), err[j, j], rounding="u")
        small_hi = mp.fadd(abs(c), e, rounding="u")
        big_lo = mp.fsub(abs(c), e, rounding="d")
        if lo_ii >= 0 and lo_jj >= 0 and small_hi * (1 + mp.mpf(2) ** -100) <= CORRELATION_FLOOR * mp.sqrt(lo_ii * lo_jj) * (1 - mp.mpf(2) ** -100):
            return 0.0
        if not big_lo * (1 - mp.mpf(2) ** -100) > CORRELATION_FLOOR * mp.sqrt(hi_ii * hi_jj) * (1 + mp.mpf(2) ** -100):
            return None
    lo = mp.fmul(mp.fsub(c, e, rounding="d"), s2, rounding="d")
    hi = mp.fmul(mp.fadd(c, e, rounding="u"), s2, rounding="u")
    if f"{float(lo):.6e}" != f"{float(hi):.6e}":
        return None
    return float(c * s2)


def _decided_condition(Hm, Hr):
    """:func:`scaled_condition` of the exact matrix within balls (Hm, Hr), or None when they do not decide its strings.

    The scaled matrix is enclosed in mpmath intervals; by Weyl's inequality
    every singular value of any matrix in the enclosure is within δ = the
    Frobenius norm of its radii (plus the SVD's own rounding) of those of its
    midpoint, which bounds the condition number.  Decided when both ends give
    the same 4-digit string, the same 2-digit string (the warning) and the same
    side of 1e8.
    """
    from mpmath import iv
    n = Hm.rows
    saved = iv.prec
    iv.prec = WORK_BITS
    try:
        Hi = [[iv.mpf([mp.fsub(Hm[i, j], Hr[i, j], rounding="d"), mp.fadd(Hm[i, j], Hr[i, j], rounding="u")])
               for j in range(n)] for i in range(n)]
        d = []
        for i in range(n):
            a = abs(Hi[i][i])
            if not mp.make_mpf(a._mpi_[0]) > mp.mpf("1e-300"):
                return None
            d.append(iv.sqrt(a))
        Hs = [[Hi[i][j] / (d[i] * d[j]) for j in range(n)] for i in range(n)]
    finally:
        iv.prec = saved
    ends = [[(mp.make_mpf(x._mpi_[0]), mp.make_mpf(x._mpi_[1])) for x in row] for row in Hs]
    if not all(mp.isfinite(a) and mp.isfinite(b) for row in ends for a, b in row):
        return None
    mid = mp.matrix([[(a + b) / 2 for a, b in row] for row in ends])
    delta = mp.sqrt(sum(((b - a) / 2 * (1 + mp.mpf(2) ** -100)) ** 2 for row in ends for a, b in row))
    s = mp.svd_r(mid, compute_uv=False)
    smax, smin = max(s), min(s)
    delta = delta + mp.mpf(2) ** -100 * smax * n
    if not smin > 2 * delta:
        return None
    lo = float(mp.fdiv(smax - delta, smin + delta, rounding="d"))
    hi = float(mp.fdiv(smax + delta, smin - delta, rounding="u"))
    if f"{lo:.3e}" != f"{hi:.3e}" or f"{lo:.1e}" != f"{hi:.1e}" or (lo < 1e8) != (hi < 1e8):
        return None
    return float(smax / smin)


#: a correlation below this is 0 within what the WORK_BITS evaluation resolves (its rounding over 10⁵
#: points is about 1e-33 of √(C_ii C_jj)); printing it would print rounding noise
CORRELATION_FLOOR = mp.mpf("1e-24")


def _resolved(cov, i, j):
    """cov[i, j], or 0 for an off-diagonal entry below :data:`CORRELATION_FLOOR` of √(C_ii C_jj)."""
    c = cov[i, j]
    if i != j and abs(c) <= CORRELATION_FLOOR * mp.sqrt(abs(cov[i, i] * cov[j, j])):
        return mp.zero
    return c


def scaled_condition(H) -> float:
    """Condition number of H scaled to a unit diagonal, from mpmath's SVD at the current precision.

    ``H`` is a square matrix of numbers of any backend (nested lists or an array).
    """
    Hm = _mp_matrix(H if isinstance(H, list) else np.asarray(H).tolist())
    n = Hm.rows
    d = [mp.sqrt(max(abs(Hm[i, i]), mp.mpf("1e-300"))) for i in range(n)]
    Hs = mp.matrix(n, n)
    for i in range(n):
        for j in range(n):
            Hs[i, j] = Hm[i, j] / (d[i] * d[j])
    if not all(mp.isfinite(Hs[i, j]) for i in range(n) for j in range(n)):
        return math.inf
    s = mp.svd_r(Hs, compute_uv=False)
    lo, hi = min(s), max(s)
    return float(hi / lo) if lo > 0 else math.inf
