"""Pieces used by several features: radial partials, estimates, axis charts."""
from __future__ import annotations

import math

import numpy as np

from . import axis as hopp
from ..numerics.arith import F64
from ..errors import DegenerateDataError, InputError, a_or_an
from .base import Chart, Feature, Partials

__all__ = ["radial_partials", "algebraic_sphere", "principal_axes", "AxisFeature", "CenterNormalFeature", "require_points"]


def radial_partials(P, R, B, order):
    """φ = (√P − R)² with its partials in P and R (sphere, circle, cylinder).

    With ρ = √P and r = ρ − R: φ_P = r/ρ, φ_PP = R/(2ρ³), φ_R = −2r,
    φ_PR = −1/ρ, φ_RR = 2.
    """
    rho = B.sqrt(P)
    r = rho - R
    if order == 0:
        return Partials(value=r**2)
    out = Partials(value=r**2, P=r / rho, e=[-2 * r])
    if order >= 2:
        out.PP = R / (2 * rho**3)
        out.Pe = [-1 / rho]
        out.ee = [[2]]
    return out


def hyperplane_partials(h, B, order):
    """φ = h² (plane, 2D line: the signed distance along the unit normal): φ_h = 2h, φ_hh = 2."""
    if order == 0:
        return Partials(value=h**2)
    out = Partials(value=h**2, h=2 * h)
    if order >= 2:
        out.hh = B.number(2)
    return out


def require_points(X: np.ndarray, feature: str, minimum: int) -> None:
    if X.shape[0] < minimum:
        raise InputError(f"{a_or_an(feature)} needs at least {minimum} points, got {X.shape[0]}")


def principal_axes(X: np.ndarray):
    """Eigenvalues (ascending) and eigenvectors (columns) of the scatter of centred X."""
    C = X - X.mean(axis=0)
    w, V = np.linalg.eigh(C.T @ C)
    return w, V


def check_rank(X: np.ndarray, rank: int, sentence: str) -> None:
    """Raise if the centred points span fewer than ``rank`` dimensions."""
    C = X - X.mean(axis=0)
    s = np.linalg.svd(C, compute_uv=False)
    scale = max(float(np.max(np.abs(X))), 1e-300)
    tol = 1e-12 * scale * math.sqrt(X.shape[0])
    if np.sum(s > tol) < rank:
        raise DegenerateDataError(sentence)


def algebraic_sphere(X: np.ndarray):
    """Centre and radius from the linear fit of |x|² + b·x + c = 0 (seed 002 §5.2)."""
    A = np.hstack([X, np.ones((X.shape[0], 1))])
    rhs = -(X**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    center = -sol[:-1] / 2
    r2 = float(center @ center - sol[-1])
    if not np.all(np.isfinite(center)) or r2 <= 0:
        return None
    return center, math.sqrt(r2)


class AxisFeature(Feature):
    """Features located by an axis in Hopp's representation (line, cylinder, cone)."""

    has_direction = True

    def chart_for(self, params):
        return Chart(hopp.choose_mode(params["direction"]))

    def direction_of(self, q, chart):
        n, _, _ = hopp.orientation(chart.mode, q[0], q[1], F64)
        return np.array(n, dtype=float)

    def renormalize(self, q, chart):
        n = self.direction_of(q, chart)
        if hopp.needs_switch(chart.mode, n):
            params = self.canonical(q, chart, F64)
            params = {k: (np.array(v, dtype=float) if isinstance(v, list) else float(v)) for k, v in params.items()}
            new = Chart(hopp.other(chart.mode))
            return self.from_canonical(params, new), new
        return q, chart

    def axis_q(self, point, direction, chart):
        """(t1, t2, e, f) of the axis through ``point`` along ``direction``."""
        t1, t2 = hopp.angles_from_direction(chart.mode, direction)
        e, f = hopp.location_from_point(chart.mode, direction, point)
        return [t1, t2, e, f]


class CenterNormalFeature(Feature):
    """Features located by a centre and a normal in Hopp's angles (circle3d, torus).

    The normal's two angles sit at ``angle_slots`` of q; a mode switch keeps
    the geometry and re-expresses q in the other mode (seed 001, "Fitting
    Considerations": switch when the declination comes within 30° of the pole).
    """

    has_direction = True
    direction_entry = "normal"
    angle_slots: tuple[int, int] = (3, 4)

    def chart_for(self, params):
        return Chart(hopp.choose_mode(params["normal"]))

    def normal_of(self, q, chart):
        i, j = self.angle_slots
        n, _, _ = hopp.orientation(chart.mode, float(q[i]), float(q[j]), F64)
        return np.array(n, dtype=float)

    def renormalize(self, q, chart):
        if hopp.needs_switch(chart.mode, self.normal_of(q, chart)):
            new = Chart(hopp.other(chart.mode))
            return self.from_canonical(self.canonical_f64(q, chart), new), new
        return q, chart


class RadialFeature(Feature):
    """Centre and radius in ``dim`` dimensions: the sphere and the 2D circle.

    The distance is ‖x − c‖ − r; q = (c, r) is already minimal, so the chart is
    the identity.  References: seed 000 §4 (eq. 4.1.1–4.1.5); seed 002 §5.1–5.2.
    """

    n_extras = 1
    canonical_shape: dict
    degenerate_sentence: str = ""

    def F(self, h, P, ext, B, order):
        return radial_partials(P, ext[0], B, order)

    def signed_distance(self, h, P, ext, B):
        return B.sqrt(P) - ext[0]

    def naive(self, q, chart, B, order):
        from .charts import identity_chart

        return identity_chart(q, B, order)

    def canonical(self, q, chart, B):
        return {"center": list(q[: self.dim]), "radius": q[self.dim]}

    def from_canonical(self, params, chart):
        return np.array(list(np.asarray(params["center"], float)) + [float(params["radius"])])

    def check_points(self, X):
        require_points(X, self.name, self.min_points)
        check_rank(X, self.dim, self.degenerate_sentence)

    def initial_estimates(self, X):
        """The algebraic fit (seed 002 §5.2) and the centroid with the mean distance."""
        out = []
        alg = algebraic_sphere(X)
        if alg is not None:
            out.append({"center": alg[0], "radius": alg[1]})
        c = X.mean(axis=0)
        out.append({"center": c, "radius": float(np.mean(np.linalg.norm(X - c, axis=1)))})
        return out
