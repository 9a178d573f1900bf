"""Circle in the plane: centre (2) and radius; distance ‖x − c‖ − r.

References
----------
seed 002 §5.1–5.2 (geometric fit; algebraic start, pseudocode for circles).
"""
from __future__ import annotations

from .common import RadialFeature


class Circle2d(RadialFeature):
    name = "circle2d"
    dim = 2
    n_params = 3
    min_points = 3
    canonical_shape = {"center": 2, "radius": 0}
    param_names = ("cx", "cy", "r")
    param_kinds = ("length",) * 3
    degenerate_sentence = "the points are collinear, so no circle is defined"


FEATURE = Circle2d()
