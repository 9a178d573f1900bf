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

**Fast evaluation.**  Only F(c) has to be enclosed to the working precision;
J(X) only has to be an enclosure, and one of float64 width is plenty, since it
enters through I − Y J(X), whose norm is then about κ·10⁻¹⁶ ≪ 1.  With
``fast`` (:class:`FastEvaluators`) the test takes F(c) in Arb ball arithmetic
(:data:`reference.numerics.arith.ARB`, at the working precision) and J(X) in float64
interval arrays (:mod:`reference.numerics.fastiv`), with a float64 preconditioner Y
used exactly in both terms, and proves positive definiteness by the interval
Cholesky factorisation of that float64 J(X).  Every step is an enclosure, so
the theorem applies unchanged.  When the fast route cannot decide — a formula
it cannot evaluate, an enclosure too wide for the test, a failed Cholesky
pivot — the test is run again entirely in ``mpmath.iv`` as before (reusing
F(c) when that was enclosed), so the fast route can only save time, never
change a verdict into a weaker one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import mpmath
import numpy as np
from mpmath import iv, mp

from ..numerics import fastiv
from ..numerics.arith import iv_hi, iv_lo
from ..numerics.fastiv import FIV

__all__ = ["Enclosure", "FastEvaluators", "krawczyk", "krawczyk_balls", "interval_cholesky_pd", "fiv_of_balls"]

# errors by which the fast route says it cannot evaluate a formula or a box
_CANNOT = (TypeError, ValueError, ArithmeticError)
# the float64 J(X) must agree with the approximate Hessian to this scaled
# tolerance: a guard against a formula that runs in FIV but means something else
_SANITY = 1e-3


@dataclass(frozen=True)
class Enclosure:
    success: bool
    lo: tuple           # mpf lower ends, one per parameter
    hi: tuple
    positive_definite: bool
    message: str
    box: tuple          # the final box as iv intervals (for mapping to canonical)
    method: str = "iv"  # "fast" (Arb F(c), float64 J(X)) or "iv" (mpmath.iv throughout)


@dataclass(frozen=True)
class FastEvaluators:
    """The fast enclosures of the fit's equations (see the module docstring).

    ``gradient(c)`` encloses F at the mpf point c, as a list of iv intervals;
    ``jacobian(X)`` encloses J over the box X (a list of iv intervals) as a
    p×p :class:`~reference.numerics.fastiv.FIV`.
    """

    gradient: Callable
    jacobian: Callable


def fiv_of_balls(A) -> FIV:
    """Float64 intervals that contain the double-double balls A (:mod:`reference.numerics.ddball`), rounded outward.

    A ball hi + lo ± rad lies in [hi − w, hi + w] with w ≥ |lo| + rad (w is
    fl(|lo| + rad) enlarged by 2⁻⁵⁰, more than that sum's rounding); each end,
    rounded to nearest, is then moved one float64 outward.
    """
    from ..numerics.ddball import ddb

    b = ddb(A if hasattr(A, "hi") else np.asarray(A, dtype=object))
    with np.errstate(over="ignore", invalid="ignore"):
        w = (np.abs(b.lo) + b.rad) * (1 + 2.0**-50)
        lo = np.nextafter(b.hi - w, -np.inf)
        hi = np.nextafter(b.hi + w, np.inf)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ArithmeticError("a ball too wide for float64 intervals")
    return FIV(lo, hi)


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


def _finite_iv(xs) -> bool:
    return all(mpmath.isfinite(iv_lo(x)) and mpmath.isfinite(iv_hi(x)) for x in xs)


def krawczyk(system, c, scales, pd_blocks, J_approx=None, tries: int = 8, fast: FastEvaluators | None = None) -> Enclosure:
    """Verify a zero of ``system`` near the mpf vector ``c``.

    ``system(q_iv, order)`` returns (E, F, J) as interval objects for interval
    parameters ``q_iv``; ``J_approx`` (p×p mpf, optional) is an approximate
    Jacobian at c for the preconditioner; ``scales`` give each parameter's magnitude, used only
    for the smallest box tried.  With ``fast``, the fast route is tried
    first and ``system`` is used only if it cannot decide.
    """
    Fc = None
    if fast is not None and J_approx is not None:
        try:
            Fc = list(fast.gradient(c))
            if not _finite_iv(Fc):
                Fc = None
            else:
                enc = _krawczyk_fast(fast.jacobian, Fc, c, scales, pd_blocks, J_approx, tries)
                if enc is not None:
                    return enc
        except _CANNOT:
            pass
    return _krawczyk_iv(system, Fc, c, scales, pd_blocks, J_approx, tries)


def _radii(delta, c, scales):
    floor = mp.mpf(2) ** (-iv.prec + 16)
    return [4 * abs(delta[j]) + floor * (abs(c[j]) + scales[j]) for j in range(len(c))]


def _inflate(r, K, c):
    """Epsilon-inflation (Rump): grow the box around what K produced."""
    return [max(2 * r[j], 2 * max(abs(iv_lo(K[j]) - c[j]), abs(iv_hi(K[j]) - c[j]))) for j in range(len(c))]


def _guard_scales(A):
    """Row and column scales d of the guard |mid J(X) − A| ≤ _SANITY d dᵀ.

    d_j = √|A_jj|, at least 10⁻¹⁵⁰; a zero diagonal entry (a multiplier of a
    Lagrange system, :class:`~reference.geometry.sphere_directional.SphereDirectionalCusp`)
    takes the d_j that makes its row's largest scaled entry |A_ij|/(d_i d_j) equal to 1.
    """
    d = np.sqrt(np.abs(np.diag(A)))
    pos = d > 0
    for j in np.nonzero(~pos)[0]:
        ratios = np.abs(A[j, pos]) / d[pos]
        if ratios.size and np.max(ratios) > 0:
            d[j] = np.max(ratios)
    return np.maximum(d, 1e-150)


def _krawczyk_fast(jacobian, Fc, c, scales, pd_blocks, J_approx, tries):
    """The test with F(c) given as iv intervals and J(X) from ``jacobian`` (FIV); None if undecided.

    Y is a float64 matrix, taken as exact in both c − Y F(c) (in iv at the
    working precision) and I − Y J(X) (in float64 intervals).
    """
    p = len(c)
    A = np.array([[float(J_approx[i][j]) for j in range(p)] for i in range(p)])
    if not np.all(np.isfinite(A)):
        return None
    try:
        Y = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(Y)):
        return None
    c_iv = [iv.mpf(ci) for ci in c]
    Yiv = [[iv.mpf(float(Y[i, j])) for j in range(p)] for i in range(p)]
    YF = [sum((Yiv[i][j] * Fc[j] for j in range(p)), iv.mpf(0)) for i in range(p)]
    centre = [c_iv[i] - YF[i] for i in range(p)]
    r = _radii([(iv_lo(y) + iv_hi(y)) / 2 for y in YF], c, scales)
    Yf = FIV(Y)
    I = FIV(np.eye(p))
    d = _guard_scales(A)
    for _ in range(tries):
        X = [iv.mpf([c[j] - r[j], c[j] + r[j]]) for j in range(p)]
        JX = jacobian(X)
        if JX.shape != (p, p) or not (np.all(np.isfinite(JX.lo)) and np.all(np.isfinite(JX.hi))):
            return None
        # a wrong formula would show as a Hessian far from the approximate one
        if np.any(np.abs(JX.mid() - A) > _SANITY * np.outer(d, d)):
            return None
        M = I - Yf @ JX
        D = fastiv.fiv(np.array([X[j] - c_iv[j] for j in range(p)], dtype=object))
        t = M @ D
        K = [centre[j] + fastiv.to_iv(t[j]) for j in range(p)]
        if all(_subset_interior(K[j], X[j]) for j in range(p)):
            box = [iv.mpf([max(iv_lo(K[j]), iv_lo(X[j])), min(iv_hi(K[j]), iv_hi(X[j]))]) for j in range(p)]
            if not all(fastiv.interval_cholesky_pd(JX[np.ix_(blk, blk)]) for blk in pd_blocks):
                return None  # maybe only too wide in float64: let mpmath.iv decide
            return Enclosure(True, tuple(iv_lo(b) for b in box), tuple(iv_hi(b) for b in box), True,
                             "Krawczyk test passed", tuple(box), "fast")
        r = _inflate(r, K, c)
    return None


def krawczyk_balls(gradient, c, scales, pd_blocks, J, reach, J_approx, tries: int = 8) -> Enclosure:
    """The fast test with one enclosure J of the Jacobian in double-double balls, valid over ``reach``.

    ``gradient(c)`` encloses F(c) (iv intervals, at the working precision);
    ``J`` (p×p balls, :mod:`reference.numerics.ddball`) encloses the Jacobian
    over the box ``reach`` (a list of (lo, hi) mpf pairs), which every box
    tried must lie in; ``J_approx`` (float64) is the approximate Hessian of the
    guard (:data:`_SANITY`).  The preconditioner is the float64 inverse Y₀ of
    J's midpoints refined once in double-double, Y = Y₀ + Y₀(I − J_mid Y₀),
    whose entries (exact sums of two float64 numbers) are used exactly: then
    ‖I − Y J(X)‖ is about (κu)² plus J's relative width instead of κu, so the
    term (I − Y J(X))(X − c) stays far below the working precision even when
    the centre c is only ~32 digits accurate, and K(X) is as narrow as when it
    is polished to the working precision.  I − Y J(X) is enclosed in balls and
    rounded outward to float64 intervals for the product with X − c; positive
    definiteness is proved by the interval Cholesky factorisation of J in
    float64 intervals.  Returns an unsuccessful Enclosure with method
    ``"undecided"`` when it cannot decide (the caller has another route).
    """
    from ..numerics.ddball import DDBall, ddb

    undecided = Enclosure(False, (), (), False, "the fast route could not decide the Krawczyk test", (), "undecided")
    p = len(c)
    try:
        Jb = ddb(J if hasattr(J, "hi") else np.asarray(J, dtype=object))
        JF = fiv_of_balls(Jb)
        A = np.asarray(J_approx, dtype=float)
        if Jb.shape != (p, p) or not np.all(np.isfinite(A)):
            return undecided
        if np.any(np.abs(JF.mid() - A) > _SANITY * np.outer(_guard_scales(A), _guard_scales(A))):
            return undecided
        Y0 = np.linalg.inv(Jb.hi)
        if not np.all(np.isfinite(Y0)):
            return undecided
        Y0b = DDBall(Y0)
        R = DDBall(np.eye(p)) - DDBall(Jb.hi, Jb.lo) @ Y0b
        Yb = Y0b + Y0b @ R
        Y = DDBall(Yb.hi, Yb.lo)                                # a chosen matrix: its midpoints, exactly
        M = fiv_of_balls(DDBall(np.eye(p)) - Y @ Jb)
        Fc = list(gradient(c))
        if not _finite_iv(Fc):
            return undecided
    except (np.linalg.LinAlgError, *_CANNOT):
        return undecided
    Yiv = [[iv.mpf(float(Y.hi[i, j])) + iv.mpf(float(Y.lo[i, j])) for j in range(p)] for i in range(p)]
    c_iv = [iv.mpf(ci) for ci in c]
    YF = [sum((Yiv[i][j] * Fc[j] for j in range(p)), iv.mpf(0)) for i in range(p)]
    centre = [c_iv[i] - YF[i] for i in range(p)]
    r = _radii([(iv_lo(y) + iv_hi(y)) / 2 for y in YF], c, scales)
    for _ in range(tries):
        X = [iv.mpf([c[j] - r[j], c[j] + r[j]]) for j in range(p)]
        if not all(iv_lo(x) >= lo and iv_hi(x) <= hi for x, (lo, hi) in zip(X, reach)):
            return undecided
        D = fastiv.fiv(np.array([X[j] - c_iv[j] for j in range(p)], dtype=object))
        t = M @ D
        K = [centre[j] + fastiv.to_iv(t[j]) for j in range(p)]
        if all(_subset_interior(K[j], X[j]) for j in range(p)):
            box = [iv.mpf([max(iv_lo(K[j]), iv_lo(X[j])), min(iv_hi(K[j]), iv_hi(X[j]))]) for j in range(p)]
            if not all(fastiv.interval_cholesky_pd(JF[np.ix_(blk, blk)]) for blk in pd_blocks):
                return undecided
            return Enclosure(True, tuple(iv_lo(b) for b in box), tuple(iv_hi(b) for b in box), True,
                             "Krawczyk test passed", tuple(box), "fast")
        r = _inflate(r, K, c)
    return undecided


def _krawczyk_iv(system, Fc, c, scales, pd_blocks, J_approx, tries) -> Enclosure:
    """The test entirely in ``mpmath.iv`` (F(c) reused when given)."""
    p = len(c)
    c_iv = [iv.mpf(ci) for ci in c]
    if Fc is None:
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
    r = _radii([delta[j] for j in range(p)], c, scales)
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
        r = _inflate(r, K, c)
    return Enclosure(False, (), (), False, "the Krawczyk test did not verify a unique solution", ())
