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

import numpy as np
from mpmath import mp

from ..numerics.arith import F64, GM, MP, gm_precision, to_mp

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


def _extended_inputs(feat, q_mp, rows):
    """(backend, minimiser, points) in the feature's extended backend at the current precision."""
    B = _extended(feat)
    return B, [B.number(x) for x in q_mp], B.array(rows)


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


def canonical_covariance(feat, q_mp, chart, rows, sigma, objective=None, resolution: float = 0.0):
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
    """
    with _working_precision():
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
