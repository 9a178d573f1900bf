"""Spheres scanned from the origin: range data, and the orthogonal criterion on it.

A 3D imaging system at the origin records each point as a range d_i along a
scan ray of azimuth φ_i and elevation θ_i (θ measured from the x-y plane):

.. math::
   x_i = d_i A_i, \\qquad
   A_i = (\\cos φ_i \\cos θ_i,\\; \\sin φ_i \\cos θ_i,\\; \\sin θ_i).

With the sphere's centre U = (X, Y, Z) in the scanner's frame, every error
below is written through three per-point quantities,

.. math::
   p_i = U \\cdot A_i, \\qquad V_i = U - p_i A_i, \\qquad q_i^2 = \\lVert V_i \\rVert^2,

the distance from the scanner to the foot P'_i of the perpendicular from the
centre onto the ray, that perpendicular, and its squared length (seed 000,
eq. 3.1.2).  The seed writes its gradients and Hessians in the vectors U and
A_i; substituting U = V_i + p_i A_i gives the same closed forms in V_i and A_i,
which avoids the cancellation of two long vectors when the sphere is far away
(a 0.1 m target at 50 m) and keeps interval enclosures tight.

Each criterion supplies, per point, the coefficients of

.. math::
   \\tfrac12 \\nabla_U e_i^2 = g_V V_i + g_A A_i, \\qquad
   \\tfrac12 \\nabla^2_U e_i^2 = h_I I + h_{AA} A_iA_i^T
        + h_{AV}(A_iV_i^T + V_iA_i^T) + h_{VV} V_iV_i^T,

their derivatives in a free radius R, and the mixed derivatives that the
sensitivities need (seed 000, §2.2, eq. 2.2.7): in the range,
``½ ∂∇e²/∂d_i = m_V V_i + m_A A_i``, and along a tangent t of the unit sphere of
ray directions (t = ∂A_i/∂φ_i or ∂A_i/∂θ_i, eq. 3.2.6, so A_i·t = 0),
``½ D_t ∇e² = (V_i·t)(n_V V_i + n_A A_i) + n_t t``.  :class:`RangeSphere`
assembles E, ∇E, ∇²E and ∂∇E/∂(d_i, φ_i, θ_i) from them once for all criteria.

The data are range triples ``d φ θ`` (radians) or Cartesian points in the
scanner's frame, which are read as d_i = ‖x_i‖, A_i = x_i/d_i.  Either way the
sensitivities are with respect to (d_i, φ_i, θ_i), and the stated noise is
range noise (seed 000, §2.3): bearings are control variables.  The fit is made
in the scanner's frame, never shifted to the centroid, because the scan rays
start at the origin.

References
----------
seed 000 (Witzgall & Franaszek), §2.2–2.3 (sensitivities, noise propagation),
§3.1 eq. (3.1.1)–(3.1.2) (polar data, p_i, q_i), §4 eq. (4.1.1)–(4.2.6) and
Appendix A.4–A.5 (orthogonal fitting of polar data).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from decimal import Decimal

import numpy as np
from mpmath import mp

from ..numerics.arith import F64, to_mp
from ..errors import InputError
from ..numerics.numbers import to_decimal
from .base import Chart, Feature
from .common import algebraic_sphere, check_rank

__all__ = ["Coefficients", "RangeSphere", "RangeSphereOrthogonal"]


@dataclass
class Coefficients:
    """Per-point coefficients of one criterion (arrays of length n; see the module text).

    ``e2`` is e_i²; ``gV, gA`` the gradient; ``hI, hAA, hAV, hVV`` the Hessian;
    ``gR`` = ½∂e²/∂R, ``hRV, hRA`` its gradient in U, ``hRR`` = ½∂²e²/∂R²;
    ``mV, mA, mR`` the range derivatives of (½∇_U e², ½∂e²/∂R); ``nV, nA, nt, nR``
    their derivatives along a bearing tangent t (the R part is (V·t) nR).
    """

    e2: object
    gV: object = None
    gA: object = None
    hI: object = None
    hAA: object = None
    hAV: object = None
    hVV: object = None
    gR: object = None
    hRV: object = None
    hRA: object = None
    hRR: object = None
    mV: object = None
    mA: object = None
    mR: object = None
    nV: object = None
    nA: object = None
    nt: object = None
    nR: object = None

    @staticmethod
    def scatter(n, B, parts):
        """Full-length coefficients from (index array, Coefficients) pieces."""
        out = {}
        for f in fields(Coefficients):
            vals = [(idx, getattr(c, f.name)) for idx, c in parts]
            if any(v is None for _, v in vals):
                out[f.name] = None
                continue
            arr = B.zeros(n)
            for idx, v in vals:
                arr[idx] = v
            out[f.name] = arr
        return Coefficients(**out)


def _array(values, B):
    return np.array(values, dtype=B.dtype)


class RangeSphere(Feature):
    """Machinery shared by the sphere criteria on range data (scanner at the origin).

    Parameters
    ----------
    polar : bool
        Data rows are ``d φ θ`` (radians) when true, Cartesian ``x y z`` otherwise.
    radius : Decimal, optional
        A known radius, held fixed (the seed's case); the parameters are then
        the centre alone.
    """

    name = "sphere"
    dim = 3
    n_extras = 1
    canonical_shape = {"center": 3, "radius": 0}
    position_entries = ("center",)
    centred = False
    # the bearings' sines and cosines would be taken per point at 160 bits: slower than MPFR's covariance
    ball_covariance = False
    data_coordinates = ("d", "phi", "theta")
    noise_coordinates = (0,)

    def __init__(self, polar: bool, radius: Decimal | None = None):
        self.polar = bool(polar)
        self.known_radius = radius
        self.n_params = 4 if radius is None else 3
        self.min_points = 4 if radius is None else 3
        self.param_names = ("cx", "cy", "cz", "r")[: self.n_params]
        self.param_kinds = ("length",) * self.n_params

    def __repr__(self):
        return f"{type(self).__name__}(polar={self.polar}, radius={self.known_radius})"

    # -- to be provided by each criterion --------------------------------------
    def coefficients(self, p, Q, d, R, B, order: int) -> Coefficients:
        """Per-point coefficients for the quantities p_i, q_i², d_i and radius R."""
        raise NotImplementedError

    def point_residuals(self, p, Q, d, R, B):
        """Signed errors e_i (positive outside the sphere)."""
        raise NotImplementedError

    def residual_derivatives(self, p, V, Q, d, A, R, B=F64):
        """(∇_U e_i (n×3), ∂e_i/∂R, ∂e_i/∂d_i) in backend ``B``, for the residual-based σ."""
        raise NotImplementedError

    # -- configuration ---------------------------------------------------------
    def with_known(self, **known):
        """The same criterion with the radius held at a known value."""
        extra = sorted(set(known) - {"radius"})
        if extra:
            raise InputError(f"a known {extra[0]} is not supported for a sphere; only the radius can be held fixed")
        R = to_decimal(known["radius"], "the known radius")
        if not R > 0:
            raise InputError(f"the known radius must be positive, got {known['radius']!r}")
        return type(self)(self.polar, R)

    def known_parameters(self):
        return {} if self.known_radius is None else {"radius": str(self.known_radius)}

    # -- data --------------------------------------------------------------------
    def rays(self, X, B, tangents: bool = False):
        """Ranges d_i, unit ray directions A_i and (optionally) ∂A_i/∂φ_i, ∂A_i/∂θ_i.

        For Cartesian rows the bearings are φ = atan2(y, x), θ = atan2(z, ρ) with
        ρ = √(x² + y²), and φ = 0 on the z axis; the tangents then follow from
        A_i alone, without inverse trigonometry: ∂A/∂φ = (−A_y, A_x, 0),
        ∂A/∂θ = (−A_x A_z/ρ̂, −A_y A_z/ρ̂, ρ̂), ρ̂ = √(A_x² + A_y²) (seed 000, eq. 3.2.6).
        """
        n = X.shape[0]
        if self.polar:
            d = X[:, 0]
            cp, sp = B.cos(X[:, 1]), B.sin(X[:, 1])
            ct, st = B.cos(X[:, 2]), B.sin(X[:, 2])
            A = np.stack([cp * ct, sp * ct, st], axis=1)
            if not tangents:
                return d, A
            t_phi = np.stack([-(sp * ct), cp * ct, B.zeros(n)], axis=1)
            t_theta = np.stack([-(cp * st), -(sp * st), ct], axis=1)
            return d, A, t_phi, t_theta
        d = B.sqrt((X**2).sum(axis=1))
        A = X / d[:, None]
        if not tangents:
            return d, A
        rho = B.sqrt(A[:, 0] ** 2 + A[:, 1] ** 2)
        cp = B.zeros(n)
        sp = B.zeros(n)
        for i in range(n):
            if rho[i] == 0:
                cp[i] = B.number(1)
            else:
                cp[i] = A[i, 0] / rho[i]
                sp[i] = A[i, 1] / rho[i]
        t_phi = np.stack([-(sp * rho), cp * rho, B.zeros(n)], axis=1)
        t_theta = np.stack([-(cp * A[:, 2]), -(sp * A[:, 2]), rho], axis=1)
        return d, A, t_phi, t_theta

    def cartesian(self, X: np.ndarray) -> np.ndarray:
        """Float64 Cartesian points in the scanner's frame."""
        if not self.polar:
            return np.asarray(X, dtype=float)
        d, A = self.rays(np.asarray(X, dtype=float), F64)
        return d[:, None] * A

    def _radius(self, q, B):
        return q[3] if self.known_radius is None else B.number(self.known_radius)

    def _geometry(self, q, X, B, tangents=False):
        r = self.rays(X, B, tangents)
        d, A = r[0], r[1]
        U = _array(list(q[:3]), B)
        p = A @ U
        V = U[None, :] - p[:, None] * A
        Q = (V**2).sum(axis=1)
        return (d, A, U, p, V, Q, self._radius(q, B)) + tuple(r[2:])

    # -- the objective and its derivatives ---------------------------------------
    def objective(self, q, chart: Chart, X, B, order: int = 2):
        """E = Σ e_i², ∇E and ∇²E in (X, Y, Z[, R]) (None below ``order``)."""
        d, A, U, p, V, Q, R = self._geometry(q, X, B)
        c = self.coefficients(p, Q, d, R, B, order)
        E = c.e2.sum()
        if order == 0:
            return E, None, None
        free = self.known_radius is None
        gU = (c.gV[:, None] * V + c.gA[:, None] * A).sum(axis=0)
        grad = list(2 * gU)
        if free:
            grad.append(2 * c.gR.sum())
        grad = _array(grad, B)
        if order == 1:
            return E, grad, None
        AV = (c.hAV[:, None] * A).T @ V
        HUU = (c.hAA[:, None] * A).T @ A + AV + AV.T + (c.hVV[:, None] * V).T @ V
        hI = c.hI.sum()
        for i in range(3):
            HUU[i, i] = HUU[i, i] + hI
        m = self.n_params
        H = B.zeros((m, m))
        H[:3, :3] = 2 * HUU
        if free:
            col = 2 * (c.hRV[:, None] * V + c.hRA[:, None] * A).sum(axis=0)
            H[:3, 3] = col
            H[3, :3] = col
            H[3, 3] = 2 * c.hRR.sum()
        return E, grad, H

    def mixed(self, q, chart: Chart, X, B=F64) -> np.ndarray:
        """∂(∇E)/∂(d_i, φ_i, θ_i) for every point: an (n, p, 3) array (seed 000, eq. 2.2.7).

        .. math::
           \\tfrac12 \\frac{\\partial \\nabla_U e_i^2}{\\partial d_i} = m_V V_i + m_A A_i,
           \\qquad
           \\tfrac12 \\frac{\\partial \\nabla_U e_i^2}{\\partial φ_i}
             = (V_i\\cdot t)(n_V V_i + n_A A_i) + n_t\\, t, \\quad t = \\partial A_i/\\partial φ_i,

        and likewise for θ_i; the radius rows are m_R and (V_i·t) n_R.
        """
        d, A, U, p, V, Q, R, t_phi, t_theta = self._geometry(q, X, B, tangents=True)
        c = self.coefficients(p, Q, d, R, B, 3)
        n, m = X.shape[0], self.n_params
        out = B.zeros((n, m, 3))
        out[:, :3, 0] = 2 * (c.mV[:, None] * V + c.mA[:, None] * A)
        if m == 4:
            out[:, 3, 0] = 2 * c.mR
        for k, t in ((1, t_phi), (2, t_theta)):
            tau = (V * t).sum(axis=1)
            out[:, :3, k] = 2 * (tau[:, None] * (c.nV[:, None] * V + c.nA[:, None] * A) + c.nt[:, None] * t)
            if m == 4:
                out[:, 3, k] = 2 * tau * c.nR
        return out

    def residuals(self, q, chart: Chart, X, B):
        d, A, U, p, V, Q, R = self._geometry(q, X, B)
        return self.point_residuals(p, Q, d, R, B)

    def residual_sigma(self, q, chart: Chart, X, B=F64, E=None) -> float:
        """σ_d estimated from the residuals: σ̂² = E / Σ_i D_i² (1 − λ_i).

        To first order the residuals are r = (I − J(JᵀJ)⁻¹Jᵀ) D δ for range errors
        δ, with J_i = ∂e_i/∂(X, Y, Z[, R]), D = diag(∂e_i/∂d_i) and leverages λ_i
        of J, so E[Σ r_i²] = σ_d² Σ_i D_i²(1 − λ_i).  For directional hits D_i = −1
        and this is E/(n − p); orthogonal residuals are range errors shortened by
        the cosine of the angle of incidence, which the weights D_i² restore.
        The leverages are λ_i = J_i (JᵀJ)⁻¹ J_iᵀ, with the small inverse taken in
        mpmath when ``B`` is an extended backend; ``E``, when given, is Σ e_i²
        already evaluated (the fit's objective).
        """
        if B is F64:
            q = np.asarray(q, float)
            X = np.asarray(X, dtype=float)
        d, A, U, p, V, Q, R = self._geometry(q, X, B)
        e = self.point_residuals(p, Q, d, R, B)
        gU, gR, De = self.residual_derivatives(p, V, Q, d, A, R, B)
        J = gU if self.known_radius is not None else np.hstack([gU, gR[:, None]])
        n, m = J.shape
        if n <= m:
            return math.nan
        if B is F64:
            Qj, _ = np.linalg.qr(J)
            lev = (Qj**2).sum(axis=1)
        else:
            N = mp.matrix([[to_mp(x) for x in row] for row in J.T @ J])
            Ninv = np.array([[B.number(N_inv_ij) for N_inv_ij in row] for row in mp.inverse(N).tolist()], dtype=object)
            lev = np.einsum("ni,ij,nj->n", J, Ninv, J)
        dof = float((De**2 * (1 - lev)).sum())
        if not dof > 0:
            return math.nan
        return math.sqrt(float((e**2).sum() if E is None else E) / dof)

    # -- parameters ----------------------------------------------------------------
    def naive(self, q, chart, B, order):
        raise NotImplementedError("range-data spheres assemble their derivatives directly")

    def canonical(self, q, chart, B):
        return {"center": list(q[:3]), "radius": self._radius(q, B)}

    def from_canonical(self, params, chart):
        c = [float(x) for x in np.asarray(params["center"], float)]
        if self.known_radius is None:
            c.append(float(params["radius"]))
        return np.array(c)

    def _scale(self, q) -> float:
        R = float(self.known_radius) if self.known_radius is not None else abs(float(q[3]))
        return R if R > 0 else 1.0

    def scales(self, q, size):
        return [self._scale(q)] * self.n_params


    def perturb(self, params, rng, size):
        R = abs(float(params["radius"]))
        out = {"center": np.asarray(params["center"], float) + 0.05 * R * rng.standard_normal(3)}
        out["radius"] = R if self.known_radius is not None else R * abs(1 + 0.1 * rng.standard_normal())
        return out

    # -- data checks and starting values -----------------------------------------
    def check_points(self, X):
        n = X.shape[0]
        if self.known_radius is None and n < 4:
            raise InputError(f"a sphere needs at least 4 points, got {n}")
        if self.known_radius is not None and n < 3:
            raise InputError(f"a sphere of known radius needs at least 3 points, got {n}")
        if self.polar:
            bad = np.nonzero(~(X[:, 0] > 0))[0]
            if bad.size:
                i = int(bad[0])
                raise InputError(f"the range of point {i + 1} must be positive, got {float(X[i, 0]):g}")
        else:
            bad = np.nonzero(~(np.abs(X).max(axis=1) > 0))[0]
            if bad.size:
                raise InputError(f"point {int(bad[0]) + 1} is at the scanner's position, the origin")
        P = self.cartesian(X)
        if self.known_radius is None:
            check_rank(P, 3, "the points are coplanar, so no sphere is defined")
        else:
            check_rank(P, 2, "the points are collinear, so no sphere of the given radius is defined")

    def initial_estimates(self, X):
        """Float64 starts: the algebraic sphere (seed 002 §5.2), moved to the known radius.

        A scanner sees the cap that faces it, so a sphere of a different radius
        through the same cap has its centre further along the line of sight:
        the known-radius start moves the algebraic centre by (R − R_alg) along
        the ray through it.  A second start puts the centre one radius behind
        the points' centroid, as seen from the scanner.
        """
        P = self.cartesian(X)
        out = []
        c = P.mean(axis=0)
        spread = float(np.mean(np.linalg.norm(P - c, axis=1)))
        R_known = float(self.known_radius) if self.known_radius is not None else None
        alg = algebraic_sphere(P)
        if alg is not None:
            centre, R_alg = alg
            if R_known is not None:
                centre = centre + (R_known - R_alg) * centre / np.linalg.norm(centre)
            out.append({"center": centre, "radius": R_known or R_alg})
        R0 = R_known or spread
        out.append({"center": c + R0 * c / np.linalg.norm(c), "radius": R0})
        return out


class RangeSphereOrthogonal(RangeSphere):
    """Orthogonal (geometric) fit of a sphere to range data (seed 000, §4).

    With W_i = U − d_i A_i = V_i + (p_i − d_i) A_i and w_i = ‖W_i‖ =
    √(q_i² + (p_i − d_i)²), the error is h_i = w_i − R and

    .. math::
       \\tfrac12\\nabla h_i^2 = (1 - R/w_i) W_i, \\qquad
       \\tfrac12\\nabla^2 h_i^2 = (1 - R/w_i) I + \\frac{R}{w_i^3} W_iW_i^T,

    .. math::
       \\tfrac12 \\frac{\\partial \\nabla h_i^2}{\\partial d_i}
         = -\\frac{R (p_i - d_i)}{w_i^3} W_i - (1 - R/w_i) A_i, \\qquad
       \\tfrac12 D_t \\nabla h_i^2 = -\\frac{R d_i (W_i\\cdot t)}{w_i^3} W_i - d_i (1 - R/w_i)\\, t .

    The last line corrects the sign of the W_iU^T term in the seed's (4.1.7),
    (4.1.8) and (A.5): there ∇_{ξηζ}(1 − R/w_i) = −R d_i U^T/w_i³; the forms here
    are checked against numerical differentiation in the tests.  In a free
    radius: ½∂h²/∂R = R − w_i, ½∂∇h²/∂R = −W_i/w_i, ½∂²h²/∂R² = 1,
    ½∂²h²/∂R∂d_i = (p_i − d_i)/w_i, ½D_t ∂h²/∂R = d_i (W_i·t)/w_i.

    References
    ----------
    seed 000, §4 eq. (4.1.1)–(4.2.6); Appendix A.4 (A.4.3), (A.4.5); A.5 (A.5.2).
    """

    criteria = ("orthogonal",)

    def coefficients(self, p, Q, d, R, B, order):
        delta = p - d
        w = B.sqrt(Q + delta**2)
        h = w - R
        c = Coefficients(e2=h**2)
        if order == 0:
            return c
        k = 1 - R / w
        c.gV, c.gA, c.gR = k, k * delta, R - w
        if order == 1:
            return c
        r3 = R / w**3
        c.hI, c.hVV, c.hAV, c.hAA = k, r3, r3 * delta, r3 * delta**2
        c.hRV, c.hRA, c.hRR = -1 / w, -delta / w, B.zeros(len(Q)) + 1
        if order >= 3:
            c.mV = -r3 * delta
            c.mA = -r3 * delta**2 - k
            c.mR = delta / w
            c.nV = -r3 * d
            c.nA = -r3 * d * delta
            c.nt = -d * k
            c.nR = d / w
        return c

    def point_residuals(self, p, Q, d, R, B):
        return B.sqrt(Q + (p - d) ** 2) - R

    def residual_derivatives(self, p, V, Q, d, A, R, B=F64):
        delta = p - d
        w = B.sqrt(Q + delta**2)
        W = V + delta[:, None] * A
        return W / w[:, None], 0 * w - 1, -delta / w


FEATURE_POLAR = RangeSphereOrthogonal(polar=True)
