"""Ellipsoid in space: centre, semi-axes (descending) and the three principal axes, by seed 002 §6.1's quadratic form.

q = (c_x, c_y, c_z, ω_1, ω_2, ω_3, a_1, a_2, a_3).  The rotation is R = R(p) for the quaternion
p = p₀ ⊗ (1, ω) (:func:`quaternion_rotation`: R(p) = N(p)/|p|², N quadratic in p, so R is exactly orthogonal
for every ω); p₀ is a float64 quaternion held in the chart, and ω = 0 at the chart's own rotation, far from the
parameterisation's singularity (|ω| → ∞).  The solver folds ω into p₀ when it grows (a new chart).  Column m of
R is the principal direction with semi-axis a_m; A = R diag(a_m⁻²) Rᵀ and the criterion is
Σ[(x − c)ᵀ A (x − c) − 1]² (:mod:`reference.geometry.quadric`).  Derivatives: with p linear in ω
(∂p/∂ω_s = L_s), N_jk = pᵀ K_jk p and s = pᵀp,

.. math::
   R_s = (N_s - R\\, s_s)/s,\\qquad R_{st} = (N_{st} - R_s s_t - R_t s_s - R\\, s_{st})/s .

The published ``axes`` are the three unit directions as rows (row m = ±column m of R, the sign fixed in the chart
so that each row's largest component is positive), concatenated: nine numbers.  Where two semi-axes nearly
coincide (a spheroid) the rotation about the third axis is poorly determined, and the fit says in a warning what
is certified (the centre and the semi-axes).

References
----------
seed 002 §6 (the ellipsoid (x − c)ᵀ R D Rᵀ (x − c) = 1, its algebraic quadric start) and §6.1 (the
quadratic-form error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Chart
from .quadric import QuadraticFormFeature, rotation_chart
from .quadric_distance import OrthogonalQuadricMixin

__all__ = ["EllipsoidQuadraticForm", "EllipsoidOrthogonal", "FEATURE", "FEATURE_QUADRATIC_FORM", "RotationChart", "quaternion_rotation"]


@dataclass(frozen=True)
class RotationChart(Chart):
    """The chart of a rotation: an integer quaternion p₀ and the signs of the published axes rows.

    R(p) does not depend on the scale of p, so p₀ is a unit quaternion times 2⁴⁰ rounded to integers: every
    backend converts an integer exactly, so the rotation the polish, Arb, the float64 intervals and the published
    enclosure use is one and the same.
    """

    p0: tuple = (1 << 40, 0, 0, 0)
    signs: tuple = (1.0, 1.0, 1.0)


def _N(p):
    w, x, y, z = p
    return [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]


def _qmul(p, r):
    a1, b1, c1, d1 = p
    a2, b2, c2, d2 = r
    return [a1 * a2 - b1 * b2 - c1 * c2 - d1 * d2, a1 * b2 + b1 * a2 + c1 * d2 - d1 * c2,
            a1 * c2 - b1 * d2 + c1 * a2 + d1 * b2, a1 * d2 + b1 * c2 - c1 * b2 + d1 * a2]


def quaternion_rotation(p0, omega, B, order):
    """R, [R_s], [[R_st]] for p = p₀ ⊗ (1, ω) as nested lists of backend numbers."""
    P0 = [B.number(int(x)) for x in p0]
    one, zero = B.number(1), B.number(0)
    p = _qmul(P0, [one] + list(omega))
    L = [_qmul(P0, [zero] + [one if i == s else zero for i in range(3)]) for s in range(3)]   # ∂p/∂ω_s
    N = _N(p)
    s = sum((x * x for x in p[1:]), p[0] * p[0])
    R = [[N[j][k] / s for k in range(3)] for j in range(3)]
    if order == 0:
        return R, [], []
    # N is quadratic in p: ∂N(p)[L_s] = N(p, L_s) + N(L_s, p), the symmetric bilinear form twice
    def bil(p1, p2):
        return [[(_N([a + b for a, b in zip(p1, p2)])[j][k] - _N(p1)[j][k] - _N(p2)[j][k]) for k in range(3)]
                for j in range(3)]
    Ns = [bil(p, L[t]) for t in range(3)]
    ss = [2 * sum((p[i] * L[t][i] for i in range(1, 4)), p[0] * L[t][0]) for t in range(3)]
    dR = [[[(Ns[t][j][k] - R[j][k] * ss[t]) / s for k in range(3)] for j in range(3)] for t in range(3)]
    if order == 1:
        return R, dR, []
    d2R = [[None] * 3 for _ in range(3)]
    for t in range(3):
        for u in range(t, 3):
            Ntu = bil(L[t], L[u])
            stu = 2 * sum((L[t][i] * L[u][i] for i in range(1, 4)), L[t][0] * L[u][0])
            m = [[(Ntu[j][k] - dR[t][j][k] * ss[u] - dR[u][j][k] * ss[t] - R[j][k] * stu) / s for k in range(3)]
                 for j in range(3)]
            d2R[t][u] = d2R[u][t] = m
    return R, dR, d2R


def quaternion_of(R) -> np.ndarray:
    """A unit quaternion of the float64 rotation matrix R (Shepperd's method)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    cands = [1 + tr, 1 + 2 * R[0, 0] - tr, 1 + 2 * R[1, 1] - tr, 1 + 2 * R[2, 2] - tr]
    i = int(np.argmax(cands))
    r = np.sqrt(max(cands[i], 0.0)) / 2
    if i == 0:
        q = [r, (R[2, 1] - R[1, 2]) / (4 * r), (R[0, 2] - R[2, 0]) / (4 * r), (R[1, 0] - R[0, 1]) / (4 * r)]
    elif i == 1:
        q = [(R[2, 1] - R[1, 2]) / (4 * r), r, (R[0, 1] + R[1, 0]) / (4 * r), (R[0, 2] + R[2, 0]) / (4 * r)]
    elif i == 2:
        q = [(R[0, 2] - R[2, 0]) / (4 * r), (R[0, 1] + R[1, 0]) / (4 * r), r, (R[1, 2] + R[2, 1]) / (4 * r)]
    else:
        q = [(R[1, 0] - R[0, 1]) / (4 * r), (R[0, 2] + R[2, 0]) / (4 * r), (R[1, 2] + R[2, 1]) / (4 * r), r]
    q = np.array(q)
    return q / np.linalg.norm(q)


class EllipsoidQuadraticForm(QuadraticFormFeature):
    """The ellipsoid fitted by the quadratic-form criterion of seed 002 §6.1."""

    name = "ellipsoid"
    dim = 3
    n_rotation = 3
    n_params = 9
    min_points = 9
    canonical_shape = {"center": 3, "semi_axes": 3, "axes": 9}
    param_names = ("cx", "cy", "cz", "w1", "w2", "w3", "a1", "a2", "a3")
    param_kinds = ("length",) * 3 + ("angle",) * 3 + ("length",) * 3
    direction_entry = "axes"
    degenerate_sentence = "the points are coplanar, so no ellipsoid is defined"
    not_ellipse_sentence = ("the points' algebraic quadric is not an ellipsoid (a hyperboloid, paraboloid or "
                            "cylinder), so they do not determine an ellipsoid")

    def rotation(self, q, chart, B, order):
        return quaternion_rotation(chart.p0, q[3:6], B, order)

    def naive(self, q, chart, B, order):
        R, dR, d2R = quaternion_rotation(chart.p0, q[3:6], B, order)
        return rotation_chart(q, 3, 3, R, dR, d2R, B, order)

    def canonical(self, q, chart, B):
        R, _, _ = quaternion_rotation(chart.p0, q[3:6], B, 0)
        axes = []
        for m in range(3):
            axes.extend([R[j][m] * chart.signs[m] for j in range(3)])
        return {"center": list(q[:3]), "semi_axes": list(q[6:9]), "axes": axes}

    def canonical_f64(self, q, chart):
        q = np.asarray(q, dtype=float)
        raw = self.canonical(list(q), chart, _F64())
        semi = np.abs(np.array(raw["semi_axes"], float))
        rows = np.array(raw["axes"], float).reshape(3, 3)
        order = np.argsort(-semi, kind="stable")
        return {"center": q[:3].copy(), "semi_axes": semi[order], "axes": rows[order].ravel()}

    def orient(self, params):
        rows = np.array(params["axes"], float).reshape(3, 3).copy()
        for m in range(3):
            if rows[m][np.argmax(np.abs(rows[m]))] < 0:
                rows[m] = -rows[m]
        out = dict(params)
        out["axes"] = rows.ravel()
        return out

    def chart_for(self, params):
        rows = np.array(params["axes"], float).reshape(3, 3)
        signs = [1.0, 1.0, 1.0]
        if np.linalg.det(rows) < 0:
            signs[2] = -1.0
        R = rows.T * np.array(signs)[None, :]
        # the nearest rotation to R (its rows may be rounded): the polar factor
        U, _, Vt = np.linalg.svd(R)
        Rr = U @ Vt
        return RotationChart(None, _integer_quaternion(quaternion_of(Rr)), tuple(signs))

    def from_canonical(self, params, chart):
        rows = np.array(params["axes"], float).reshape(3, 3)
        R = rows.T * np.array(chart.signs)[None, :]
        R0 = np.array(quaternion_rotation(chart.p0, [0.0, 0.0, 0.0], _F64(), 0)[0], float)
        D = R0.T @ R
        U, _, Vt = np.linalg.svd(D)
        qd = quaternion_of(U @ Vt)
        if qd[0] < 0:
            qd = -qd
        omega = qd[1:] / qd[0]
        c = np.asarray(params["center"], float)
        return np.concatenate([c, omega, np.asarray(params["semi_axes"], float)])

    def renormalize(self, q, chart):
        q = np.asarray(q, dtype=float)
        if np.max(np.abs(q[3:6])) > 0.3:
            p = np.array(_qmul(list(chart.p0), [1.0] + list(q[3:6])), float)
            new = RotationChart(None, _integer_quaternion(p / np.linalg.norm(p)), chart.signs)
            return np.concatenate([q[:3], [0.0, 0.0, 0.0], q[6:9]]), new
        return q, chart

    def _params(self, center, semi, V):
        return {"center": np.asarray(center, float), "semi_axes": np.asarray(semi, float),
                "axes": np.asarray(V, float).T.ravel()}

    def result_warnings(self, parameters, bounds, covariance, names):
        return self.near_round_warning(parameters, bounds, covariance, names, "axes")


def _integer_quaternion(p) -> tuple:
    """A float64 unit quaternion scaled by 2⁴⁰ and rounded to integers (see :class:`RotationChart`)."""
    return tuple(int(round(float(x) * (1 << 40))) for x in p)


def _F64():
    from ..numerics.arith import F64
    return F64


FEATURE_QUADRATIC_FORM = EllipsoidQuadraticForm()


class EllipsoidOrthogonal(OrthogonalQuadricMixin, EllipsoidQuadraticForm):
    """The ellipsoid fitted by geometric (orthogonal) distances: :mod:`reference.geometry.quadric_distance`.

    The same parameters, charts and conventions as the quadratic-form ellipsoid; its float64 solution is the start.
    """

    quadratic_form_feature = FEATURE_QUADRATIC_FORM


FEATURE = EllipsoidOrthogonal()
