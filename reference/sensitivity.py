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
"""
from __future__ import annotations

import numpy as np
from mpmath import mp

from .arith import F64, MP

__all__ = ["sensitivities", "canonical_sensitivities", "canonical_jacobian", "canonical_covariance", "canonical_names"]


def sensitivities(feat, q, chart, X) -> np.ndarray:
    """∂q/∂x_i for every point: an (n, p, d) float64 array."""
    _, _, J = feat.system(np.asarray(q, float), chart, X, F64, 2)
    Bm = feat.mixed(np.asarray(q, float), chart, X)
    return -np.einsum("pq,nqd->npd", np.linalg.inv(J), Bm)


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


def canonical_jacobian(feat, q_mp, chart) -> np.ndarray:
    """G = ∂c/∂q by central differences at 40 digits (the map has no data)."""
    with mp.workdps(40):
        q = [mp.mpf(x) for x in q_mp]
        h = mp.mpf(10) ** -15
        cols = []
        for j in range(len(q)):
            qp = list(q)
            qm = list(q)
            qp[j] += h
            qm[j] -= h
            fp = _flat(feat, feat.canonical(qp, chart, MP))
            fm = _flat(feat, feat.canonical(qm, chart, MP))
            cols.append([float((a - b) / (2 * h)) for a, b in zip(fp, fm)])
    return np.array(cols).T


def canonical_sensitivities(feat, q, chart, X, q_mp) -> np.ndarray:
    """∂c/∂x_i of the canonical parameters (flattened as ``canonical_names``): (n, c, d)."""
    S = sensitivities(feat, q, chart, X)
    G = canonical_jacobian(feat, q_mp, chart)
    return np.einsum("cp,npd->ncd", G, S)


def canonical_covariance(feat, q, chart, X, sigma, q_mp):
    """(covariance as nested lists, names, σ used, 'stated' | 'residuals')."""
    if sigma is None:
        sigma = feat.residual_sigma(q, chart, X)
        source = "residuals"
    else:
        source = "stated"
    S = sensitivities(feat, q, chart, X)
    if feat.noise_coordinates is not None:
        # only these data coordinates are random (range data: the ranges, seed 000 §2.3)
        S = S[:, :, list(feat.noise_coordinates)]
    cov_q = sigma**2 * np.einsum("npd,nrd->pr", S, S)
    G = canonical_jacobian(feat, q_mp, chart)
    cov = G @ cov_q @ G.T
    return cov.tolist(), canonical_names(feat), float(sigma), source
