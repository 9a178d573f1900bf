"""Plane: a point and a normal; distance = offset along the normal.

Internally q = (t1, t2, δ): Hopp's two angles of the unit normal n (φ-θ or
ξ-η mode, switched with the 30° rule of :mod:`reference.geometry.axis`) and the signed
distance δ of the plane from the frame origin, so a = δ n is the plane's point
nearest the origin (:func:`reference.geometry.charts.plane_chart`).  With
h = (x − a)·n the signed orthogonal distance,

.. math::
   φ = F(h) = h^2, \\qquad F_h = 2h, \\quad F_{hh} = 2 .

References
----------
seed 002 §4.2 (orthogonal regression: the hyperplane through the centroid
normal to the eigenvector of the smallest eigenvalue of the scatter matrix);
seed 001, "A Better Representation" (the two angle modes), "Discussion"
(orientation-only problems).
"""
from __future__ import annotations

import numpy as np

from . import axis as hopp
from ..numerics.arith import F64
from .base import Chart, Feature
from .charts import plane_chart
from .common import check_rank, hyperplane_partials, principal_axes, require_points
from .moments import MomentSums


class Plane(MomentSums, Feature):
    name = "plane"
    dim = 3
    has_direction = True
    n_extras = 0
    n_params = 3
    min_points = 3
    canonical_shape = {"point": 3, "normal": 3}
    param_names = ("t1", "t2", "delta")
    param_kinds = ("angle", "angle", "length")
    direction_entry = "normal"
    moment_kind = "h2"       # E = Σ h² is a quadratic form in the moments (reference.geometry.moments)

    def F(self, h, P, ext, B, order):
        return hyperplane_partials(h, B, order)

    def signed_distance(self, h, P, ext, B):
        return h

    def naive(self, q, chart, B, order):
        return plane_chart(q, chart.mode, B, order)

    def canonical(self, q, chart, B):
        v, _, _ = plane_chart(q, chart.mode, B, 0)
        return {"point": list(v[:3]), "normal": list(v[3:6])}

    def chart_for(self, params):
        return Chart(hopp.choose_mode(params["normal"]))

    def from_canonical(self, params, chart):
        t1, t2 = hopp.angles_from_direction(chart.mode, params["normal"])
        n, _, _ = hopp.orientation(chart.mode, t1, t2, F64)
        return np.array([t1, t2, float(np.dot(np.asarray(params["point"], dtype=float), n))])

    def renormalize(self, q, chart):
        n, _, _ = hopp.orientation(chart.mode, q[0], q[1], F64)
        if hopp.needs_switch(chart.mode, n):
            new = Chart(hopp.other(chart.mode))
            return self.from_canonical(self.canonical_f64(q, chart), new), new
        return q, chart

    def check_points(self, X):
        require_points(X, "plane", 3)
        check_rank(X, 2, "the points are collinear, so no plane is defined")

    def initial_estimates(self, X):
        _, V = principal_axes(X)
        return [{"point": X.mean(axis=0), "normal": V[:, 0]}]


FEATURE = Plane()
