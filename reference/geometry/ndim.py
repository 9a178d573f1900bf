"""The n-dimensional features (issue 15): ``hyperplane``, ``hypersphere`` and ``flat`` in n ≥ 4 coordinates.

The 2D and 3D features keep their own names: a hyperplane in 2 or 3
coordinates is a ``line2d`` or a ``plane``, a hypersphere a ``circle2d`` or a
``sphere``, so :func:`ndim_feature` refuses n < 4 with one sentence that names
them (one fit per geometry, one set of published conventions).  The
dimension is the points' width: a points file with n columns gives the
n-dimensional feature, and the fit's input record says n.

The criteria generalise the 2D/3D ones without copying them:

* ``hyperplane``, ``orthogonal`` (seed 002 §4.2, "Fitting by a Hyperplane"):
  the normal is the eigenvector of the smallest eigenvalue of the exact
  scatter matrix about the exact mean (:mod:`reference.fitting.scatter`,
  with the eigenpair enclosure of :mod:`reference.fitting.eigen`); canonical
  ``point`` (the exact mean of the points) and ``normal`` (unit, largest
  component positive);
* ``hyperplane``, ``height`` (seed 002 §3.3, "Hyperplane Fitting"): x_n as an
  affine function of x_1 … x_{n−1}, the exact normal equations of
  :class:`~reference.geometry.linear_models.HeightHyperplane`; canonical
  ``coefficients`` (s_1, …, s_{n−1}, t) of x_n = s_1 x_1 + … + s_{n−1} x_{n−1} + t
  in the data's frame;
* ``hypersphere``, ``orthogonal`` (seed 002 §5.1 in n dimensions): the
  identity-chart radial feature of :class:`~reference.geometry.common.RadialFeature`
  at dimension n, certified by the same Krawczyk machinery as the sphere;
* ``hypersphere``, ``squared_lengths`` and ``quadratic_coefficients``
  (seed 002 §5.2, §5.3): the exact models of the circle and sphere at
  dimension n;
* ``flat``, ``orthogonal`` (seed 002 §4.3, "Fitting by a Flat"): a
  k-dimensional flat, 1 ≤ k ≤ n − 2 (k = n − 1 is the hyperplane), the
  invariant subspace of the k largest eigenvalues of the exact scatter
  matrix (:func:`reference.fitting.scatter.fit_flat`).
"""
from __future__ import annotations

from functools import lru_cache

from flint import fmpq
from mpmath import mp

from ..errors import InputError
from .base import axis_names
from .common import RadialFeature
from .linear_models import HeightHyperplane, SquaredLengths
from .quadratic_coefficients import QuadraticCoefficients

__all__ = ["NDIM_CRITERIA", "MIN_DIM", "MAX_DIM", "axis_names", "ndim_feature", "ScatterHyperplane"]

#: the smallest and largest number of coordinates an n-D feature takes
MIN_DIM = 4
MAX_DIM = 32

#: the n-D features and their criteria, in the order the catalogue lists them
NDIM_CRITERIA = {
    "hyperplane": ("orthogonal", "height"),
    "hypersphere": ("orthogonal", "squared_lengths", "quadratic_coefficients"),
    "flat": ("orthogonal",),
}

#: the 2D and 3D features that an n-D feature is in 2 and 3 coordinates
LOW_DIM_NAMES = {"hyperplane": ("line2d", "plane"), "hypersphere": ("circle2d", "sphere"),
                 "flat": ("line2d", "line3d or plane")}


class ScatterHyperplane:
    """``hyperplane``, ``orthogonal``: the smallest eigenvector of the exact scatter matrix (seed 002 §4.2)."""

    exact_route = "scatter"
    criterion = "orthogonal"
    position_entries = ("center", "point")
    direction_entry = "normal"
    noise_coordinates = None

    def __init__(self, dim):
        self.name = "hyperplane"
        self.dim = dim
        self.n_params = dim
        self.min_points = dim
        self.canonical_shape = {"point": dim, "normal": dim}
        self.degenerate_sentence = (f"the points lie in a flat of dimension less than {dim - 1}, so the fitted "
                                    f"hyperplane is not determined")

    @property
    def data_coordinates(self):
        return axis_names(self.dim)


class ScatterFlat(ScatterHyperplane):
    """``flat``, ``orthogonal``: a k-dimensional flat in n-D, the k largest eigenvectors of the exact scatter matrix.

    Canonical ``point`` (the exact mean) and ``directions`` (k rows of n: the orthonormal basis made by
    Gram–Schmidt of the projections of the coordinate axes onto the flat, each step taking the axis whose
    remaining projection is longest, ties to the lower index; :mod:`reference.fitting.scatter`).
    """

    exact_route = "flat"
    direction_entry = "directions"

    def __init__(self, dim, k):
        super().__init__(dim)
        self.name = "flat"
        self.k = k
        self.n_params = (k + 1) * (dim - k)
        self.min_points = k + 2
        self.canonical_shape = {"point": dim, "directions": k * dim}
        self.degenerate_sentence = (f"the points lie in a flat of dimension less than {k}, so the fitted {k}-flat is "
                                    f"not determined")


class HeightCoefficients(HeightHyperplane):
    """``hyperplane``, ``height``: canonical ``coefficients`` (s_1 … s_{n−1}, t) of x_n = s·x' + t.

    The fit's θ = (s, t_c) is written in the centred frame y = x − c0, so in
    the data's frame t = t_c + c0_n − s·c0' (rational, exact).
    """

    def __init__(self, dim):
        last = axis_names(dim)[-1]
        super().__init__("hyperplane", dim, {"coefficients": dim}, None,
                         f"the points' first {dim - 1} coordinates lie in a flat of lower dimension, so {last} as an "
                         f"affine function of them is not determined")
        self.residual_text = f"vertical offset (along {last})"

    def canonical_exact(self, theta, c0):
        s = list(theta[:-1])
        t = theta[-1] + c0[-1] - sum((a * b for a, b in zip(s, c0[:-1])), fmpq(0))
        return {"coefficients": s + [t]}

    def canonical_jacobian(self, theta, exact, c0):
        p = len(theta)
        rows = [[mp.one if j == i else mp.zero for j in range(p)] for i in range(p - 1)]
        rows.append([-mp.mpf(int(c.p)) / int(c.q) for c in c0[:-1]] + [mp.one])
        return rows


class Hypersphere(RadialFeature):
    """``hypersphere``, ``orthogonal``: centre (n) and radius, distance ‖x − c‖ − r."""

    def __init__(self, dim):
        self.name = "hypersphere"
        self.dim = dim
        self.n_params = dim + 1
        self.min_points = dim + 1
        self.canonical_shape = {"center": dim, "radius": 0}
        self.param_names = tuple(f"c{i + 1}" for i in range(dim)) + ("r",)
        self.param_kinds = ("length",) * (dim + 1)
        self.degenerate_sentence = f"the points lie in a hyperplane, so no hypersphere in {dim} dimensions is defined"

    @property
    def data_coordinates(self):
        return axis_names(self.dim)


class HypersphereCoefficients(QuadraticCoefficients):
    def __init__(self, dim):
        super().__init__("hypersphere", dim)
        self.flat_sentence = ("the smallest eigenvector has no |X|² term (f2 = 0 within its enclosure), so it "
                              "describes a hyperplane, not a hypersphere")
        self.imaginary_sentence = ("the smallest eigenvector describes an imaginary hypersphere (r² < 0, seed 002 "
                                   "§5.3), so there is no hypersphere to publish")


_BUILD = {
    ("hyperplane", "orthogonal"): ScatterHyperplane,
    ("hyperplane", "height"): HeightCoefficients,
    ("flat", "orthogonal"): ScatterFlat,
    ("hypersphere", "orthogonal"): Hypersphere,
    ("hypersphere", "squared_lengths"): lambda d: SquaredLengths(
        "hypersphere", d, "the points lie in a hyperplane, so no hypersphere is defined"),
    ("hypersphere", "quadratic_coefficients"): HypersphereCoefficients,
}


def check_flat_dimension(dim: int, k) -> int:
    """The flat's dimension k if a flat in ``dim`` coordinates takes it (1 to dim − 2), else one sentence."""
    if k is None:
        raise InputError(f"a flat needs its dimension k, 1 to {dim - 2} in {dim} coordinates (fitref fit --dimension, "
                         f"'dimension' in POST /v1/fits)")
    if not isinstance(k, int) or isinstance(k, bool):
        raise InputError(f"the dimension of a flat must be a whole number, got {k!r}")
    if k == dim - 1:
        raise InputError(f"a flat of dimension {k} in {dim} coordinates is a hyperplane: fit it as a hyperplane")
    if not 1 <= k <= dim - 2:
        raise InputError(f"the dimension of a flat in {dim} coordinates must be from 1 to {dim - 2}, got {k}")
    return k


def check_dim(name: str, dim) -> int:
    """``dim`` if an n-D feature takes it, else one sentence (naming the 2D/3D feature for n = 2, 3)."""
    if not isinstance(dim, int) or isinstance(dim, bool):
        raise InputError(f"a {name} needs points with a whole number of coordinates, got {dim!r}")
    if dim in (2, 3) and name == "flat":
        raise InputError(f"a flat in {dim} coordinates is a line2d, line3d or plane: fit it as one; a flat takes "
                         f"{MIN_DIM} to {MAX_DIM} coordinates per point")
    if dim in (2, 3):
        other = LOW_DIM_NAMES[name][dim - 2]
        raise InputError(f"a {name} in {dim} coordinates is a {other}: fit it as a {other}; a {name} takes "
                         f"{MIN_DIM} to {MAX_DIM} coordinates per point")
    if not MIN_DIM <= dim <= MAX_DIM:
        raise InputError(f"a {name} takes {MIN_DIM} to {MAX_DIM} coordinates per point, got {dim}")
    return dim


@lru_cache(maxsize=None)
def ndim_feature(name: str, criterion: str, dim: int, k: int | None = None):
    """The (cached) object of an n-D feature, criterion and dimension (and a flat's k); KeyError for an unknown pair."""
    build = _BUILD[(name, criterion)]
    if name == "flat":
        dim = check_dim(name, dim)
        return build(dim, check_flat_dimension(dim, k))
    return build(check_dim(name, dim))
