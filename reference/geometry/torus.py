"""Torus: centre, unit normal (the axis), major radius R and minor radius r.

A point at height :math:`h = (x - c)\\cdot n` above the equatorial plane and at
distance :math:`\\rho = \\sqrt{P}` from the axis is at distance
:math:`D = \\sqrt{h^2 + (\\rho - R)^2}` from the core circle, and at signed
distance :math:`D - r` from the torus (positive outside the tube).  The fit
minimises :math:`\\sum_i (D_i - r)^2` over q = (c_x, c_y, c_z, t_1, t_2, R, r),
the normal in Hopp's angles.

References
----------
seed 001, "A Better Representation" eq. (6), (8), (16) (the normal and its
derivatives) and "Fitting Considerations" (mode switching); seed 002 §4.2
(principal axes of the scatter for the starting normal) and §5.2 (algebraic
circle for the starting centre and major radius).
"""
from __future__ import annotations

import numpy as np

from .base import Partials
from .charts import center_normal_chart
from .circle3d import circle_in_plane
from .common import CenterNormalFeature, check_rank, principal_axes, require_points
from . import axis as hopp

__all__ = ["Torus", "FEATURE"]


class Torus(CenterNormalFeature):
    """Orthogonal least-squares torus.

    The per-point term is composed as φ = G(Q, r) with Q = Q(h, P, R):

    .. math::
       G = (\\sqrt Q - r)^2,\\qquad Q = h^2 + (\\sqrt P - R)^2 .

    With D = √Q, w = D − r, ρ = √P, s = ρ − R, the partials of the parts are

    .. math::
       G_Q = w/D,\\ G_{QQ} = r/(2D^3),\\ G_r = -2w,\\ G_{Qr} = -1/D,\\ G_{rr} = 2;

       Q_h = 2h,\\ Q_{hh} = 2,\\ Q_P = s/ρ,\\ Q_{PP} = R/(2ρ^3),\\
       Q_R = -2s,\\ Q_{PR} = -1/ρ,\\ Q_{RR} = 2,\\ Q_{hP} = Q_{hR} = 0,

    and by the chain rule, for α, β ∈ {h, P, R},

    .. math::
       φ_α = G_Q Q_α,\\quad φ_{αβ} = G_{QQ} Q_α Q_β + G_Q Q_{αβ},\\quad
       φ_{αr} = G_{Qr} Q_α,\\quad φ_r = G_r,\\quad φ_{rr} = 2 .
    """

    name = "torus"
    n_extras = 2
    n_params = 7
    min_points = 7
    canonical_shape = {"center": 3, "normal": 3, "major_radius": 0, "minor_radius": 0}
    param_names = ("cx", "cy", "cz", "t1", "t2", "R", "r")
    param_kinds = ("length",) * 3 + ("angle",) * 2 + ("length",) * 2

    def F(self, h, P, ext, B, order):
        R, r = ext
        rho = B.sqrt(P)
        s = rho - R
        Q = h**2 + s**2
        D = B.sqrt(Q)
        w = D - r
        if order == 0:
            return Partials(value=w**2)
        GQ = w / D
        Gr = -2 * w
        Qh, QP, QR = 2 * h, s / rho, -2 * s
        out = Partials(value=w**2, h=GQ * Qh, P=GQ * QP, e=[GQ * QR, Gr])
        if order >= 2:
            GQQ = r / (2 * D**3)
            GQr = -1 / D
            out.hh = GQQ * Qh**2 + 2 * GQ
            out.hP = GQQ * Qh * QP
            out.PP = GQQ * QP**2 + GQ * (R / (2 * rho**3))
            out.he = [GQQ * Qh * QR, GQr * Qh]
            out.Pe = [GQQ * QP * QR - GQ / rho, GQr * QP]
            RR = GQQ * QR**2 + 2 * GQ
            Rr = GQr * QR
            out.ee = [[RR, Rr], [Rr, 2]]
        return out

    def signed_distance(self, h, P, ext, B):
        R, r = ext
        return B.sqrt(h**2 + (B.sqrt(P) - R) ** 2) - r

    def naive(self, q, chart, B, order):
        return center_normal_chart(q, chart.mode, 2, B, order)

    def canonical(self, q, chart, B):
        n, _, _ = hopp.orientation(chart.mode, q[3], q[4], B)
        return {"center": list(q[:3]), "normal": list(n), "major_radius": q[5], "minor_radius": q[6]}

    def from_canonical(self, params, chart):
        t1, t2 = hopp.angles_from_direction(chart.mode, params["normal"])
        c = list(np.asarray(params["center"], float))
        return np.array(c + [t1, t2, float(params["major_radius"]), float(params["minor_radius"])])

    def check_points(self, X):
        require_points(X, "torus", 7)
        check_rank(X, 2, "the points are collinear, so no torus is defined")

    def initial_estimates(self, X):
        """Candidates around each principal axis taken as the normal.

        For a full ring the smallest-variance axis of the scatter is the
        normal, the centroid the centre, R the mean in-plane radius and r the
        rms distance from the core circle.  On a partial ring the centroid is
        off the axis, so the centre and R also come from the algebraic circle
        of the points projected along the normal (seed 002 §5.2); on a short
        sector the normal may be another principal axis, so each is tried.
        """
        _, V = principal_axes(X)
        m = X.mean(axis=0)
        out = []
        for j in range(3):
            n = V[:, j]
            cands = [circle_in_plane(X, n)]
            if j == 0:
                U = X - m
                rho = np.linalg.norm(U - np.outer(U @ n, n), axis=1)
                cands.insert(0, (m, float(np.mean(rho))))
            for c, R in cands:
                U = X - c
                h = U @ n
                rho = np.linalg.norm(U - np.outer(h, n), axis=1)
                r = float(np.sqrt(np.mean(h**2 + (rho - R) ** 2)))
                if np.isfinite(R) and R > 0 and r > 0:
                    out.append({"center": c, "normal": n, "major_radius": R, "minor_radius": r})
        tube = _tube_start(X)
        if tube is not None:
            out.append(tube)
        return out


def _tube_start(X):
    """A start for a short sector: locally the torus is a bent cylinder.

    A cylinder fitted to the points gives the tube radius r; moving each point
    by r toward the cylinder's axis gives points near the core circle, and the
    3D circle fitted to those gives the centre, the normal and R.  (The
    principal-axis candidates above fail on sectors of a few tens of degrees,
    where the scatter does not show the ring's plane.)
    """
    from .circle3d import FEATURE as circle
    from .cylinder import FEATURE as cylinder

    from ..fitting.solver import solve_starts, subsample

    def best_fit(feat, Y):
        # a start only: the cylinder and the core circle are fitted to a subsample (about 2000 points), their
        # starts first to a smaller one (about 500, when there are more than 1000 points)
        Y = subsample(Y)
        size = max(float(np.max(np.abs(Y))), 1e-300)
        sols = solve_starts(feat, Y, feat.initial_estimates(Y), size, subsample(Y, 500))
        sols = [s for s in sols if np.isfinite(s.objective)]
        if not sols:
            return None
        b = min(sols, key=lambda s: s.objective)
        return feat.canonical_f64(b.q, b.chart)

    try:
        cyl = best_fit(cylinder, X)
        if cyl is None:
            return None
        p, d, r = np.asarray(cyl["point"]), np.asarray(cyl["direction"]), float(cyl["radius"])
        U = X - p
        W = U - np.outer(U @ d, d)
        norms = np.linalg.norm(W, axis=1)
        if not (r > 0 and np.all(norms > 0)):
            return None
        core = X - r * W / norms[:, None]
        m = core.mean(axis=0)
        circ = best_fit(circle, core - m)
        if circ is None:
            return None
        R = float(circ["radius"])
        if not (np.isfinite(R) and R > 0):
            return None
        return {"center": np.asarray(circ["center"]) + m, "normal": np.asarray(circ["normal"]),
                "major_radius": R, "minor_radius": r}
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return None



FEATURE = Torus()
