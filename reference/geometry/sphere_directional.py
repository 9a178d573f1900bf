"""Directional fitting of a sphere to range data from a scanner at the origin.

The error of a point is measured along its own scan ray (seed 000, §3.1).  With
p_i = U·A_i, V_i = U − p_i A_i and q_i = ‖V_i‖ (see :mod:`.sphere_range`):

* **hit** (q_i < R): the ray enters the sphere at range p_i − s_i,
  s_i = √(R² − q_i²), and the interior error is f_i = p_i − s_i − d_i (eq. 3.1.3);
* **miss** (q_i ≥ R, tangency included): the model point is the point of the
  sphere nearest the ray, and the exterior error is
  g_i = √((p_i − d_i)² + (q_i − R)²) (eq. 3.1.4).

E = Σ_hit f_i² + Σ_miss g_i² (eq. 3.1.5) is continuous; its gradient is
infinite where a ray touches the sphere (s_i → 0 on the hit side), so a
minimiser never lies there, and near it the branch of every point is fixed.

Closed forms, in V_i and A_i (the seed's U = V_i + p_i A_i substituted):

.. math::
   \\tfrac12\\nabla f_i^2 = \\frac{f_i}{s_i} V_i + f_i A_i, \\qquad
   \\tfrac12\\nabla^2 f_i^2 = \\frac{f_i}{s_i} I + \\Big(1 - \\frac{f_i}{s_i}\\Big) A_iA_i^T
     + \\frac{1}{s_i}(A_iV_i^T + V_iA_i^T) + \\frac{p_i - d_i}{s_i^3} V_iV_i^T,

.. math::
   \\tfrac12\\nabla g_i^2 = \\Big(1 - \\frac{R}{q_i}\\Big) V_i + (p_i - d_i) A_i, \\qquad
   \\tfrac12\\nabla^2 g_i^2 = \\Big(1 - \\frac{R}{q_i}\\Big) I + \\frac{R}{q_i} A_iA_i^T
     + \\frac{R}{q_i^3} V_iV_i^T

(eq. 3.2.2, 3.2.4; A.2.6, A.2.7, A.2.11, A.2.12).  Mixed derivatives for the
sensitivities (eq. 3.2.5–3.2.11; A.3), with τ = V_i·t for a bearing tangent t:

.. math::
   \\tfrac12\\partial_{d_i}\\nabla f_i^2 = -\\frac{1}{s_i} V_i - A_i, \\qquad
   \\tfrac12 D_t\\nabla f_i^2 = -τ\\frac{p_i(p_i - d_i) - s_i^2}{s_i^3} V_i
     - τ\\frac{2(p_i - s_i) - d_i}{s_i} A_i - \\frac{f_i (p_i - s_i)}{s_i}\\, t,

.. math::
   \\tfrac12\\partial_{d_i}\\nabla g_i^2 = -A_i, \\qquad
   \\tfrac12 D_t\\nabla g_i^2 = -τ\\frac{R p_i}{q_i^3} V_i + τ\\frac{R}{q_i} A_i
     + \\Big(\\frac{R p_i}{q_i} - d_i\\Big) t .

The interior forms correct two slips in the seed: in (3.2.5)/(A.3.1) the A_i
term of −∇f_i is +(p_i − s_i)/s_i A_i in the seed's U-form (the seed has a minus),
and in (3.2.9)/(A.3.6) the coefficient of A_iU^T does not match numerical
differentiation; the exterior forms (3.2.9), (A.3.8) agree.  Everything here
is checked against 50-digit numerical differentiation in the tests.

A free radius adds, for hits, ½∂f²/∂R = −f R/s, ½∂∇f²/∂R = −R(p − d)/s³ V − R/s A,
½∂²f²/∂R² = R²/s² + f q²/s³, ½∂²f²/∂R∂d = R/s, ½D_t∂f²/∂R = Rτ(p(p − d) − s²)/s³;
for misses, ½∂g²/∂R = R − q, ½∂∇g²/∂R = −V/q, ½∂²g²/∂R² = 1, 0, and p τ/q.

In interval arithmetic the branch of each point is decided over the whole
box: q_i² < R² everywhere (hit) or q_i² ≥ R² everywhere (miss).  Where the
enclosure of q_i² straddles R², the coefficients are the hull of both
branches, the hit branch evaluated with s_i² ∩ [0, ∞); its 1/s_i is then
unbounded, so the enclosure of the Hessian is too and Krawczyk's test fails
rather than certify across the kink.

References
----------
seed 000 (Witzgall & Franaszek), §3.1 eq. (3.1.1)–(3.1.5); §3.2 eq.
(3.2.1)–(3.2.11); Appendix A.2, A.3.  The extension to rays that miss is
Franaszek et al. (seed 000, ref. [21]).
"""
from __future__ import annotations

import numpy as np
from mpmath import iv

from ..arith import F64, iv_hi, iv_lo
from .sphere_range import Coefficients, RangeSphere

__all__ = ["SphereDirectional", "FEATURE", "FEATURE_POLAR"]


def _hit(p, Q, d, R, B, order, s2=None):
    s = B.sqrt(R**2 - Q if s2 is None else s2)
    f = p - s - d
    c = Coefficients(e2=f**2)
    if order == 0:
        return c
    fs = f / s
    c.gV, c.gA, c.gR = fs, f, -fs * R
    if order == 1:
        return c
    s3 = s**3
    pd = p - d
    c.hI, c.hAA, c.hAV, c.hVV = fs, 1 - fs, 1 / s, pd / s3
    c.hRV, c.hRA, c.hRR = -R * pd / s3, -R / s, R**2 / s**2 + f * Q / s3
    if order >= 3:
        k = (p * pd - s**2) / s3
        c.mV, c.mA, c.mR = -1 / s, B.zeros(len(p)) - 1, R / s
        c.nV, c.nA, c.nt, c.nR = -k, -(2 * (p - s) - d) / s, -fs * (p - s), R * k
    return c


def _miss(p, Q, d, R, B, order):
    qq = B.sqrt(Q)
    pd = p - d
    c = Coefficients(e2=pd**2 + (qq - R) ** 2)
    if order == 0:
        return c
    k = 1 - R / qq
    c.gV, c.gA, c.gR = k, pd, R - qq
    if order == 1:
        return c
    n = len(p)
    Rq = R / qq
    c.hI, c.hAA, c.hAV, c.hVV = k, Rq, B.zeros(n), Rq / Q
    c.hRV, c.hRA, c.hRR = -1 / qq, B.zeros(n), B.zeros(n) + 1
    if order >= 3:
        c.mV, c.mA, c.mR = B.zeros(n), B.zeros(n) - 1, B.zeros(n)
        c.nV, c.nA, c.nt, c.nR = -Rq * p / Q, Rq, Rq * p - d, p / qq
    return c


def _hull(a, b):
    """Elementwise interval hull of two coefficient sets."""
    out = {}
    for name, x in a.__dict__.items():
        y = getattr(b, name)
        if x is None or y is None:
            out[name] = None
            continue
        out[name] = np.array(
            [iv.mpf([min(iv_lo(u), iv_lo(v)), max(iv_hi(u), iv_hi(v))]) for u, v in zip(x, y)], dtype=object
        )
    return Coefficients(**out)


class SphereDirectional(RangeSphere):
    """Sphere fitted by directional errors along the scan rays (seed 000, §3)."""

    criteria = ("directional",)
    # the branch of each point is decided on mpmath intervals (see the module text)
    fast_intervals = False

    def branches(self, Q, R, B):
        """Boolean (hit, miss) masks; in IV, points that are neither straddle the boundary."""
        if B.name == "iv":
            R2 = R**2
            r_lo, r_hi = iv_lo(R2), iv_hi(R2)
            hit = np.array([iv_hi(x) < r_lo for x in Q], dtype=bool)
            miss = np.array([iv_lo(x) >= r_hi for x in Q], dtype=bool)
            return hit, miss
        hit = np.array([x < R**2 for x in Q], dtype=bool)
        return hit, ~hit

    def coefficients(self, p, Q, d, R, B, order):
        hit, miss = self.branches(Q, R, B)
        parts = []
        for mask, branch in ((hit, _hit), (miss, _miss)):
            idx = np.nonzero(mask)[0]
            if idx.size:
                parts.append((idx, branch(p[idx], Q[idx], d[idx], R, B, order)))
        idx = np.nonzero(~(hit | miss))[0]
        if idx.size:
            s2 = R**2 - Q[idx]
            s2 = np.array([iv.mpf([0, iv_hi(x)]) for x in s2], dtype=object)
            a = _hit(p[idx], Q[idx], d[idx], R, B, order, s2=s2)
            b = _miss(p[idx], Q[idx], d[idx], R, B, order)
            parts.append((idx, _hull(a, b)))
        return Coefficients.scatter(len(p), B, parts)

    def explain_failure(self, q, chart, X):
        """Name the scan ray that touches the sphere, where E is not differentiable.

        A ray whose point lies beyond the mid-chord (d_i > p_i) has an error with
        a cusp at tangency: f_i² falls with infinite slope as the ray nears the
        limb from inside, g_i² rises from it outside.  The sum E can then take its
        minimum exactly at tangency, which is no stationary point of a smooth
        function, and Newton's method and Krawczyk's test cannot certify it.
        """
        X = np.asarray(X, dtype=float)
        d, A, U, p, V, Q, R = self._geometry(np.asarray(q, float), X, F64)
        gap = np.abs(np.sqrt(Q) - R)
        i = int(np.argmin(gap))
        if gap[i] <= 1e-6 * abs(R):
            return (
                f"the scan ray of point {i + 1} touches the fitted sphere, where the directional error "
                "is not differentiable, so the minimum is not a stationary point"
            )
        return None

    def point_residuals(self, p, Q, d, R, B):
        """f_i for hits (positive when the point is in front of the surface), g_i ≥ 0 for misses."""
        hit, miss = self.branches(Q, R, B)
        e = B.zeros(len(p))
        h, m = np.nonzero(hit)[0], np.nonzero(~hit)[0]
        e[h] = p[h] - B.sqrt(R**2 - Q[h]) - d[h]
        e[m] = B.sqrt((p[m] - d[m]) ** 2 + (B.sqrt(Q[m]) - R) ** 2)
        for i in np.nonzero(~(hit | miss))[0]:
            f = p[i] - iv.sqrt(iv.mpf([0, iv_hi(R**2 - Q[i])])) - d[i]
            e[i] = iv.mpf([min(iv_lo(f), iv_lo(e[i])), max(iv_hi(f), iv_hi(e[i]))])
        return e

    def residual_derivatives(self, p, V, Q, d, A, R):
        n = len(p)
        gU = np.empty((n, 3))
        gR = np.empty(n)
        De = np.empty(n)
        hit = Q < R**2
        s = np.sqrt(np.where(hit, R**2 - Q, 1.0))
        gU[hit] = A[hit] + V[hit] / s[hit, None]
        gR[hit] = -R / s[hit]
        De[hit] = -1.0
        m = ~hit
        qq = np.sqrt(Q[m])
        pd = p[m] - d[m]
        g = np.sqrt(pd**2 + (qq - R) ** 2)
        g = np.where(g > 0, g, 1.0)
        gU[m] = ((1 - R / qq)[:, None] * V[m] + pd[:, None] * A[m]) / g[:, None]
        gR[m] = (R - qq) / g
        De[m] = -pd / g
        return gU, gR, De


FEATURE = SphereDirectional(polar=False)
FEATURE_POLAR = SphereDirectional(polar=True)
