"""Line in space: a point and a direction; distance from the line.

The line is an axis in Hopp's representation, q = (t1, t2, e, f) (seed 001):
two angles of the direction n and the two coordinates of the axis point a
nearest the frame origin.  With h = (x − a)·n and P = ‖x − a‖² − h², the
squared orthogonal distance is P itself,

.. math::
   φ = F(P) = P, \\qquad F_P = 1,

and every second partial of F vanishes: the curvature of the objective comes
entirely from the building block P and from the chart.  The signed distance
is √P (a line has no inside).  For the residual estimate of the noise, each
P_i gathers two noise components, so σ̂² = E/(2n − 4).

References
----------
seed 002 §4.1 (the orthogonal-regression line: centroid and the eigenvector
of the largest eigenvalue of the scatter matrix);
seed 001, "A Better Representation", eq. (10)–(17).
"""
from __future__ import annotations

import numpy as np

from .base import Partials
from .charts import hopp_axis_chart
from .common import AxisFeature, check_rank, principal_axes, require_points
from .moments import MomentSums


class Line3d(MomentSums, AxisFeature):
    name = "line3d"
    dim = 3
    n_extras = 0
    n_params = 4
    min_points = 2
    canonical_shape = {"point": 3, "direction": 3}
    param_names = ("t1", "t2", "e", "f")
    param_kinds = ("angle", "angle", "length", "length")
    direction_entry = "direction"
    codimension = 2          # a point leaves a line in two independent directions
    moment_kind = "P"        # E = Σ P = tr U₂ − nᵀU₂n from the moments (reference.geometry.moments)

    def F(self, h, P, ext, B, order):
        if order == 0:
            return Partials(value=P)
        return Partials(value=P, P=B.number(1))

    def signed_distance(self, h, P, ext, B):
        return B.sqrt(P)

    def naive(self, q, chart, B, order):
        return hopp_axis_chart(q, chart.mode, 0, B, order)

    def canonical(self, q, chart, B):
        v, _, _ = hopp_axis_chart(q, chart.mode, 0, B, 0)
        return {"point": list(v[:3]), "direction": list(v[3:6])}

    def from_canonical(self, params, chart):
        return np.array(self.axis_q(params["point"], params["direction"], chart))

    def check_points(self, X):
        require_points(X, "line3d", 2)
        check_rank(X, 1, "all points coincide, so no line is defined")

    def initial_estimates(self, X):
        _, V = principal_axes(X)
        return [{"point": X.mean(axis=0), "direction": V[:, -1]}]


FEATURE = Line3d()
