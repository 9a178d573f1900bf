"""Sphere: centre and radius; orthogonal distance ‖x − c‖ − r.

References
----------
seed 000 §4 (orthogonal fitting of spheres, eq. 4.1.1–4.1.5);
seed 002 §5.1–5.2 (geometric fit and the algebraic starting value).
"""
from __future__ import annotations

from .common import RadialFeature


class Sphere(RadialFeature):
    name = "sphere"
    dim = 3
    n_params = 4
    min_points = 4
    canonical_shape = {"center": 3, "radius": 0}
    param_names = ("cx", "cy", "cz", "r")
    param_kinds = ("length",) * 4
    degenerate_sentence = "the points are coplanar, so no sphere is defined"


FEATURE = Sphere()
