"""Directional fitting of a sphere to range data from a scanner at the origin.

The error of a point is measured along its own scan ray (seed 000, §3.1).  With
p_i = U·A_i, V_i = U − p_i A_i and q_i = ‖V_i‖ (see :mod:`.sphere_range`):

* **hit** (q_i < R): the ray enters the sphere at range p_i − s_i,
  s_i = √(R² − q_i²), and the interior error is f_i = p_i − s_i − d_i (eq. 3.1.3);
* **miss** (q_i ≥ R, tangency included): the model point is the point of the
  sphere nearest the ray, and the exterior error is
  g_i = √((p_i − d_i)² + (q_i − R)²) (eq. 3.1.4).

E = Σ_hit f_i² + Σ_miss g_i² (eq. 3.1.5) is continuous; its gradient is
infinite where a ray touches the sphere (s_i → 0 on the hit side).  For a
ray whose point lies in front of the mid-chord that slope points away from the
limb and no minimiser lies there; for one beyond it (d_i > p_i), e_i² has a
cusp at tangency, and E can take its minimum exactly there, with positive
probability (against the seed's "probability zero").  Smooth minima are
certified as zeros of ∇E, with the branch of every point fixed over the box;
cusp minima as zeros of the Lagrange conditions on the limb
(:class:`SphereDirectionalCusp`).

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

The fast backends decide the branch the same way, on their own enclosures:
Arb balls by Arb's comparisons (true only when they hold for every point of
both balls) and float64 interval arrays by their bounds.  They form no hull:
a ray they cannot decide raises :class:`UndecidedBranch`, an ArithmeticError,
by which the fast route of the certificate says it cannot decide, and the
test is run in ``mpmath.iv`` (:func:`reference.fitting.certify.krawczyk`).  In the
point arithmetics (float64, mpmath, MPFR) the branch is the rounded
comparison q_i² < R².

References
----------
seed 000 (Witzgall & Franaszek), §3.1 eq. (3.1.1)–(3.1.5); §3.2 eq.
(3.2.1)–(3.2.11); Appendix A.2, A.3.  The extension to rays that miss is
Franaszek et al. (seed 000, ref. [21]).
"""
from __future__ import annotations

import numpy as np
from mpmath import iv, mp

from ..numerics.arith import F64, IV, iv_hi, iv_lo, to_mp
from .sphere_range import Coefficients, RangeSphere

__all__ = ["SphereDirectional", "SphereDirectionalCusp", "UndecidedBranch", "FEATURE", "FEATURE_POLAR"]


class UndecidedBranch(ArithmeticError):
    """A scan ray whose enclosure of q_i² meets R², in a backend that cannot hull the two branches.

    Arb and the float64 interval arrays raise it; being an ArithmeticError, it
    makes the certificate's fast route give way to ``mpmath.iv``
    (:func:`reference.fitting.certify.krawczyk`), where such a ray gets the hull of
    both branches.
    """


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


def _tangent(p, Q, d, R, B, order):
    """The error of a ray held on the sphere's limb (q_i = R): f_i = g_i = p_i − d_i there, so e_i² = (p_i − d_i)².

    ½∇(p − d)² = (p − d) A, ½∇²(p − d)² = AAᵀ, nothing in R; ½∂∇/∂d = −A and
    ½D_t∇ = τA + (p − d) t (τ = V·t).  The limb itself is the constraint of
    :class:`SphereDirectionalCusp`.
    """
    n = len(p)
    pd = p - d
    c = Coefficients(e2=pd**2)
    if order == 0:
        return c
    c.gV, c.gA, c.gR = B.zeros(n), pd, B.zeros(n)
    if order == 1:
        return c
    c.hI, c.hAA, c.hAV, c.hVV = B.zeros(n), B.zeros(n) + 1, B.zeros(n), B.zeros(n)
    c.hRV, c.hRA, c.hRR = B.zeros(n), B.zeros(n), B.zeros(n)
    if order >= 3:
        c.mV, c.mA, c.mR = B.zeros(n), B.zeros(n) - 1, B.zeros(n)
        c.nV, c.nA, c.nt, c.nR = B.zeros(n), B.zeros(n) + 1, pd, B.zeros(n)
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

    def branches(self, Q, R, B):
        """Boolean (hit, miss) masks of the rays whose branch the backend decides.

        In the enclosing backends (IV, Arb, float64 intervals) a ray is a hit
        when q_i² < R² over the whole enclosure, a miss when q_i² ≥ R² over it,
        and neither when the enclosures meet; in the point backends (F64, MP,
        GM) every ray is one or the other by the rounded comparison.
        """
        R2 = R**2
        if B.name == "iv":
            r_lo, r_hi = iv_lo(R2), iv_hi(R2)
            hit = np.array([iv_hi(x) < r_lo for x in Q], dtype=bool)
            miss = np.array([iv_lo(x) >= r_hi for x in Q], dtype=bool)
            return hit, miss
        if B.name == "fiv":
            return np.asarray(Q.hi < R2.lo, dtype=bool), np.asarray(Q.lo >= R2.hi, dtype=bool)
        if B.name == "arb":
            # Arb's comparisons are true only when they hold for every point of both balls
            hit = np.array([x < R2 for x in Q], dtype=bool)
            miss = np.array([x >= R2 for x in Q], dtype=bool)
            return hit, miss
        hit = np.array([x < R2 for x in Q], dtype=bool)
        return hit, ~hit

    def _decided(self, Q, R, B):
        """(hit, miss) from :meth:`branches`; outside IV, an undecided ray raises :class:`UndecidedBranch`."""
        hit, miss = self.branches(Q, R, B)
        if B.name != "iv":
            undecided = np.nonzero(~(hit | miss))[0]
            if undecided.size:
                raise UndecidedBranch(f"the {B.name} enclosure of the scan ray of point {int(undecided[0]) + 1} "
                                      "meets the sphere's limb, so its branch is not decided")
        return hit, miss

    def coefficients(self, p, Q, d, R, B, order):
        hit, miss = self._decided(Q, R, B)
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

    def cusp_variant(self, q, chart, X):
        """The Lagrange system of a minimum at tangency, and its float64 start, if the float64 fit points to one.

        The rays whose q_i is within 10⁻⁶ R of R and whose points lie beyond
        the mid-chord form the limb set; μ starts from the least-squares
        solution of ∇E_M = −Σ μ_k ∇c_k, and a few float64 Newton steps on the
        Lagrange conditions follow.  None when no ray qualifies or Newton
        does not settle.
        """
        X = np.asarray(X, dtype=float)
        q = np.asarray(q, dtype=float)
        d, A, U, p, V, Q, R = self._geometry(q, X, F64)
        limb = [int(i) for i in np.nonzero((np.abs(np.sqrt(Q) - R) <= 1e-6 * abs(R)) & (d > p))[0]]
        if not limb or len(limb) >= self.n_params:
            return None
        cusp = SphereDirectionalCusp(self, limb)
        nb = cusp.n_base
        _, g, _ = cusp.on.objective(list(q), chart, X, F64, 1)
        _, grads, _ = cusp._constraints(list(q), X, F64)
        Gc = np.array(grads, dtype=float).T
        mu = np.linalg.lstsq(Gc, -np.asarray(g, float), rcond=None)[0]
        qa = np.concatenate([q, mu])
        for _ in range(20):
            _, F, J = cusp.system(list(qa), chart, X, F64, 2)
            F, J = np.asarray(F, float), np.asarray(J, float)
            try:
                step = np.linalg.solve(J, -F)
            except np.linalg.LinAlgError:
                return None
            qa = qa + step
            if np.max(np.abs(step[:nb]) / (np.abs(qa[:nb]) + abs(R))) < 1e-14:
                break
        if not np.all(np.isfinite(qa)):
            return None
        return cusp, qa

    def point_residuals(self, p, Q, d, R, B):
        """f_i for hits (positive when the point is in front of the surface), g_i ≥ 0 for misses."""
        hit, miss = self._decided(Q, R, B)
        e = B.zeros(len(p))
        h, m = np.nonzero(hit)[0], np.nonzero(~hit)[0]
        e[h] = p[h] - B.sqrt(R**2 - Q[h]) - d[h]
        e[m] = B.sqrt((p[m] - d[m]) ** 2 + (B.sqrt(Q[m]) - R) ** 2)
        for i in np.nonzero(~(hit | miss))[0]:
            f = p[i] - iv.sqrt(iv.mpf([0, iv_hi(R**2 - Q[i])])) - d[i]
            e[i] = iv.mpf([min(iv_lo(f), iv_lo(e[i])), max(iv_hi(f), iv_hi(e[i]))])
        return e

    def residual_derivatives(self, p, V, Q, d, A, R, B=F64):
        n = len(p)
        gU = B.zeros((n, 3))
        gR = B.zeros(n)
        De = B.zeros(n)
        one = B.number(1)
        hit = np.asarray(Q < R**2, dtype=bool)
        if hit.any():
            s = B.sqrt(R**2 - Q[hit])
            gU[hit] = A[hit] + V[hit] / s[:, None]
            gR[hit] = -R / s
            De[hit] = -one
        m = ~hit
        if m.any():
            qq = B.sqrt(Q[m])
            pd = p[m] - d[m]
            g = B.sqrt(pd**2 + (qq - R) ** 2)
            g = np.where(np.asarray(g > 0, dtype=bool), g, one)
            gU[m] = ((1 - R / qq)[:, None] * V[m] + pd[:, None] * A[m]) / g[:, None]
            gR[m] = (R - qq) / g
            De[m] = -pd / g
        return gU, gR, De


class _OnLimb(SphereDirectional):
    """E_M: the directional objective with the rays of ``limb`` held on the sphere's limb (their errors p_k − d_k)."""

    def __init__(self, polar, radius, limb):
        super().__init__(polar, radius)
        self.limb = np.array(sorted(limb), dtype=int)

    def coefficients(self, p, Q, d, R, B, order):
        n = len(p)
        on = np.zeros(n, dtype=bool)
        on[self.limb] = True
        rest = np.nonzero(~on)[0]
        parts = [(self.limb, _tangent(p[self.limb], Q[self.limb], d[self.limb], R, B, order))]
        if rest.size:
            parts.append((rest, SphereDirectional.coefficients(self, p[rest], Q[rest], d[rest], R, B, order)))
        return Coefficients.scatter(n, B, parts)


class SphereDirectionalCusp(SphereDirectional):
    r"""A directional fit whose minimum lies where scan rays touch the sphere: a cusp of E.

    For a ray k beyond its mid-chord (d_k > p_k), e_k² has a cusp at tangency
    (see :meth:`SphereDirectional.explain_failure`), and E can take its minimum
    there.  With c_k = q_k² − R² the hit side is c_k < 0 and, writing
    h_k = (p_k − d_k)² and s_k = √(−c_k),

    .. math::
       f_k^2 = h_k + 2(d_k - p_k)\,s_k + s_k^2, \qquad g_k^2 = h_k + (q_k - R)^2,

    so both branches lie above h_k, and touch it on the limb c_k = 0.  Let E_M
    be E with e_k² replaced by h_k for the rays k of the limb set T (smooth
    there).  Unknowns are (X, Y, Z[, R]) and one multiplier μ_k per ray of T;
    the equations are the Lagrange conditions of E_M on the limb,

    .. math::
       \nabla E_M + \textstyle\sum_k μ_k \nabla c_k = 0, \qquad c_k = 0,

    with ∇_U c_k = 2V_k, ∂c_k/∂R = −2R, ∇²_U c_k = 2(I − A_kA_k^T),
    ∂²c_k/∂R² = −2.  Krawczyk's test encloses their unique zero; over the whole
    box :meth:`verify_minimum` then checks what makes it a strict local minimum
    of E: μ_k < 0 (E_M rises to first order into the miss side c_k > 0),
    d_k − p_k > 0 (E rises like √(−c_k) into the hit side), every other ray on
    one branch, and the Lagrangian's Hessian positive definite on the limb's
    tangent space (Finsler's lemma: ∇²L + ρ Σ ∇c_k∇c_k^T positive definite for
    one ρ suffices).  The sensitivities follow the zero of the same equations,
    so they hold while the active set T stays the same.
    """

    def __init__(self, base: SphereDirectional, limb):
        super().__init__(base.polar, base.known_radius)
        self.limb = tuple(sorted(int(k) for k in limb))
        self.on = _OnLimb(base.polar, base.known_radius, self.limb)
        self.n_base = self.n_params
        self.n_params = self.n_base + len(self.limb)
        self.param_names = self.param_names + tuple(f"mu{k + 1}" for k in self.limb)
        self.param_kinds = self.param_kinds + ("multiplier",) * len(self.limb)

    def __repr__(self):
        return f"{type(self).__name__}(polar={self.polar}, radius={self.known_radius}, limb={self.limb})"

    def describe_cusp(self) -> str:
        rays = ", ".join(str(k + 1) for k in self.limb)
        return (f"the minimum lies where the scan ray of point {rays} touches the sphere (a cusp of the directional "
                "error): certified as the zero of the Lagrange conditions on that limb, with the one-sided "
                "conditions checked")

    def accepts(self, E_new, E_old) -> bool:
        # Newton on the Lagrange conditions: E_M need not fall along the way
        return True

    def pd_blocks(self):
        return []          # the Lagrange system is indefinite; verify_minimum checks the reduced Hessian

    def _constraints(self, q, X, B):
        d, A, U, p, V, Q, R = self.on._geometry(q, X, B)
        free = self.known_radius is None
        cons, grads = [], []
        for k in self.limb:
            cons.append(Q[k] - R**2)
            grads.append([2 * V[k, 0], 2 * V[k, 1], 2 * V[k, 2]] + ([-2 * R] if free else []))
        return cons, grads, (d, A, p, R)

    def system(self, qa, chart, X, B, order: int = 2):
        nb, m = self.n_base, self.n_params
        q, mu = list(qa[:nb]), list(qa[nb:])
        E, g, H = self.on.objective(q, chart, X, B, order)
        if order == 0:
            return E, None, None
        cons, grads, (d, A, p, R) = self._constraints(q, X, B)
        F = list(g)
        for j, gc in enumerate(grads):
            for i in range(nb):
                F[i] = F[i] + mu[j] * gc[i]
        F = np.array(F + cons, dtype=B.dtype)
        if order == 1:
            return E, F, None
        J = B.zeros((m, m))
        J[:nb, :nb] = H
        for j, k in enumerate(self.limb):
            for a in range(3):
                for b in range(3):
                    J[a, b] = J[a, b] + mu[j] * (2 * ((1 if a == b else 0) - A[k, a] * A[k, b]))
            if nb == 4:
                J[3, 3] = J[3, 3] - 2 * mu[j]
            for i in range(nb):
                J[i, nb + j] = grads[j][i]
                J[nb + j, i] = grads[j][i]
        return E, F, J

    def objective(self, qa, chart, X, B, order: int = 2):
        return self.system(qa, chart, X, B, order)

    def mixed(self, qa, chart, X, B=F64) -> np.ndarray:
        """∂F/∂(d_i, φ_i, θ_i): E_M's rows from its coefficients, plus the limb's (c_k depends on the bearings only)."""
        nb, m = self.n_base, self.n_params
        q, mu = list(qa[:nb]), list(qa[nb:])
        base = self.on.mixed(q, chart, X, B)
        n = base.shape[0]
        out = B.zeros((n, m, 3))
        out[:, :nb, :] = base
        d, A, U, p, V, Q, R, t_phi, t_theta = self.on._geometry(q, X, B, tangents=True)
        for j, k in enumerate(self.limb):
            for col, t in ((1, t_phi[k]), (2, t_theta[k])):
                tau = (V[k] * t).sum()
                out[k, :3, col] = out[k, :3, col] - mu[j] * 2 * (tau * A[k] + p[k] * t)
                out[k, nb + j, col] = -2 * p[k] * tau
        return out

    def condition_matrix(self, qa, chart, X, B=F64, J=None):
        """The Lagrangian's Hessian on the limb's tangent space (the Lagrange system itself is indefinite).

        In an extended backend the tangent basis comes from mpmath's SVD and the
        result is an mpmath matrix as nested lists.
        """
        nb = self.n_base
        if J is None:
            J = self.system(list(qa), chart, X, B, 2)[2]
        if B is F64:
            J = np.asarray(J, dtype=float)
            G = J[nb:, :nb]
            _, sv, vt = np.linalg.svd(G)
            Z = vt[len(sv):].T            # a basis of the tangent space {v: ∇c_k·v = 0}
            return Z.T @ J[:nb, :nb] @ Z
        Jm = mp.matrix([[to_mp(x) for x in row] for row in J])
        G = Jm[nb:, :nb]
        _, sv, vt = mp.svd_r(G, full_matrices=True)
        Z = vt[G.rows:, :].T
        return (Z.T * Jm[:nb, :nb] * Z).tolist()

    def verify_minimum(self, box, chart, points_iv):
        nb = self.n_base
        q = list(box[:nb])
        mu = list(box[nb:])
        for j, k in enumerate(self.limb):
            if not iv_hi(mu[j]) < 0:
                return (f"the scan ray of point {k + 1} touches the sphere at a zero of the Lagrange conditions, but "
                        "E does not rise into the side where the ray misses (its multiplier is not negative)")
        X_iv = points_iv()
        d, A, U, p, V, Q, R = self.on._geometry(q, X_iv, IV)
        for k in self.limb:
            if not iv_lo(d[k] - p[k]) > 0:
                return (f"the scan ray of point {k + 1} touches the sphere, but its point is not beyond the mid-chord "
                        "(d ≤ p), so E falls into the side where the ray hits")
        rest = [i for i in range(len(p)) if i not in self.limb]
        hit, miss = SphereDirectional.branches(self, Q[rest], R, IV)
        if not np.all(hit | miss):
            i = rest[int(np.nonzero(~(hit | miss))[0][0])]
            return f"the scan ray of point {i + 1} is too near the limb to tell whether it hits the sphere"
        # Finsler: ∇²L + ρ Σ ∇c∇cᵀ positive definite (one ρ) ⇒ ∇²L positive definite on the limb's tangent space
        _, _, J = self.system(list(box), chart, X_iv, IV, 2)
        L = [[J[a, b] for b in range(nb)] for a in range(nb)]
        mid = np.array([[float((iv_lo(x) + iv_hi(x)) / 2) for x in row] for row in L])
        G = np.array([[float((iv_lo(J[a, nb + j]) + iv_hi(J[a, nb + j])) / 2) for a in range(nb)]
                      for j in range(len(self.limb))])
        rho = 10 * (np.abs(mid).max() + 1) / max(float(np.min(np.sum(G**2, axis=1))), 1e-300)
        M = [[L[a][b] + iv.mpf(rho) * sum((J[a, nb + j] * J[b, nb + j] for j in range(len(self.limb))), iv.mpf(0))
              for b in range(nb)] for a in range(nb)]
        from ..fitting.certify import interval_cholesky_pd

        if not interval_cholesky_pd(M):
            return "the Lagrangian's Hessian is not positive definite along the limb"
        return None


FEATURE = SphereDirectional(polar=False)
FEATURE_POLAR = SphereDirectional(polar=True)
