"""Cone: an axis, the radius at the axis point and the apex angle.

Internal parameters q = (t1, t2, e, f, s, α): Hopp's axis (seed 001) with a
the axis point nearest the frame origin, s the orthogonal distance from a to
the cone surface and α the half apex angle, the radius growing along +n when
α > 0.  This locates the cone near the data rather than at its apex, which may
be far away (seed 001, Discussion, after Forbes).  With h = (x − a)·n,
P = ‖x − a‖² − h², ρ = √P, c = cos α, σ = sin α, the signed orthogonal
distance (positive outside) and φ = d² are

.. math::
   d = ρ c - h σ - s, \\qquad φ = F(h, P, s, α) = d^2 .

With d_α = −(ρσ + hc) and the partial derivatives of ρ = √P (ρ_P = 1/(2ρ),
ρ_PP = −1/(4ρ³)), the partials of F are

.. math::
   F_h &= -2σd, \\qquad F_P = \\frac{c\\,d}{ρ}, \\\\
   F_{hh} &= 2σ^2, \\qquad F_{hP} = -\\frac{σc}{ρ}, \\qquad
   F_{PP} = \\frac{c^2}{2P} - \\frac{c\\,d}{2ρ^3}, \\\\
   F_s &= -2d, \\qquad F_α = -2d(ρσ + hc), \\\\
   F_{hs} &= 2σ, \\qquad F_{hα} = 2σ(ρσ + hc) - 2cd, \\\\
   F_{Ps} &= -\\frac{c}{ρ}, \\qquad F_{Pα} = -\\frac{c(ρσ + hc) + σd}{ρ}, \\\\
   F_{ss} &= 2, \\qquad F_{sα} = 2(ρσ + hc), \\qquad
   F_{αα} = 2(ρσ + hc)^2 + 2d(hσ - ρc) .

Canonical parameters (docs/conventions.md): ``point`` = a, ``direction`` = n oriented
toward increasing radius, ``radius`` = s / cos α (the cross-section radius at
``point``) and ``apex_angle_deg`` = 2α in degrees.  NIST's ``.fit`` line 7 is
s itself.

Starting values: Eberly's moment method (seed 002 §8.1: the axis from the
third-moment vector, eq. (153); vertex and cos²θ from the quartic
(164)–(165)), which needs points spread around the axis; and, for partial
cones and nearly cylindrical ones, the axes of the cylinder starts
(:func:`reference.geometry.cylinder.cylinder_starts`) with radius and angle
from a straight-line fit of the distance from the axis against the axial
position.

References
----------
seed 002 §8, eq. (138)–(165);
seed 001, "A Better Representation" and "Discussion" (the cone located by the
axis point nearest the centroid and its orthogonal distance to the surface).
"""
from __future__ import annotations

import math

import numpy as np
from mpmath import iv, mp

from .base import Partials
from .charts import hopp_axis_chart
from .common import AxisFeature, check_rank, require_points
from .cylinder import cylinder_starts

__all__ = ["Cone", "FEATURE", "eberly_cone_starts"]


def _pi(B):
    """π in the backend's own arithmetic (an enclosure in interval arithmetic)."""
    if B.name == "iv":
        return iv.pi
    if B.name == "mp":
        return +mp.pi
    return math.pi


def _sin_cos(alpha, B):
    arr = np.array([alpha], dtype=B.dtype)
    return B.sin(arr)[0], B.cos(arr)[0]


class Cone(AxisFeature):
    name = "cone"
    dim = 3
    n_extras = 2
    n_params = 6
    min_points = 6
    canonical_shape = {"point": 3, "direction": 3, "radius": 0, "apex_angle_deg": 0}
    param_names = ("t1", "t2", "e", "f", "s", "alpha")
    param_kinds = ("angle", "angle", "length", "length", "length", "angle")
    direction_entry = "direction"

    def F(self, h, P, ext, B, order):
        s, alpha = ext
        sn, c = _sin_cos(alpha, B)
        rho = B.sqrt(P)
        d = rho * c - h * sn - s
        if order == 0:
            return Partials(value=d**2)
        w = rho * sn + h * c           # −∂d/∂α
        out = Partials(value=d**2, h=-2 * sn * d, P=c * d / rho, e=[-2 * d, -2 * d * w])
        if order >= 2:
            out.hh = 2 * sn**2
            out.hP = -sn * c / rho
            out.PP = c**2 / (2 * P) - c * d / (2 * rho**3)
            out.he = [2 * sn, 2 * sn * w - 2 * c * d]
            out.Pe = [-c / rho, -(c * w + sn * d) / rho]
            out.ee = [[B.number(2), 2 * w], [2 * w, 2 * w**2 + 2 * d * (h * sn - rho * c)]]
        return out

    def signed_distance(self, h, P, ext, B):
        s, alpha = ext
        sn, c = _sin_cos(alpha, B)
        return B.sqrt(P) * c - h * sn - s

    def naive(self, q, chart, B, order):
        return hopp_axis_chart(q, chart.mode, 2, B, order)

    def canonical(self, q, chart, B):
        v, _, _ = hopp_axis_chart(q, chart.mode, 2, B, 0)
        s, alpha = v[6], v[7]
        _, c = _sin_cos(alpha, B)
        return {
            "point": list(v[:3]),
            "direction": list(v[3:6]),
            "radius": s / c,
            "apex_angle_deg": alpha * 360 / _pi(B),
        }

    def orient(self, params):
        """Direction toward increasing radius; a flat apex angle falls back to the sign rule.

        The internal half-angle is not confined: (α, s) and (α ± π, −s) give the
        same distances up to sign, so an apex angle outside (−180°, 180°] is first
        brought back by a multiple of 360° (the radius s / cos α is unchanged).
        """
        angle = float(params["apex_angle_deg"])
        wrapped = math.remainder(angle, 360.0)
        if wrapped == -180.0:
            wrapped = 180.0
        if wrapped != angle:
            params = dict(params)
            params["apex_angle_deg"] = wrapped
            angle = wrapped
        if angle < 0:
            params = dict(params)
            params["direction"] = -np.asarray(params["direction"], dtype=float)
            params["apex_angle_deg"] = -angle
            return params
        if angle == 0:
            return super().orient(params)
        return params

    def from_canonical(self, params, chart):
        """Internal q from any point on the axis, moved to the one nearest the origin."""
        u = np.asarray(params["direction"], dtype=float)
        u = u / np.linalg.norm(u)
        p = np.asarray(params["point"], dtype=float)
        alpha = math.radians(float(params["apex_angle_deg"])) / 2
        t = -float(p @ u)                 # a = p + t u is the axis point nearest the origin
        radius = float(params["radius"]) + t * math.tan(alpha)
        q = self.axis_q(p + t * u, u, chart)
        return np.array(q + [radius * math.cos(alpha), alpha])

    def check_points(self, X):
        require_points(X, "cone", 6)
        check_rank(X, 2, "the points are collinear, so no cone is defined")
        check_rank(X, 3, "the points are coplanar, so no cone is defined")

    def initial_estimates(self, X):
        out = eberly_cone_starts(X)
        for cyl in cylinder_starts(X):
            start = _cone_on_axis(X, cyl["point"], cyl["direction"])
            if start is not None:
                out.append(start)
        return out



def _cone_on_axis(X, point, direction):
    """Radius and angle by a straight-line fit of ρ against h on a given axis."""
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    D = X - point
    h = D @ u
    rho = np.sqrt(np.maximum((D**2).sum(axis=1) - h**2, 0.0))
    A = np.stack([np.ones_like(h), h], axis=1)
    (r0, slope), *_ = np.linalg.lstsq(A, rho, rcond=None)
    if not (np.isfinite(r0) and np.isfinite(slope)):
        return None
    if slope < 0:
        u, slope = -u, -slope
    # a cone needs some angle; a tiny one leaves the sign of the slope to the solver
    angle = max(math.degrees(2 * math.atan(slope)), 0.5)
    return {"point": np.asarray(point, float), "direction": u, "radius": float(r0), "apex_angle_deg": angle}


def eberly_cone_starts(X: np.ndarray) -> list[dict]:
    """Eberly's moment-based cone start (seed 002 §8.1.2–8.1.3), for both axis senses.

    The axis direction U is the normalised third-moment vector mean(|Δ|² Δ)
    (eq. (153)), with Δ the points relative to their centroid C.  For the vertex
    V = C − tU and s = cos²θ, the stationarity conditions of
    Σ (s(t² + 2a_i t + b_i) − (t + a_i)²)² reduce to the quartic g(t) = 0 of
    eq. (164)–(165) (a_i = U·Δ_i, b_i = Δ_i·Δ_i); of its real roots t > 0 with
    s = q₃(t)/p₃(t) in (0, 1) the one of least error is taken.
    """
    C = X.mean(axis=0)
    D = X - C
    b = (D**2).sum(axis=1)
    m3 = (b[:, None] * D).mean(axis=0)
    norm = np.linalg.norm(m3)
    if not norm > 0:
        return []
    out = []
    for U in (m3 / norm, -m3 / norm):
        a = D @ U
        c10, c20, c30 = a.mean(), (a**2).mean(), (a**3).mean()
        c01, c02, c11, c21 = b.mean(), (b**2).mean(), (a * b).mean(), (a**2 * b).mean()
        e0, e1, e2, e3, e4 = 3 * c10, 2 * c20 + c01, c11, 3 * c20, c30
        g4 = c30 - c11 + c10 * (c01 - c20)
        g3 = c21 - c02 + c01 * (c01 + c20) + 2 * (c10 * (c30 - c11) - c20**2)
        g2 = 3 * (c11 * (c01 - c20) + c10 * (c21 - c02))
        g1 = c01 * c21 - 3 * c02 * c20 + 2 * (c20 * c21 - c11 * (c30 - c11))
        g0 = c11 * c21 - c02 * c30
        coeffs = np.array([g4, g3, g2, g1, g0])
        if not np.all(np.isfinite(coeffs)) or not np.any(coeffs):
            continue
        roots = np.roots(np.trim_zeros(coeffs, "f"))
        best = None
        for r in roots:
            if abs(r.imag) > 1e-8 * max(1.0, abs(r.real)):
                continue
            t = r.real
            if not t > 0:
                continue
            p3 = e2 + t * (e1 + t * (e0 + t))
            q3 = e4 + t * (e3 + t * (e0 + t))
            if p3 == 0:
                continue
            s = q3 / p3
            if not 0 < s < 1:
                continue
            err = float(np.mean((s * (t * t + 2 * a * t + b) - (t + a) ** 2) ** 2))
            if best is None or err < best[0]:
                best = (err, s, t)
        if best is None:
            continue
        _, s, t = best
        half = math.acos(math.sqrt(s))
        out.append({"point": C - t * U, "direction": U, "radius": 0.0, "apex_angle_deg": math.degrees(2 * half)})
    return out


FEATURE = Cone()
