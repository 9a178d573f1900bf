"""Criteria whose minimiser solves a linear least-squares problem exactly.

Each model here writes its criterion as Σ_i (a_iᵀθ − b_i)², with a design row
a_i and a target b_i computed from the point x_i in exact rationals, so that
the minimiser θ* solves the normal equations AᵀA θ = Aᵀb exactly
(:mod:`reference.fitting.linear` solves them in python-flint's ``fmpq_mat``).
A model also says how θ maps to the feature's canonical parameters (exactly
where the map is rational, as mpmath intervals where it takes a square root),
the Jacobian of that map, and how the design depends on the noisy coordinates
(for the covariance).

* ``height`` for ``line2d`` and ``plane`` (seed 002 §3, "Affine Fitting of
  Points Using Height Fields": §3.1 the line y = a x + b, §3.2 the plane
  z = a x + b y + c): the offsets are **vertical**, along the last
  coordinate; θ = (slopes, offset) in the fit's centred frame.
* ``squared_lengths`` for ``circle2d`` and ``sphere`` (seed 002 §5.2,
  "Fitting Using Differences of Squared Lengths and Squared Radius", eq. 39;
  its eq. 41 and 49 are the closed form): with k = r² − |C|², the residual
  |X|² − 2 C·X − k is linear in θ = (C, k).

The models are pure descriptions; they are not iterative :class:`Feature`
formulas (``exact_route`` tells the fit to take the exact route).  :data:`EXACT`
registers them with the paraboloid (:mod:`.paraboloid`) and the eigenvector
criterion (:mod:`.quadratic_coefficients`).
"""
from __future__ import annotations

from flint import fmpq, fmpq_mat
from mpmath import iv, mp

from ..errors import DegenerateDataError
from .base import Feature, axis_names

__all__ = ["LinearModel", "HeightHyperplane", "SquaredLengths", "interval", "EXACT"]

AXES = ("x", "y", "z")


def interval(q: fmpq):
    """An mpmath interval enclosing the rational ``q`` at the current ``iv.prec``."""
    return iv.mpf(int(q.p)) / iv.mpf(int(q.q))


def mp_of(q: fmpq):
    """``q`` rounded to the current mpmath precision."""
    return mp.mpf(int(q.p)) / int(q.q)


class LinearModel(Feature):
    """A criterion Σ_i (a_iᵀθ − b_i)² with exact rational rows (see the module docstring)."""

    exact_route = "linear"
    criterion: str
    #: the sentence of the DegenerateDataError raised when AᵀA is singular
    degenerate_sentence: str
    #: what the criterion's residual a_iᵀθ − b_i measures (docs and messages)
    residual_text: str

    @property
    def data_coordinates(self):
        return axis_names(self.dim)

    def design(self, x):
        """The row a_i (list of fmpq) and target b_i (fmpq) of the centred rational point ``x``."""
        raise NotImplementedError

    def canonical_exact(self, theta, c0):
        """Canonical parameters in the data's frame: name -> value or list of values.

        Each value is an ``fmpq`` (exact) or an mpmath interval (enclosing an
        irrational value); ``c0`` is the frame origin as fmpq.
        """
        raise NotImplementedError

    def canonical_jacobian(self, theta, exact, c0):
        """∂(canonical, flattened)/∂θ as a list of mp rows, at the mp values ``theta`` of the fmpq ``exact``.

        ``c0`` is the frame origin (fmpq); the map's derivatives do not depend on it except for a
        model whose parameters change with the frame (the paraboloid's coefficients).
        """
        raise NotImplementedError

    def mixed_gram(self, rows, theta, A, r):
        """Σ_i B_i B_iᵀ (an exact p×p ``fmpq_mat``), B_i = ∂(a_i r_i)/∂x_i over the noise coordinates.

        ``rows`` are the centred rational points, ``A`` the design matrix and
        ``r`` the residual column A θ − b.  Only called for models whose design
        depends on the noisy coordinates (``target_noise_only`` False).
        """
        raise NotImplementedError

    #: True when only the target b_i = last coordinate carries noise and a_i does not
    #: depend on it: then Σ_i B_i B_iᵀ = AᵀA and the covariance is σ² (AᵀA)⁻¹
    target_noise_only = False

    def sigma_from_residuals(self, S, dof, theta):
        """The coordinate noise σ̂ estimated from the minimal sum S (an mp number) with ``dof`` degrees of freedom."""
        return mp.sqrt(S / dof)

    def check_solution(self, theta) -> None:
        """Raise DegenerateDataError when the exact minimiser does not describe the feature."""


class HeightHyperplane(LinearModel):
    """``height``: the last coordinate as an affine function of the others (seed 002 §3.1, §3.2).

    In the centred frame x_d = Σ_j s_j x_j + t, residual (s·x + t) − x_d,
    θ = (s_1 … s_{d−1}, t).  With w = (−s, 1) and σ = |w|²:

    * the unit normal is w/√σ (a line's direction is w turned by −90°,
      (w_2, −w_1)/√σ = (1, a)/√(1 + a²));
    * the published point is the foot of the frame origin, t·w/σ, shifted
      back by the frame origin: rational, and the point nearest the frame
      origin as for the orthogonal fit;
    * free directions get their largest component positive (decided on the
      exact rationals).
    """

    criterion = "height"
    target_noise_only = True

    def __init__(self, name, dim, canonical_shape, direction_entry, degenerate_sentence):
        self.name = name
        self.dim = dim
        self.n_params = dim
        self.min_points = dim
        self.canonical_shape = canonical_shape
        self.direction_entry = direction_entry
        self.degenerate_sentence = degenerate_sentence
        self.noise_coordinates = (dim - 1,)
        self.residual_text = f"vertical offset (along {axis_names(dim)[-1]})"

    def design(self, x):
        return list(x[:-1]) + [fmpq(1)], x[-1]

    def _w(self, theta):
        return [-s for s in theta[:-1]] + [type(theta[0])(1)]

    def _direction_raw(self, w):
        return [w[1], -w[0]] if self.dim == 2 else list(w)

    def _sign(self, theta):
        raw = self._direction_raw(self._w(theta))
        k = max(range(len(raw)), key=lambda i: (abs(raw[i]), -i))
        return 1 if raw[k] > 0 else -1

    def canonical_exact(self, theta, c0):
        w = self._w(theta)
        s = sum(v * v for v in w)
        t = theta[-1]
        foot = [t * v / s + c for v, c in zip(w, c0)]
        root = iv.sqrt(interval(s))
        sign = self._sign(theta)
        unit = [sign * interval(v) / root for v in self._direction_raw(w)]
        return {"point": foot, self.direction_entry: unit}

    def canonical_jacobian(self, theta, exact, c0):
        p = len(theta)
        w = [-v for v in theta[:-1]] + [mp.one]
        s = sum(v * v for v in w)
        root = mp.sqrt(s)
        t = theta[-1]
        sign = self._sign(exact)
        cols = []
        for j in range(p):
            dw = [mp.zero] * self.dim
            if j < p - 1:
                dw[j] = -mp.one
            ds = 2 * sum(a * b for a, b in zip(w, dw))
            dfoot = [t * a / s - t * b * ds / s**2 + (b / s if j == p - 1 else 0) for a, b in zip(dw, w)]
            dunit = [a / root - b * ds / (2 * s * root) for a, b in zip(dw, w)]
            dunit = [sign * v for v in self._direction_raw(dunit)]
            cols.append(dfoot + dunit)
        return [[cols[j][i] for j in range(p)] for i in range(len(cols[0]))]


class SquaredLengths(LinearModel):
    """``squared_lengths`` (seed 002 §5.2): Σ_i (|x_i − C|² − r²)², linear in θ = (C, k), k = r² − |C|².

    The residual is 2 C·x + k − |x|² (the same number as |x − C|² − r² with
    the opposite sign); C and r² = k + |C|² are rational, r = √(r²) is
    enclosed in interval arithmetic.
    """

    criterion = "squared_lengths"

    def __init__(self, name, dim, degenerate_sentence):
        self.name = name
        self.dim = dim
        self.n_params = dim + 1
        self.min_points = dim + 1
        self.canonical_shape = {"center": dim, "radius": 0}
        self.direction_entry = None
        self.degenerate_sentence = degenerate_sentence
        self.noise_coordinates = None
        self.residual_text = "squared length |X − C|² − r²"

    def design(self, x):
        return [2 * v for v in x] + [fmpq(1)], sum(v * v for v in x)

    def squared_radius(self, theta):
        return theta[-1] + sum(c * c for c in theta[:-1])

    def check_solution(self, theta):
        if self.squared_radius(theta) <= 0:
            raise DegenerateDataError(
                f"the squared-lengths minimiser has r² ≤ 0, so it describes no {self.name}")

    def canonical_exact(self, theta, c0):
        center = [c + o for c, o in zip(theta[:-1], c0)]
        return {"center": center, "radius": iv.sqrt(interval(self.squared_radius(theta)))}

    def canonical_jacobian(self, theta, exact, c0):
        d = self.dim
        C = theta[:-1]
        r = mp.sqrt(theta[-1] + sum(c * c for c in C))
        rows = [[mp.one if j == i else mp.zero for j in range(d + 1)] for i in range(d)]
        rows.append([c / r for c in C] + [1 / (2 * r)])
        return rows

    def mixed_gram(self, rows, theta, A, r):
        # r_i = a_iᵀθ − b_i = 2 C·x_i + k − |x_i|²;  B_i = ∂(a_i r_i)/∂x_i = 2 r_i E + a_i g_iᵀ with
        # E = [I; 0] (p×d) and g_i = ∂r_i/∂x_i = 2 (C − x_i), so that
        # Σ B_i B_iᵀ = 4 (Σ r_i²) E Eᵀ + 2 (E M + Mᵀ Eᵀ) + Σ |g_i|² a_i a_iᵀ,  M = Σ r_i g_i a_iᵀ (d×p)
        d, p, n = self.dim, self.n_params, len(rows)
        C = theta[:-1]
        g = [[2 * (c - v) for c, v in zip(C, x)] for x in rows]
        rg = fmpq_mat(n, d, [r[i, 0] * v for i in range(n) for v in g[i]])
        M = rg.transpose() * A
        weighted = fmpq_mat(n, p, [A[i, j] * sum((v * v for v in g[i]), fmpq(0)) for i in range(n) for j in range(p)])
        out = A.transpose() * weighted
        rr = 4 * (r.transpose() * r)[0, 0]
        for i in range(d):
            out[i, i] += rr
            for j in range(p):
                out[i, j] += 2 * M[i, j]
                out[j, i] += 2 * M[i, j]
        return out

    def sigma_from_residuals(self, S, dof, theta):
        # |x − C|² − r² ≈ 2 r d for a small orthogonal offset d: the residual's spread is about 2 r σ
        r = mp.sqrt(theta[-1] + sum(c * c for c in theta[:-1]))
        return mp.sqrt(S / dof) / (2 * r)


LINE2D_HEIGHT = HeightHyperplane("line2d", 2, {"point": 2, "direction": 2}, "direction",
                                 "all points have the same x, so y as a function of x is not determined")
PLANE_HEIGHT = HeightHyperplane("plane", 3, {"point": 3, "normal": 3}, "normal",
                                "the points' (x, y) are collinear, so z as a function of x and y is not determined")
CIRCLE2D_SQUARED = SquaredLengths("circle2d", 2, "the points are collinear, so no circle is defined")
SPHERE_SQUARED = SquaredLengths("sphere", 3, "the points are coplanar, so no sphere is defined")


def _exact_models():
    from .paraboloid import FEATURE as paraboloid
    from .quadratic_coefficients import CIRCLE2D, SPHERE

    return {
        ("line2d", "height"): LINE2D_HEIGHT,
        ("plane", "height"): PLANE_HEIGHT,
        ("paraboloid", "height"): paraboloid,
        ("circle2d", "squared_lengths"): CIRCLE2D_SQUARED,
        ("sphere", "squared_lengths"): SPHERE_SQUARED,
        ("circle2d", "quadratic_coefficients"): CIRCLE2D,
        ("sphere", "quadratic_coefficients"): SPHERE,
    }


EXACT = _exact_models()
