"""Certification: a verified enclosure of the minimiser by Krawczyk's test.

For the equations F(q) = 0 that define the fit (F = ∇E), a point
approximation c, a preconditioner Y ≈ J(c)⁻¹ and a box X ∋ c, the Krawczyk
operator

.. math::
   K(X) = c - Y F(c) + (I - Y\\,J(X))(X - c)

is evaluated in interval arithmetic (``mpmath.iv``), with the data as the
intervals that enclose their decimal values and J(X) an interval enclosure of
the exact Hessian over the whole box.  If K(X) lies in the interior of X, the
box holds exactly one zero of F, and it lies in K(X) ∩ X (Krawczyk 1969;
Moore, Kearfott & Cloud, *Introduction to Interval Analysis*, §8.2).  If, in
addition, the interval Cholesky factorisation of J(X) succeeds with positive
pivots, every symmetric matrix in J(X) is positive definite, so that zero is a
strict local minimiser.  Nothing here can rule out a lower minimum elsewhere:
that is what the solver's several starts are for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mpmath import iv, mp

from .arith import IV, iv_hi, iv_lo

__all__ = ["Enclosure", "krawczyk", "interval_cholesky_pd"]


@dataclass(frozen=True)
class Enclosure:
    success: bool
    lo: tuple           # mpf lower ends, one per parameter
    hi: tuple
    positive_definite: bool
    message: str
    box: tuple          # the final box as iv intervals (for mapping to canonical)


def _subset_interior(k, x) -> bool:
    return iv_lo(k) > iv_lo(x) and iv_hi(k) < iv_hi(x)


def interval_cholesky_pd(A) -> bool:
    """True if the interval Cholesky of the symmetric interval matrix A succeeds.

    Success with positive pivots proves every symmetric matrix in A positive
    definite (Alefeld & Mayer 1993; Rump 2006, *Verification of positive
    definiteness*).
    """
    n = len(A)
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j][j]
        for k in range(j):
            s = s - L[j][k] ** 2
        if not iv_lo(s) > 0:
            return False
        L[j][j] = iv.sqrt(s)
        for i in range(j + 1, n):
            t = A[i][j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / L[j][j]
    return True


def krawczyk(system, c, scales, pd_blocks, J_approx=None, tries: int = 8) -> Enclosure:
    """Verify a zero of ``system`` near the mpf vector ``c``.

    ``system(q_iv, order)`` returns (E, F, J) as interval objects for interval
    parameters ``q_iv``; ``J_approx`` (p×p mpf, optional) is an approximate
    Jacobian at c for the preconditioner; ``scales`` give each parameter's magnitude, used only
    for the smallest box tried.
    """
    p = len(c)
    c_iv = [iv.mpf(ci) for ci in c]
    _, Fc, _ = system(c_iv, 1)
    if J_approx is None:
        _, _, J0 = system(c_iv, 2)
        J_approx = [[(iv_lo(J0[i, j]) + iv_hi(J0[i, j])) / 2 for j in range(p)] for i in range(p)]
    Jmid = mp.matrix([[J_approx[i][j] for j in range(p)] for i in range(p)])
    try:
        Y = mp.inverse(Jmid)
    except ZeroDivisionError:
        return Enclosure(False, (), (), False, "the Hessian is singular at the solution", ())
    Fmid = mp.matrix([(iv_lo(f) + iv_hi(f)) / 2 for f in Fc])
    delta = Y * Fmid
    floor = mp.mpf(2) ** (-iv.prec + 16)
    r = [4 * abs(delta[j]) + floor * (abs(c[j]) + scales[j]) for j in range(p)]
    Yiv = [[iv.mpf(Y[i, j]) for j in range(p)] for i in range(p)]
    for _ in range(tries):
        X = [iv.mpf([c[j] - r[j], c[j] + r[j]]) for j in range(p)]
        _, _, JX = system(X, 2)
        K = []
        for i in range(p):
            acc = c_iv[i]
            for j in range(p):
                acc = acc - Yiv[i][j] * Fc[j]
            for j in range(p):
                m = (1 if i == j else 0) - sum((Yiv[i][l] * JX[l, j] for l in range(p)), iv.mpf(0))
                acc = acc + m * (X[j] - c_iv[j])
            K.append(acc)
        if all(_subset_interior(K[j], X[j]) for j in range(p)):
            box = [iv.mpf([max(iv_lo(K[j]), iv_lo(X[j])), min(iv_hi(K[j]), iv_hi(X[j]))]) for j in range(p)]
            pd = all(
                interval_cholesky_pd([[JX[i, j] for j in blk] for i in blk]) for blk in pd_blocks
            )
            msg = "Krawczyk test passed" if pd else "the Hessian is not positive definite at the solution"
            return Enclosure(True, tuple(iv_lo(b) for b in box), tuple(iv_hi(b) for b in box), pd, msg, tuple(box))
        # epsilon-inflation (Rump): grow the box around what K produced
        r = [max(2 * r[j], 2 * max(abs(iv_lo(K[j]) - c[j]), abs(iv_hi(K[j]) - c[j]))) for j in range(p)]
    return Enclosure(False, (), (), False, "the Krawczyk test did not verify a unique solution", ())
