"""``quadratic_coefficients`` for circles and spheres (seed 002 §5.3).

The circle or sphere is the zero set of f0 + f1·Y + f2 |Y|² with Y = X − Ā,
Ā the **exact mean of the points**, and the unit coefficient vector
f = (f0, f1, f2) minimises Σ_i (f·w_i)², w_i = (1, Y_i, |Y_i|²): the
eigenvector of the smallest eigenvalue of W = Σ_i w_i w_iᵀ (§5.3, eq. 54–59,
as its pseudocode computes it).  The unit norm makes the criterion depend on
the frame the coefficients are written in: seed 002's eq. 52, in the data's
own coordinates, is a different problem whose answer moves with the origin;
centred at the mean, the fit is translation and rotation invariant (it is not
scale invariant: f mixes units).  By eq. 53, C = Ā − f1/(2 f2) and
r² = (|f1|² − 4 f0 f2)/(4 f2²), which can be negative (§5.3's remark).

Solved by :func:`reference.fitting.eigen.fit_eigen`.
"""
from __future__ import annotations

from flint import fmpq

from .base import Feature, axis_names

__all__ = ["QuadraticCoefficients", "CIRCLE2D", "SPHERE"]


class QuadraticCoefficients(Feature):
    exact_route = "eigen"
    criterion = "quadratic_coefficients"
    direction_entry = None
    noise_coordinates = None

    def __init__(self, name, dim):
        self.name = name
        self.dim = dim
        self.n_params = dim + 1
        self.min_points = dim + 1
        self.canonical_shape = {"center": dim, "radius": 0}
        flat, round_ = ("line", "circle") if dim == 2 else ("plane", "sphere")
        self.flat_sentence = (f"the smallest eigenvector has no |X|² term (f2 = 0 within its enclosure), so it "
                              f"describes a {flat}, not a {round_}")
        self.imaginary_sentence = (f"the smallest eigenvector describes an imaginary {round_} (r² < 0, seed 002 §5.3), "
                                   f"so there is no {round_} to publish")

    @property
    def data_coordinates(self):
        return axis_names(self.dim)

    def row(self, y):
        """w = (1, y, |y|²) for a point y centred at the mean (fmpq)."""
        return [fmpq(1)] + list(y) + [sum((v * v for v in y), fmpq(0))]


CIRCLE2D = QuadraticCoefficients("circle2d", 2)
SPHERE = QuadraticCoefficients("sphere", 3)
