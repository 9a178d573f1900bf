"""Line in the plane: a point and a direction; distance = offset along the normal.

Internally the line is its unit normal m = (cos ψ, sin ψ) and its signed
distance δ from the frame origin, q = (ψ, δ), so that a = δ m is the line's
point nearest the origin.  In two dimensions one angle describes every
direction without a singularity, so no mode switching is needed (seed 001,
Discussion).  With h = (x − a)·m the signed orthogonal distance,

.. math::
   φ = F(h) = h^2, \\qquad F_h = 2h, \\quad F_{hh} = 2 .

The canonical direction is m rotated by +90°, (−sin ψ, cos ψ).

References
----------
seed 002 §4.1–4.2 (orthogonal regression: the line through the centroid along
the eigenvector of the largest eigenvalue of the scatter matrix);
seed 001, Discussion (a single angle suffices in the plane).
"""
from __future__ import annotations

import math

import numpy as np

from .base import Feature
from .charts import line2d_chart
from .common import check_rank, hyperplane_partials, principal_axes, require_points
from .moments import MomentSums


class Line2d(MomentSums, Feature):
    name = "line2d"
    dim = 2
    has_direction = True
    n_extras = 0
    n_params = 2
    min_points = 2
    canonical_shape = {"point": 2, "direction": 2}
    param_names = ("psi", "delta")
    param_kinds = ("angle", "length")
    direction_entry = "direction"
    moment_kind = "h2"       # E = Σ h² is a quadratic form in the moments (reference.geometry.moments)

    def F(self, h, P, ext, B, order):
        return hyperplane_partials(h, B, order)

    def signed_distance(self, h, P, ext, B):
        return h

    def naive(self, q, chart, B, order):
        return line2d_chart(q, B, order)

    def canonical(self, q, chart, B):
        v, _, _ = line2d_chart(q, B, 0)
        a, m = v[:2], v[2:4]
        return {"point": list(a), "direction": [-m[1], m[0]]}

    def from_canonical(self, params, chart):
        p = np.asarray(params["point"], dtype=float)
        u = np.asarray(params["direction"], dtype=float)
        u = u / np.linalg.norm(u)
        m = np.array([u[1], -u[0]])
        return np.array([math.atan2(m[1], m[0]), float(p @ m)])

    def check_points(self, X):
        require_points(X, "line2d", 2)
        check_rank(X, 1, "all points coincide, so no line is defined")

    def initial_estimates(self, X):
        _, V = principal_axes(X)
        return [{"point": X.mean(axis=0), "direction": V[:, -1]}]


FEATURE = Line2d()
