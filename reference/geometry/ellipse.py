"""Ellipse in the plane: centre, semi-axes (descending) and the major axis, by seed 002 §6.1's quadratic form.

q = (c_x, c_y, θ, a, b): the principal directions are the columns of R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]],
the major axis (cos θ, sin θ) with semi-axis a, the minor one with b; A = R diag(a⁻², b⁻²) Rᵀ and the criterion
Σ[(x − c)ᵀ A (x − c) − 1]² (:mod:`reference.geometry.quadric`).  R' = [[−sin θ, −cos θ], [cos θ, −sin θ]] and
R'' = −R.  Where a ≈ b the angle θ barely changes A: the Hessian is nearly singular in θ, the axis is poorly
determined, and the fit says in a warning what is certified (the centre and the semi-axes).

References
----------
seed 002 §6 (the ellipse as (x − c)ᵀ R D Rᵀ (x − c) = 1, its algebraic conic start) and §6.1 (the
quadratic-form error).
"""
from __future__ import annotations

import math

import numpy as np

from ..numerics.arith import F64
from .quadric import QuadraticFormFeature, rotation_chart
from .quadric_distance import OrthogonalQuadricMixin

__all__ = ["EllipseQuadraticForm", "EllipseOrthogonal", "FEATURE", "FEATURE_QUADRATIC_FORM", "rotation2"]


def rotation2(theta, B, order):
    """R(θ), [R'] and [[R'']] as nested lists of backend numbers."""
    arr = np.array([theta], dtype=B.dtype)
    s, c = B.sin(arr)[0], B.cos(arr)[0]
    R = [[c, -s], [s, c]]
    dR = [[[-s, -c], [c, -s]]] if order >= 1 else []
    d2R = [[[[-c, s], [-s, -c]]]] if order >= 2 else []
    return R, dR, d2R


class EllipseQuadraticForm(QuadraticFormFeature):
    """The 2D ellipse fitted by the quadratic-form criterion of seed 002 §6.1."""

    name = "ellipse"
    dim = 2
    n_rotation = 1
    n_params = 5
    min_points = 5
    canonical_shape = {"center": 2, "semi_axes": 2, "axis": 2}
    param_names = ("cx", "cy", "theta", "a", "b")
    param_kinds = ("length", "length", "angle", "length", "length")
    direction_entry = "axis"
    degenerate_sentence = "the points are collinear, so no ellipse is defined"
    not_ellipse_sentence = ("the points' algebraic conic is a hyperbola or parabola, not an ellipse, "
                            "so they do not determine an ellipse")

    def rotation(self, q, chart, B, order):
        return rotation2(q[2], B, order)

    def naive(self, q, chart, B, order):
        R, dR, d2R = rotation2(q[2], B, order)
        return rotation_chart(q, 2, 1, R, dR, d2R, B, order)

    def canonical(self, q, chart, B):
        R, _, _ = rotation2(q[2], B, 0)
        return {"center": list(q[:2]), "semi_axes": [q[3], q[4]], "axis": [R[0][0], R[1][0]]}

    def canonical_f64(self, q, chart):
        q = np.asarray(q, dtype=float)
        a, b = abs(q[3]), abs(q[4])
        th = q[2] if a >= b else q[2] + math.pi / 2
        a, b = max(a, b), min(a, b)
        return {"center": q[:2].copy(), "semi_axes": np.array([a, b]), "axis": np.array([math.cos(th), math.sin(th)])}

    def from_canonical(self, params, chart):
        c = np.asarray(params["center"], float)
        ax = np.asarray(params["axis"], float)
        a, b = (float(x) for x in params["semi_axes"])
        return np.array([c[0], c[1], math.atan2(ax[1], ax[0]), a, b])

    def _params(self, center, semi, V):
        return {"center": np.asarray(center, float), "semi_axes": np.asarray(semi, float),
                "axis": np.asarray(V[:, 0], float)}

    def result_warnings(self, parameters, bounds, covariance, names):
        return self.near_round_warning(parameters, bounds, covariance, names, "axis")


FEATURE_QUADRATIC_FORM = EllipseQuadraticForm()


class EllipseOrthogonal(OrthogonalQuadricMixin, EllipseQuadraticForm):
    """The 2D ellipse fitted by geometric (orthogonal) distances: :mod:`reference.geometry.quadric_distance`.

    The same parameters, charts and conventions as the quadratic-form ellipse; its float64 solution is the start.
    """

    quadratic_form_feature = FEATURE_QUADRATIC_FORM


FEATURE = EllipseOrthogonal()
