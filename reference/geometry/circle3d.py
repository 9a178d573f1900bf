"""Circle in space: centre, unit normal and radius, under two criteria.

A point x at height :math:`h = (x - c)\\cdot n` above the circle's plane and
at distance :math:`\\rho = \\sqrt{P}`, :math:`P = \\lVert x - c\\rVert^2 - h^2`,
from the line through the centre along the normal is at distance

.. math::
   d = \\sqrt{h^2 + (\\rho - R)^2}

from the circle.  Two fits are offered.

``orthogonal`` (default)
    minimises :math:`\\sum_i d_i^2` over q = (c_x, c_y, c_z, t_1, t_2, R),
    the normal in Hopp's angles (seed 001, eq. (6), (8)).
``projected`` (the NIST ATS convention)
    takes the least-squares plane of the points, then the least-squares
    circle of the points projected into that plane.  The projected point's
    distance to the circle is :math:`\\sqrt{P} - R` with P measured from the
    line through the centre along the plane normal, so the second stage is a
    cylinder fit whose direction is held at the plane normal.  Both stages are
    one square system in q = (t_1, t_2, δ, e, f, R) that shares the angles:
    the plane n·x = δ and the axis through e x' + f y' along n (seed 001,
    eq. (10)–(12)).  It is not a minimum of :math:`\\sum d_i^2` unless the
    points are coplanar.

References
----------
seed 001, "A Better Representation" eq. (6)–(17) (normal and axis point);
seed 002 §4.2 (least-squares plane by the smallest eigenvector, eq. (24)–(25)),
§5.2 (algebraic circle as the starting value, eq. (39)–(49)) and §7.6 (a
cylinder fit for a specified direction is a circle fit in the orthogonal
plane).
"""
from __future__ import annotations

import math

import numpy as np

from . import axis as hopp
from ..numerics.arith import F64
from .base import Chart, Feature, Partials
from .charts import center_normal_chart, hopp_axis_chart, plane_chart
from .common import CenterNormalFeature, algebraic_sphere, check_rank, principal_axes, radial_partials, require_points

__all__ = ["Circle3d", "Circle3dProjected", "circle_in_plane", "composed_system", "FEATURE", "PROJECTED"]


def circle_in_plane(X: np.ndarray, normal) -> tuple[np.ndarray, float]:
    """Float64 centre and radius of the circle of X projected along ``normal``.

    The centre lies in the plane through the centroid normal to ``normal``;
    the circle is the algebraic fit of seed 002 §5.2 in that plane, or the
    centroid with the mean in-plane distance where that fit fails.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    mode = hopp.choose_mode(n)
    _, u, w = hopp.orientation(mode, *hopp.angles_from_direction(mode, n), F64)
    u, w = np.array(u, dtype=float), np.array(w, dtype=float)
    m = X.mean(axis=0)
    Y = np.column_stack([(X - m) @ u, (X - m) @ w])
    alg = algebraic_sphere(Y)
    if alg is None:
        return m, float(np.mean(np.linalg.norm(Y, axis=1)))
    (cu, cw), R = alg
    return m + cu * u + cw * w, float(R)


class Circle3d(CenterNormalFeature):
    """Orthogonal (geometric) least-squares circle in space.

    With ρ = √P and s = ρ − R the per-point term and its partials are

    .. math::
       φ = h^2 + s^2,\\quad φ_h = 2h,\\ φ_{hh} = 2,\\quad
       φ_P = s/ρ,\\ φ_{PP} = R/(2ρ^3),\\quad
       φ_R = -2s,\\ φ_{PR} = -1/ρ,\\ φ_{RR} = 2,

    and φ_{hP} = φ_{hR} = 0.
    """

    name = "circle3d"
    codimension = 2
    n_extras = 1
    n_params = 6
    min_points = 3
    canonical_shape = {"center": 3, "normal": 3, "radius": 0}
    param_names = ("cx", "cy", "cz", "t1", "t2", "R")
    param_kinds = ("length",) * 3 + ("angle",) * 2 + ("length",)

    def F(self, h, P, ext, B, order):
        out = radial_partials(P, ext[0], B, order)
        out.value = out.value + h**2
        if order >= 1:
            out.h = 2 * h
        if order >= 2:
            out.hh = 2
        return out

    def signed_distance(self, h, P, ext, B):
        # the distance to a curve has no side: it is never negative
        return B.sqrt(h**2 + (B.sqrt(P) - ext[0]) ** 2)

    def naive(self, q, chart, B, order):
        return center_normal_chart(q, chart.mode, 1, B, order)

    def canonical(self, q, chart, B):
        n, _, _ = hopp.orientation(chart.mode, q[3], q[4], B)
        return {"center": list(q[:3]), "normal": list(n), "radius": q[5]}

    def from_canonical(self, params, chart):
        t1, t2 = hopp.angles_from_direction(chart.mode, params["normal"])
        return np.array(list(np.asarray(params["center"], float)) + [t1, t2, float(params["radius"])])

    def check_points(self, X):
        require_points(X, "circle3d", 3)
        check_rank(X, 2, "the points are collinear, so no circle is defined")

    def initial_estimates(self, X):
        """The circle in the least-squares plane, and in the plane normal to the middle principal axis.

        The smallest-variance direction is the normal of a full or long arc;
        on a short arc with noise of the size of its sagitta it may instead be
        the in-plane radial direction, which the second candidate covers.
        """
        lam, V = principal_axes(X)
        out = []
        # along the middle axis, coplanar points project onto a segment: no circle there
        for j in range(2 if lam[0] > 1e-10 * lam[2] else 1):
            n = V[:, j]
            c, R = circle_in_plane(X, n)
            out.append({"center": c, "normal": n, "radius": R})
        m = X.mean(axis=0)
        n = V[:, 0]
        U = X - m
        rho = np.linalg.norm(U - np.outer(U @ n, n), axis=1)
        out.append({"center": m, "normal": n, "radius": float(np.mean(rho))})
        return out



# -- the two stages of the projected fit, as plain least-squares terms ---------


class _PlaneTerms(Feature):
    """Σ h² for the plane n·x = δ, q = (t1, t2, δ) (seed 002 eq. (24))."""

    name = "plane stage"
    has_direction = True
    n_extras = 0
    n_params = 3

    def F(self, h, P, ext, B, order):
        out = Partials(value=h**2)
        if order >= 1:
            out.h = 2 * h
        if order >= 2:
            out.hh = 2
        return out

    def naive(self, q, chart, B, order):
        return plane_chart(q, chart.mode, B, order)


class _AxisRadialTerms(Feature):
    """Σ (√P − R)² about the axis through e x' + f y' along n, q = (t1, t2, e, f, R)."""

    name = "circle stage"
    has_direction = True
    n_extras = 1
    n_params = 5

    def F(self, h, P, ext, B, order):
        return radial_partials(P, ext[0], B, order)

    def naive(self, q, chart, B, order):
        return hopp_axis_chart(q, chart.mode, 1, B, order)


_PLANE = _PlaneTerms()
_RADIAL = _AxisRadialTerms()
# positions of (t1, t2, e, f, R) in the projected q = (t1, t2, δ, e, f, R)
_AXIS_IDX = [0, 1, 3, 4]
_RADIAL_IDX = [0, 1, 3, 4, 5]


def composed_system(q, chart, X, B, order=2):
    """The projected system composed from the generic plane and cylinder terms.

    The same (E, F, J) as :meth:`Circle3dProjected.system`, by a different
    route through :class:`~reference.geometry.base.Feature`'s chain rule.
    """
    E1, g1, H1 = _PLANE.objective(list(q[0:3]), chart, X, B, order)
    E2, g2, H2 = _RADIAL.objective([q[i] for i in _RADIAL_IDX], chart, X, B, order)
    E = E1 + E2
    if order == 0:
        return E, None, None
    Fv = B.zeros(6)
    Fv[0:3] = g1
    Fv[3:6] = g2[2:5]
    if order == 1:
        return E, Fv, None
    J = B.zeros((6, 6))
    J[0:3, 0:3] = H1
    J[3:6, 0:2] = H2[2:5, 0:2]
    J[3:6, 3:6] = H2[2:5, 2:5]
    return E, Fv, J


class _InPlaneCircle:
    """The circle stage with the normal held fixed: q = (e, f, R) for the float64 solver."""

    def __init__(self, t1, t2):
        self.t = [t1, t2]

    def system(self, q3, chart, X, B, order=2):
        E, g, H = _RADIAL.objective(self.t + list(q3), chart, X, B, order)
        return E, (None if g is None else g[2:5]), (None if H is None else H[2:5, 2:5])

    def renormalize(self, q, chart):
        return q, chart


class Circle3dProjected(Circle3d):
    """NIST's projected 3D circle: least-squares plane, then the circle of the projected points.

    With q = (t1, t2, δ, e, f, R), the plane objective
    :math:`E_1 = \\sum_i ((x_i - δn)\\cdot n)^2` in (t1, t2, δ) and the circle
    objective :math:`E_2 = \\sum_i (\\sqrt{P_i} - R)^2` in (t1, t2, e, f, R),
    P measured from the axis through e x' + f y' along n, the fit is the zero of

    .. math::
       F(q) = \\big(\\partial E_1/\\partial(t_1, t_2, δ),\\;
                   \\partial E_2/\\partial(e, f, R)\\big),

    whose Jacobian is block lower-triangular: the plane's Hessian, then the
    rows ∂²E_2/∂(e, f, R)∂(t_1, t_2) and ∂²E_2/∂(e, f, R)². The fit is a
    strict solution when both diagonal blocks are positive definite (the
    plane's smallest eigenvalue is simple and the in-plane circle is a strict
    minimum).  The centre is c = e x' + f y' + δ n, the circle's axis meeting
    the plane.  :meth:`objective` and :meth:`residuals` measure the true 3-D
    distances to that circle, :math:`h^2 + (\\sqrt P - R)^2`, which the
    projected fit does not minimise; their sum equals E_1 + E_2.

    References
    ----------
    seed 002 §4.2 eq. (24)–(25), §7.6; seed 001 eq. (10)–(17).
    """

    criteria = ("projected",)
    param_names = ("t1", "t2", "delta", "e", "f", "R")
    param_kinds = ("angle", "angle", "length", "length", "length", "length")
    angle_slots = (0, 1)

    def naive(self, q, chart, B, order):
        """v = (c, n, R) with c = a(t1, t2, e, f) + δ n(t1, t2)."""
        a, n, da, dn, d2a, d2n = hopp.axis_derivatives(chart.mode, [q[0], q[1], q[3], q[4]], B)
        delta = q[2]
        c = a + delta * n
        v = list(c) + list(n) + [q[5]]
        if order == 0:
            return v, None, None
        M = B.zeros((7, 6))
        M[0:3, _AXIS_IDX] = da + delta * dn
        M[0:3, 2] = n
        M[3:6, _AXIS_IDX] = dn
        M[6, 5] = B.number(1)
        T = B.zeros((7, 6, 6))
        T[np.ix_(range(3), _AXIS_IDX, _AXIS_IDX)] = d2a + delta * d2n
        T[0:3, 0:2, 2] = dn[:, 0:2]
        T[0:3, 2, 0:2] = dn[:, 0:2]
        T[np.ix_(range(3, 6), _AXIS_IDX, _AXIS_IDX)] = d2n
        return v, M, T

    def canonical(self, q, chart, B):
        v, _, _ = self.naive(q, chart, B, 0)
        return {"center": list(v[0:3]), "normal": list(v[3:6]), "radius": v[6]}

    def from_canonical(self, params, chart):
        n = np.asarray(params["normal"], float)
        n = n / np.linalg.norm(n)
        c = np.asarray(params["center"], float)
        t1, t2 = hopp.angles_from_direction(chart.mode, n)
        e, f = hopp.location_from_point(chart.mode, n, c)
        return np.array([t1, t2, float(c @ n), e, f, float(params["radius"])])

    def system(self, q, chart, X, B, order=2):
        r"""(E_1 + E_2, F, J) as in the class docstring, from in-plane coordinates.

        With x', y', n the frame of the angles, u_i = x_i·x', v_i = x_i·y'
        and h_i = x_i·n − δ, the circle stage is a plane circle about (e, f):
        ρ_i² = P_i = (u_i − e)² + (v_i − f)².  With c_u = (u − e)/ρ,
        c_v = (v − f)/ρ, s = ρ − R, u_a = x·∂x'/∂t_a, v_a = x·∂y'/∂t_a,
        ρ_a = c_u u_a + c_v v_a and w_a = c_v u_a − c_u v_a (sums over i
        understood),

        .. math::
           F = \big(2h\,x\cdot n_a,\; -2h,\; -2s c_u,\; -2s c_v,\; -2s\big),

           J_{ab} = 2 (x\cdot n_a)(x\cdot n_b) + 2h\,x\cdot n_{ab},\;
           J_{aδ} = -2\,x\cdot n_a,\; J_{δδ} = 2N,

           J_{ee} = 2c_u^2 + 2s c_v^2/ρ,\; J_{ef} = 2c_u c_v (1 - s/ρ),\;
           J_{ff} = 2c_v^2 + 2s c_u^2/ρ,\; J_{eR} = 2c_u,\; J_{fR} = 2c_v,\; J_{RR} = 2N,

           J_{e a} = -2c_u ρ_a - 2s c_v w_a/ρ,\; J_{f a} = -2c_v ρ_a + 2s c_u w_a/ρ,\;
           J_{R a} = -2ρ_a .

        :func:`composed_system` computes the same from the generic plane and
        cylinder terms (a cross-check in the tests).
        """
        zero = B.number(0)
        _, n, da, dn, d2a, d2n = hopp.axis_derivatives(chart.mode, [q[0], q[1], zero, zero], B)
        delta, e, f, R = q[2], q[3], q[4], q[5]
        h = X @ n - delta
        du = X @ da[:, 2] - e
        dv = X @ da[:, 3] - f
        rho = B.sqrt(du**2 + dv**2)
        s = rho - R
        E = (h**2).sum() + (s**2).sum()
        if order == 0:
            return E, None, None
        cu, cv = du / rho, dv / rho
        xn = [X @ dn[:, a] for a in range(2)]
        Fv = B.zeros(6)
        Fv[0] = 2 * (h * xn[0]).sum()
        Fv[1] = 2 * (h * xn[1]).sum()
        Fv[2] = -2 * h.sum()
        Fv[3] = -2 * (s * cu).sum()
        Fv[4] = -2 * (s * cv).sum()
        Fv[5] = -2 * s.sum()
        if order == 1:
            return E, Fv, None
        N = X.shape[0]
        J = B.zeros((6, 6))
        for a in range(2):
            for b in range(a, 2):
                J[a, b] = J[b, a] = 2 * (xn[a] * xn[b] + h * (X @ d2n[:, a, b])).sum()
            J[a, 2] = J[2, a] = -2 * xn[a].sum()
        J[2, 2] = B.number(2 * N)
        sr = s / rho
        J[3, 3] = 2 * (cu**2 + sr * cv**2).sum()
        J[3, 4] = J[4, 3] = 2 * (cu * cv * (1 - sr)).sum()
        J[4, 4] = 2 * (cv**2 + sr * cu**2).sum()
        J[3, 5] = J[5, 3] = 2 * cu.sum()
        J[4, 5] = J[5, 4] = 2 * cv.sum()
        J[5, 5] = B.number(2 * N)
        for a in range(2):
            ua = X @ d2a[:, a, 2]           # x · ∂x'/∂t_a
            va = X @ d2a[:, a, 3]           # x · ∂y'/∂t_a
            rho_a = cu * ua + cv * va
            w_a = sr * (cv * ua - cu * va)
            J[3, a] = (-2 * cu * rho_a - 2 * cv * w_a).sum()
            J[4, a] = (-2 * cv * rho_a + 2 * cu * w_a).sum()
            J[5, a] = -2 * rho_a.sum()
        return E, Fv, J

    def accepts(self, E_new, E_old) -> bool:
        # F is not a gradient, so E need not fall along a Newton step on F
        return True

    def pd_blocks(self):
        return [[0, 1, 2], [3, 4, 5]]

    def mixed(self, q, chart, X, B=F64):
        """∂F/∂x_i (n×6×3): the plane's and the circle stage's mixed derivatives, row-stacked."""
        q = np.asarray(q, float) if B is F64 else list(q)
        B1 = _PLANE.mixed(q[0:3], chart, X, B)
        B2 = _RADIAL.mixed([q[i] for i in _RADIAL_IDX], chart, X, B)
        return np.concatenate([B1, B2[:, 2:5, :]], axis=1)

    def plane_estimate(self, X, near=None):
        """The least-squares plane in closed form: (unit normal, δ) (seed 002 §4.2)."""
        _, V = principal_axes(X)
        n = V[:, 0]
        if near is not None and n @ near < 0:
            n = -n
        return n, float(X.mean(axis=0) @ n)

    def initial_estimates(self, X):
        n, _ = self.plane_estimate(X)
        c, R = circle_in_plane(X, n)
        m = X.mean(axis=0)
        U = X - m
        rho = np.linalg.norm(U - np.outer(U @ n, n), axis=1)
        return [{"center": c, "normal": n, "radius": R}, {"center": m, "normal": n, "radius": float(np.mean(rho))}]

    def solve_float(self, X, q0, chart, scales):
        """Closed-form plane, then float64 damped Newton on (e, f, R) with the normal fixed."""
        from ..fitting.solver import FloatSolution, solve_float

        start = self.canonical_f64(q0, chart)
        n, delta = self.plane_estimate(X, near=start["normal"])
        if hopp.needs_switch(chart.mode, n):
            chart = Chart(hopp.choose_mode(n))
        c = start["center"] - (start["center"] @ n - delta) * n
        q = self.from_canonical({"center": c, "normal": n, "radius": start["radius"]}, chart)
        inner = solve_float(_InPlaneCircle(q[0], q[1]), X, q[3:6], chart, list(scales[3:6]))
        q = np.concatenate([q[0:3], inner.q])
        E, Fv, J = self.system(q, chart, X, F64, 2)
        ok = inner.converged and math.isfinite(E)
        return FloatSolution(q, chart, float(E), ok, inner.trace, J, Fv)


FEATURE = Circle3d()
PROJECTED = Circle3dProjected()
