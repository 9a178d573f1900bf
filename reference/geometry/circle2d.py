"""Circle in the plane: centre (2) and radius; distance ‖x − c‖ − r.

References
----------
seed 002 §5.1–5.2 (geometric fit; algebraic start, pseudocode for circles).
"""
from __future__ import annotations

import numpy as np

from .base import Feature
from .charts import identity_chart
from .common import algebraic_sphere, check_rank, radial_partials, require_points


class Circle2d(Feature):
    name = "circle2d"
    dim = 2
    n_extras = 1
    n_params = 3
    min_points = 3
    canonical_shape = {"center": 2, "radius": 0}
    param_names = ("cx", "cy", "r")
    param_kinds = ("length",) * 3

    def F(self, h, P, ext, B, order):
        return radial_partials(P, ext[0], B, order)

    def signed_distance(self, h, P, ext, B):
        return B.sqrt(P) - ext[0]

    def naive(self, q, chart, B, order):
        return identity_chart(q, B, order)

    def canonical(self, q, chart, B):
        return {"center": list(q[:2]), "radius": q[2]}

    def from_canonical(self, params, chart):
        return np.array(list(np.asarray(params["center"], float)) + [float(params["radius"])])

    def check_points(self, X):
        require_points(X, "circle2d", 3)
        check_rank(X, 2, "the points are collinear, so no circle is defined")

    def initial_estimates(self, X):
        out = []
        alg = algebraic_sphere(X)
        if alg is not None:
            out.append({"center": alg[0], "radius": alg[1]})
        c = X.mean(axis=0)
        out.append({"center": c, "radius": float(np.mean(np.linalg.norm(X - c, axis=1)))})
        return out

    def size_scale(self, params, X):
        return abs(float(params["radius"]))


FEATURE = Circle2d()
