"""Sphere: centre and radius; orthogonal distance ‖x − c‖ − r.

References
----------
seed 000 §4 (orthogonal fitting of spheres, eq. 4.1.1–4.1.5);
seed 002 §5.1–5.2 (geometric fit and the algebraic starting value).
"""
from __future__ import annotations

import numpy as np

from .base import Chart, Feature
from .charts import identity_chart
from .common import algebraic_sphere, check_rank, radial_partials, require_points


class Sphere(Feature):
    name = "sphere"
    dim = 3
    n_extras = 1
    n_params = 4
    min_points = 4
    canonical_shape = {"center": 3, "radius": 0}
    param_names = ("cx", "cy", "cz", "r")
    param_kinds = ("length",) * 4

    def F(self, h, P, ext, B, order):
        return radial_partials(P, ext[0], B, order)

    def signed_distance(self, h, P, ext, B):
        return B.sqrt(P) - ext[0]

    def naive(self, q, chart, B, order):
        return identity_chart(q, B, order)

    def canonical(self, q, chart, B):
        return {"center": list(q[:3]), "radius": q[3]}

    def from_canonical(self, params, chart):
        return np.array(list(np.asarray(params["center"], float)) + [float(params["radius"])])

    def check_points(self, X):
        require_points(X, "sphere", 4)
        check_rank(X, 3, "the points are coplanar, so no sphere is defined")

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


FEATURE = Sphere()
