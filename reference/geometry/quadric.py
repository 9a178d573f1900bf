"""What the ellipse and the ellipsoid share, in any dimension d: the quadratic-form criterion and its starts.

A centred ellipsoid in d dimensions is the set (x − c)ᵀ A (x − c) = 1 with A = R D Rᵀ symmetric positive
definite, R a rotation whose columns are the principal directions and D = diag(1/a_1², …, 1/a_d²) from the
semi-axes.  Seed 002 §6.1 takes as its tractable error the sum of

.. math::
   g_i = (x_i - c)^T A (x_i - c) - 1, \\qquad E = \\sum_i g_i^2 .

**Naive parameters** v = (c_1 … c_d, A_jk for j ≤ k): g is linear in the A_jk and quadratic in c, so
with y = x − c and w_jk = 1 (j = k) or 2 (j < k)

.. math::
   \\partial g/\\partial c_l = -2 (A y)_l,\\quad \\partial g/\\partial A_{jk} = w_{jk} y_j y_k,\\quad
   \\partial^2 g/\\partial c_l\\partial c_r = 2 A_{lr},\\quad
   \\partial^2 g/\\partial c_l\\partial A_{jk} = -w_{jk}(\\delta_{lj} y_k + \\delta_{lk} y_j),

and the A-block of ∇²g is 0; ∇E = 2 Σ g ∇g, ∇²E = 2 Σ ∇g ∇gᵀ + 2 Σ g ∇²g.  The data enter only through
y = x − c, so ∂²φ_i/∂v∂x_i = −∂²φ_i/∂v∂c (seed 000 §2.2) gives the sensitivities.

**Internal parameters** q = (c, rotation angles, a_1 … a_d): :func:`rotation_chart` maps them to v with
M = ∂v/∂q and T = ∂²v/∂q² from the rotation's own first and second derivatives (a plane angle for the
ellipse; a quaternion increment on a fixed rotation for the ellipsoid).  The chart is singular where two
semi-axes are equal (a rotation in their plane leaves A unchanged); the features say so in a warning.

The starting values are the algebraic conic (quadric) fit of seed 002 §6: the smallest right singular vector
of the rows (y_j y_k, y_j, 1), rescaled to (x − c)ᵀ A (x − c) = 1, and the centroid with the principal axes of
the scatter.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import DegenerateDataError
from ..numerics.arith import F64
from .base import CHUNK, Feature

__all__ = ["QuadraticFormFeature", "rotation_chart", "algebraic_quadric", "pairs"]


def pairs(d: int) -> list[tuple[int, int]]:
    """The index pairs (j, k), j ≤ k, of a symmetric d×d matrix, in row order."""
    return [(j, k) for j in range(d) for k in range(j, d)]


def rotation_chart(q, d, nrot, R, dR, d2R, B, order):
    """v = (c, A_jk) from q = (c, r rotation parameters, a_1 … a_d) with M and T.

    ``R`` is the d×d rotation (nested lists of backend numbers), ``dR[s]`` its derivative in rotation
    parameter s (of ``nrot``) and ``d2R[s][t]`` the second derivative; A_jk = Σ_m u_m R_jm R_km with u_m = a_m⁻².
    """
    P = pairs(d)
    a = list(q[d + nrot : d + nrot + d])
    u = [1 / (x * x) for x in a]
    A = [sum((u[m] * R[j][m] * R[k][m] for m in range(1, d)), u[0] * R[j][0] * R[k][0]) for j, k in P]
    v = list(q[:d]) + A
    if order == 0:
        return v, None, None
    p = d + nrot + d
    kv = d + len(P)
    M = B.zeros((kv, p))
    for i in range(d):
        M[i, i] = B.number(1)
    du = [-2 / (x * x * x) for x in a]          # du_m/da_m
    d2u = [6 / (x * x * x * x) for x in a]
    for r, (j, k) in enumerate(P):
        row = d + r
        for s in range(nrot):
            t = None
            for m in range(d):
                term = u[m] * (dR[s][j][m] * R[k][m] + R[j][m] * dR[s][k][m])
                t = term if t is None else t + term
            M[row, d + s] = t
        for m in range(d):
            M[row, d + nrot + m] = R[j][m] * R[k][m] * du[m]
    if order == 1:
        return v, M, None
    T = B.zeros((kv, p, p))
    for r, (j, k) in enumerate(P):
        row = d + r
        for s in range(nrot):
            for t_ in range(s, nrot):
                acc = None
                for m in range(d):
                    term = u[m] * (d2R[s][t_][j][m] * R[k][m] + dR[s][j][m] * dR[t_][k][m]
                                   + dR[t_][j][m] * dR[s][k][m] + R[j][m] * d2R[s][t_][k][m])
                    acc = term if acc is None else acc + term
                T[row, d + s, d + t_] = acc
                T[row, d + t_, d + s] = acc
            for m in range(d):
                x = du[m] * (dR[s][j][m] * R[k][m] + R[j][m] * dR[s][k][m])
                T[row, d + s, d + nrot + m] = x
                T[row, d + nrot + m, d + s] = x
        for m in range(d):
            T[row, d + nrot + m, d + nrot + m] = R[j][m] * R[k][m] * d2u[m]
    return v, M, T


def _columns(v, X, d, B):
    """y_j = x_j − c_j (columns), A as a nested list, and g for rows X."""
    y = [X[:, j] - v[j] for j in range(d)]
    P = pairs(d)
    A = [[None] * d for _ in range(d)]
    for r, (j, k) in enumerate(P):
        A[j][k] = A[k][j] = v[d + r]
    g = None
    for r, (j, k) in enumerate(P):
        t = (v[d + r] * (y[j] * y[k])) * (1 if j == k else 2)
        g = t if g is None else g + t
    return y, A, P, g - 1


def _grad_columns(y, A, P, d):
    """The columns of ∇_v g per point: c first, then the A_jk."""
    cols = []
    for l in range(d):
        s = None
        for j in range(d):
            t = A[l][j] * y[j]
            s = t if s is None else s + t
        cols.append(-2 * s)
    for j, k in P:
        cols.append(y[j] * y[k] * (1 if j == k else 2))
    return cols


class QuadraticFormFeature(Feature):
    """Seed 002 §6.1's criterion Σ[(x − c)ᵀ R D Rᵀ (x − c) − 1]² for an ellipse or ellipsoid of dimension ``dim``."""

    n_extras = 0
    criterion = "quadratic_form"
    residual_text = "algebraic residual (x − c)ᵀ A (x − c) − 1"
    n_rotation: int

    @property
    def k(self) -> int:
        return self.dim + len(pairs(self.dim))

    # -- the objective, summed directly -------------------------------------------------------------
    def point_sums(self, v, X, B, order, pre=None):
        d = self.dim
        y, A, P, g = _columns(v, X, d, B)
        E = (g**2).sum()
        if order == 0:
            return E, None, None
        G = _grad_columns(y, A, P, d)
        kv = len(G)
        grad = B.zeros(kv)
        for r in range(kv):
            grad[r] = 2 * np.dot(g, G[r])
        if order == 1:
            return E, grad, None
        H = B.zeros((kv, kv))
        for r in range(kv):
            for c in range(r, kv):
                H[r, c] = 2 * np.dot(G[r], G[c])
        sg = g.sum()
        sgy = [np.dot(g, y[j]) for j in range(d)]
        for l in range(d):
            for r in range(l, d):
                H[l, r] = H[l, r] + 4 * A[l][r] * sg
        for q_, (j, k) in enumerate(P):
            w = 1 if j == k else 2
            for l in range(d):
                t = None
                if l == j:
                    t = sgy[k]
                if l == k:
                    t = sgy[j] if t is None else t + sgy[j]
                if t is not None:
                    H[l, d + q_] = H[l, d + q_] - 2 * w * t
        for r in range(kv):
            for c in range(r):
                H[r, c] = H[c, r]
        return E, grad, H

    def mixed(self, q, chart, X, B=F64):
        """∂F/∂x_i = Mᵀ ∂(∇_v φ_i)/∂x_i = −Mᵀ ∂²φ_i/∂v∂c (n×p×d)."""
        d = self.dim
        v, M, _ = self.naive(q, chart, B, 1)
        out = []
        for start in range(0, X.shape[0], CHUNK):
            Xc = X[start : start + CHUNK]
            n = Xc.shape[0]
            y, A, P, g = _columns(v, Xc, d, B)
            G = _grad_columns(y, A, P, d)
            kv = len(G)
            H = B.zeros((n, kv, d))      # ∂²φ/∂v∂x = −(2 ∇g ∂g/∂c + 2 g ∂²g/∂v∂c)
            for r in range(kv):
                for l in range(d):
                    H[:, r, l] = -2 * (G[r] * G[l])
            for l in range(d):
                for r in range(d):
                    H[:, r, l] = H[:, r, l] - 4 * A[r][l] * g
            for q_, (j, k) in enumerate(P):
                w = 1 if j == k else 2
                for l in range(d):
                    t = None
                    if l == j:
                        t = y[k]
                    if l == k:
                        t = y[j] if t is None else t + y[j]
                    if t is not None:
                        H[:, d + q_, l] = H[:, d + q_, l] + 2 * w * (g * t)
            out.append(np.einsum("kp,nkd->npd", M, H))
        return np.concatenate(out, axis=0)

    def residuals(self, q, chart, X, B):
        v, _, _ = self.naive(q, chart, B, 0)
        return _columns(v, X, self.dim, B)[3]

    def residual_sigma(self, q, chart, X, B=F64, E=None):
        """σ̂ from the residuals' first-order distances g_i / |∇_x g_i| (Sampson's), √(Σ/(n − p))."""
        dof = X.shape[0] - self.n_params
        if dof <= 0:
            return float("nan")
        qf = np.array([float(x) for x in q])
        Xf = np.array([[float(x) for x in row] for row in X])
        v, _, _ = self.naive(qf, chart, F64, 0)
        y, A, P, g = _columns(v, Xf, self.dim, F64)
        Y = np.column_stack(y)
        grad = 2 * Y @ np.array(A, dtype=float)
        dist = g / np.maximum(np.linalg.norm(grad, axis=1), 1e-300)
        return math.sqrt(float(np.sum(dist**2)) / dof)

    # -- starting values and degenerate data ---------------------------------------------------------
    def check_points(self, X):
        from .common import check_rank, require_points

        require_points(X, self.name, self.min_points)
        check_rank(X, self.dim, self.degenerate_sentence)
        if algebraic_quadric(X) is None:
            raise DegenerateDataError(self.not_ellipse_sentence)

    def initial_estimates(self, X):
        out = []
        alg = algebraic_quadric(X)
        if alg is not None:
            out.append(self._params(*alg))
        m = X.mean(axis=0)
        C = X - m
        w, V = np.linalg.eigh(C.T @ C / X.shape[0])
        semi = np.sqrt(np.maximum(w, 1e-300) * self.dim)[::-1]
        out.append(self._params(m, semi, V[:, ::-1]))
        return out

    def _params(self, center, semi, V) -> dict:
        """Canonical float64 parameters from a centre, semi-axes and the principal directions as columns."""
        raise NotImplementedError

    def explain_failure(self, q, chart, X):
        p = self.canonical_f64(q, chart)
        size = max(float(np.max(np.abs(X))), 1e-300)
        semi = np.atleast_1d(p["semi_axes"])
        if np.min(semi) > 0 and np.max(semi) - np.min(semi) <= 1e-9 * np.max(semi):
            return (f"the semi-axes are equal to {np.max(semi):.3g} within 1e-9 of their length: the points lie "
                    f"on a {'circle' if self.dim == 2 else 'sphere'}, whose axes are undefined (fit a "
                    f"{'circle2d' if self.dim == 2 else 'sphere'} instead)")
        if np.max(semi) > 1e6 * size:
            return (f"a semi-axis grew to {np.max(semi):.3g}, far beyond the data's extent {size:.3g}: "
                    f"the points may lie too close to a line or plane, or to a hyperbola, for a bounded {self.name}")
        return None

    #: a principal direction whose standard uncertainty exceeds this (rad) is called poorly determined by the data
    AXIS_UNCERTAINTY = 0.01
    #: semi-axes closer than this (relative) count as nearly equal
    NEARLY_ROUND = 0.05

    def near_round_warning(self, parameters: dict, bounds: dict, covariance, names, direction: str) -> list[str]:
        """Sentences on what nearly equal semi-axes leave determined.

        Two things can go wrong there.  The data may hardly determine the axes: the minimiser of the exact points
        is still certified, but the covariance gives the direction a standard uncertainty above
        :data:`AXIS_UNCERTAINTY` (the noise turns it freely), so a result's tilt says little.  Or the certificate
        itself may be looser for the axes than for the rest (digits counted as the fit counts them: the centre
        against the larger of its magnitude and the largest semi-axis, the extent's stand-in; the semi-axes
        against their own size; directions against 1).
        """
        out = []
        semi_ = [float(s) for s in parameters["semi_axes"]]
        close_ = min(abs(semi_[i] - semi_[i + 1]) / semi_[i] for i in range(len(semi_) - 1))
        what_ = "the major axis" if self.dim == 2 else "the principal axes"
        if covariance:
            idx = [i for i, n in enumerate(names) if n.startswith(direction + "[")]
            rows = [idx] if self.dim == 2 else [idx[3 * m : 3 * m + 3] for m in range(3)]
            sd = max(math.sqrt(max(sum(covariance[i][i] for i in r), 0.0)) for r in rows)
            if math.isfinite(sd) and sd > self.AXIS_UNCERTAINTY and close_ < self.NEARLY_ROUND:
                out.append(f"the semi-axes differ by only {close_:.2e} of their length, so the data hardly "
                           f"determine {what_}: the covariance gives {'it' if self.dim == 2 else 'them'} a standard "
                           f"uncertainty of {sd:.2g} rad, although the minimiser of these exact points is certified; "
                           f"the centre and semi-axes are determined far better, and a result's tilt says little here")
        semi = [float(s) for s in parameters["semi_axes"]]
        worst_dir = max(float(b) for b in bounds[direction])
        close = min(abs(semi[i] - semi[i + 1]) / semi[i] for i in range(len(semi) - 1))

        def digits(key, scale):
            b = max(float(x) for x in bounds[key])
            return math.floor(math.log10(scale / b)) if b > 0 else 99

        centre_scale = max(max(abs(float(x)) for x in parameters["center"]), semi[0])
        rest = min(digits("center", centre_scale), digits("semi_axes", min(semi)))
        axes_digits = math.floor(-math.log10(worst_dir)) if worst_dir > 0 else 99
        if axes_digits >= rest - 3:
            return out
        what = "the major axis is" if self.dim == 2 else "the principal axes are"
        return out + [f"the semi-axes differ by only {close:.2e} of their length, so {what} poorly determined "
                f"(bound {worst_dir:.1e}, {axes_digits} digits); the centre and semi-axes are certified to "
                f"{rest} significant digits"]


def algebraic_quadric(X: np.ndarray):
    """(centre, semi-axes descending, principal directions as columns) of the algebraic conic/quadric fit, or None.

    The rows (y_j y_k, y_j, 1) of the scaled points are fitted by their smallest right singular vector
    (seed 002 §6's linear step); None when the quadric it gives is not a real ellipse (ellipsoid).
    """
    d = X.shape[1]
    m = X.mean(axis=0)
    s = max(float(np.max(np.abs(X - m))), 1e-300)
    Y = (X - m) / s
    P = pairs(d)
    cols = [Y[:, j] * Y[:, k] for j, k in P] + [Y[:, j] for j in range(d)] + [np.ones(len(Y))]
    D = np.column_stack(cols)
    try:
        _, _, Vt = np.linalg.svd(D, full_matrices=False)
    except np.linalg.LinAlgError:
        return None
    theta = Vt[-1]
    Q = np.zeros((d, d))
    for r, (j, k) in enumerate(P):
        if j == k:
            Q[j, j] = theta[r]
        else:
            Q[j, k] = Q[k, j] = theta[r] / 2
    b = theta[len(P) : len(P) + d]
    f = theta[-1]
    try:
        cen = -np.linalg.solve(2 * Q, b)
    except np.linalg.LinAlgError:
        return None
    kk = cen @ Q @ cen - f
    if not np.isfinite(kk) or kk == 0:
        return None
    A = Q / kk
    w, V = np.linalg.eigh(A)
    if not np.all(w > 0) or not np.all(np.isfinite(cen)):
        return None
    semi = 1 / np.sqrt(w)
    order = np.argsort(-semi)
    return m + s * cen, s * semi[order], V[:, order]
