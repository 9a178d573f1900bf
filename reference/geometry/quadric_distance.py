"""The orthogonal distance to an ellipse or ellipsoid, its foot-point root enclosed in every backend, and its derivatives.

In the principal frame a point y and semi-axes e_j have their nearest point x_j = e_j² y_j/(t + e_j²) on the
ellipse(oid), where t is the root of

.. math::
   G(t) = \\sum_j \\Big(\\frac{e_j y_j}{t + e_j^2}\\Big)^2 - 1

on t > −e_m² (e_m the smallest semi-axis; G is convex and decreasing there), bracketed by
[−e_m² + e_m|y_m|, −e_m² + √(Σ e_j² y_j²)] (Eberly's robust distance algorithm); t > 0 outside, t < 0 inside.
The squared distance is φ = t² Σ y_j²/s_j², s_j = t + e_j².  By the envelope theorem (t is the Lagrange
multiplier of the foot point's constraint) its gradient in w = (y, e) is

.. math::
   φ_{y_j} = 2 t y_j / s_j,\\qquad φ_{e_j} = -2 t e_j y_j^2 / s_j^2,

and, t depending on w through G(t; w) = 0 (∂t/∂w = −G_w/G_t, implicit function theorem), the Hessian is the
direct part minus G_w G_wᵀ/G_t, since ∂φ_w/∂t = G_w:

.. math::
   G_{y_j} = 2 e_j^2 y_j/s_j^2,\\quad G_{e_j} = 2 e_j y_j^2 (t - e_j^2)/s_j^3,\\quad
   G_t = -2 \\sum_j e_j^2 y_j^2 / s_j^3,

   φ_{y_j y_j} = 2t/s_j,\\quad φ_{y_j e_j} = -4 t e_j y_j / s_j^2,\\quad
   φ_{e_j e_j} = -2 t y_j^2/s_j^2 + 8 t e_j^2 y_j^2/s_j^3

(the direct part is diagonal in j).  The root is enclosed per point: in float64 by Newton's method from the
left end of the bracket (monotone for a convex decreasing G); in MPFR/mpmath by Newton from the float64 root;
for Arb, float64 intervals and ``mpmath.iv`` by an approximate root t̃ and a verified bracket
[t̃ − w, t̃ + w] with G > 0 at its left end and G < 0 at its right end over the whole enclosure of (y, e)
(and t̃ − w > −e_m²): there t lies in it for every point of the box, and every formula above is evaluated with
that interval t.  A point whose bracket cannot be verified (on the medial axis, where the nearest point is not
unique) raises ``ArithmeticError``, which the certificate reports as a failure rather than guessing.

References
----------
seed 002 §6 (the ellipse and ellipsoid); D. Eberly, "Distance from a Point to an Ellipse, an Ellipsoid, or a
Hyperellipsoid" (Geometric Tools, 2013): the equation for t, its bracket and the robust root.
"""
from __future__ import annotations

import math

import numpy as np

from ..numerics.arith import ARB, F64, GM, IV, MP

__all__ = ["UnverifiedFoot", "foot_root", "distance_terms"]


class UnverifiedFoot(ArithmeticError):
    """The foot point's root could not be enclosed (a point on the medial axis, or too wide a box)."""


def _root_f64(Y, E):
    """Float64 roots t (n) for float64 columns Y (d lists of n) and semi-axes E (d floats)."""
    Y = [np.abs(np.asarray(y, dtype=float)) for y in Y]
    E = [float(e) for e in E]
    m = int(np.argmin(E))
    em = E[m]
    lo = -em * em + em * Y[m]
    tiny = 1e-300
    lo = np.where(Y[m] > 0, lo, -em * em + tiny + 1e-15 * em * em)
    t = lo.copy()
    for _ in range(200):
        s = [t + e * e for e in E]
        g = sum((e * y / sj) ** 2 for e, y, sj in zip(E, Y, s)) - 1
        dg = -2 * sum((e * y) ** 2 / sj**3 for e, y, sj in zip(E, Y, s))
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(dg != 0, -g / dg, 0.0)
        step = np.where(np.isfinite(step), step, 0.0)
        t = t + step
        if np.all(np.abs(step) <= 1e-16 * (np.abs(t) + em * em)):
            break
    return t


def _G(Y, E, t):
    return sum((e * y / (t + e * e)) ** 2 for e, y in zip(E, Y)) - 1


def _Gt(Y, E, t):
    return -2 * sum((e * y) ** 2 / (t + e * e) ** 3 for e, y in zip(E, Y))


def _kind(B):
    if B is F64:
        return "f64"
    if B is MP or B is GM:
        return "ext"
    if B is ARB:
        return "arb"
    if B is IV:
        return "iv"
    if getattr(B, "name", "") == "fiv":
        return "fiv"
    raise TypeError(f"no foot-point root for the backend {getattr(B, 'name', B)!r}")


def foot_root(Y, E, B):
    """The root t per point (an n-array of backend B) for principal-frame columns Y and semi-axes E."""
    kind = _kind(B)
    if kind == "f64":
        return _root_f64(Y, E)
    if kind == "ext":
        t = _root_f64([[float(x) for x in y] for y in Y], [float(e) for e in E])
        t = np.array([B.number(float(x)) for x in t], dtype=object)
        for _ in range(8):
            t = t - _G(Y, E, t) / _Gt(Y, E, t)
        return t
    if kind == "fiv":
        return _bracket_fiv(Y, E, B)
    if kind == "arb":
        return _bracket_arb(Y, E)
    return _bracket_iv(Y, E)


def _bracket_fiv(Y, E, B):
    from ..numerics.fastiv import FIV

    Ym = [(y.lo + y.hi) / 2 for y in Y]
    Em = [float((e.lo + e.hi) / 2) for e in E]
    t = _root_f64(Ym, Em)
    widths = sum(np.abs(y.hi - y.lo) for y in Y) + sum(float(e.hi - e.lo) for e in E)
    scale = np.abs(t) + max(Em) ** 2
    w = 4e-16 * scale + 4 * widths * (np.abs(t) / np.maximum(sum(np.abs(y) for y in Ym), 1e-300) + max(Em))
    ok = np.zeros(t.shape, dtype=bool)
    lo_t, hi_t = t.copy(), t.copy()
    for _ in range(30):
        lo_c, hi_c = t - w, t + w
        tl, th = FIV(lo_c), FIV(hi_c)
        pos = [(tl + e * e).lo for e in E]
        good_l = np.all([p > 0 for p in pos], axis=0) & (_G(Y, E, tl).lo > 0)
        good_h = _G(Y, E, th).hi < 0
        now = good_l & good_h & ~ok
        lo_t = np.where(now, lo_c, lo_t)
        hi_t = np.where(now, hi_c, hi_t)
        ok = ok | now
        if np.all(ok):
            return FIV(lo_t, hi_t)
        w = np.where(ok, w, w * 8)
    raise UnverifiedFoot("a foot point's root could not be enclosed over the box")


def _bracket_arb(Y, E):
    import flint

    n = len(Y[0])
    prec = flint.ctx.prec
    Em = [e.mid() for e in E]
    t64 = _root_f64([[float(x.mid()) for x in y] for y in Y], [float(e) for e in Em])
    out = np.empty(n, dtype=object)
    for i in range(n):
        yi = [y[i] for y in Y]
        ym = [x.mid() for x in yi]
        t = flint.arb(float(t64[i]))
        for _ in range(9):
            t = (t - _G(ym, Em, t) / _Gt(ym, Em, t)).mid()
        w = flint.arb(2) ** (-(prec - 24)) * (abs(t) + max(abs(e) for e in Em) ** 2 + 1)
        for _ in range(20):
            tl, th = t - w, t + w
            if all((tl + e * e) > 0 for e in E) and _G(yi, E, tl) > 0 and _G(yi, E, th) < 0:
                out[i] = tl.union(th)
                break
            w = w * 16
        else:
            raise UnverifiedFoot("a foot point's root could not be enclosed in Arb")
    return out


def _bracket_iv(Y, E):
    from mpmath import iv, mp

    n = len(Y[0])
    with mp.workprec(iv.prec):
        Em = [mp.mpf(e.mid) for e in E]
        t64 = _root_f64([[float(x.mid) for x in y] for y in Y], [float(e) for e in Em])
        out = np.empty(n, dtype=object)
        for i in range(n):
            yi = [y[i] for y in Y]
            ym = [mp.mpf(x.mid) for x in yi]
            t = mp.mpf(float(t64[i]))
            for _ in range(9):
                t = t - _G(ym, Em, t) / _Gt(ym, Em, t)
            width = sum(mp.mpf(x.delta) for x in yi) + sum(mp.mpf(e.delta) for e in E)
            w = (mp.mpf(2) ** (-(iv.prec - 24)) + 4 * width) * (abs(t) + max(Em) ** 2 + 1)
            for _ in range(30):
                tl, th = iv.mpf(t - w), iv.mpf(t + w)
                if all((tl + e * e).a > 0 for e in E) and _G(yi, E, tl).a > 0 and _G(yi, E, th).b < 0:
                    out[i] = iv.mpf([(t - w), (t + w)])
                    break
                w = w * 8
            else:
                raise UnverifiedFoot("a foot point's root could not be enclosed in mpmath.iv")
    return out


def distance_terms(Y, E, B, order):
    """φ = d² per point, and for order ≥ 1 its gradient in w = (y, e), for order 2 its Hessian (nested lists).

    Returns (t, φ, D, H): D a list of 2d columns, H a 2d×2d nested list of columns (None below the order).
    """
    d = len(E)
    t = foot_root(Y, E, B)
    s = [t + e * e for e in E]
    ys2 = [y**2 for y in Y]
    phi = t**2 * sum(y2 / sj**2 for y2, sj in zip(ys2, s))
    if order == 0:
        return t, phi, None, None
    D = [2 * t * y / sj for y, sj in zip(Y, s)] + [-2 * t * e * y2 / sj**2 for e, y2, sj in zip(E, ys2, s)]
    if order == 1:
        return t, phi, D, None
    Gw = [2 * e * e * y / sj**2 for e, y, sj in zip(E, Y, s)] + \
         [2 * e * y2 * (t - e * e) / sj**3 for e, y2, sj in zip(E, ys2, s)]
    Gt = -2 * sum(e * e * y2 / sj**3 for e, y2, sj in zip(E, ys2, s))
    k = 2 * d
    H = [[None] * k for _ in range(k)]
    for a in range(k):
        Ga = Gw[a] / Gt
        for b in range(a, k):
            H[a][b] = -(Ga * Gw[b])
    for j in range(d):
        H[j][j] = H[j][j] + 2 * t / s[j]
        H[j][d + j] = H[j][d + j] - 4 * t * E[j] * Y[j] / s[j] ** 2
        H[d + j][d + j] = H[d + j][d + j] - 2 * t * ys2[j] / s[j] ** 2 + 8 * t * E[j] ** 2 * ys2[j] / s[j] ** 3
    for a in range(k):
        for b in range(a):
            H[a][b] = H[b][a]
    return t, phi, D, H


class OrthogonalQuadricMixin:
    """Σ d_i² for an ellipse or ellipsoid: the chain rule from w = (y, e) to q = (c, rotation, semi-axes).

    y = Rᵀ(x − c), so ∂y_j/∂c_k = −R_kj, ∂y_j/∂θ_s = Σ_k R'_s,kj u_k, ∂²y_j/∂c_k∂θ_s = −R'_s,kj,
    ∂²y_j/∂θ_s∂θ_t = Σ_k R''_st,kj u_k (u = x − c); the semi-axes are parameters themselves.  Then
    ∇E = Σ J_wᵀ ∇_w φ and ∇²E = Σ J_wᵀ ∇²_w φ J_w + Σ_j φ_{y_j} ∇²y_j; for the sensitivities
    ∂(∇_q φ)/∂x_k = J_wᵀ ∇²_w φ (R_k·, 0) + Σ_j φ_{y_j} ∂²y_j/∂q∂x_k.
    """

    criterion = "orthogonal"
    residual_text = "signed orthogonal distance (positive outside)"

    def _frame(self, q, chart, X, B, order):
        d, nr = self.dim, self.n_rotation
        R, dR, d2R = self.rotation(q, chart, B, order)
        c = q[:d]
        E = list(q[d + nr : d + nr + d])
        u = [X[:, k] - c[k] for k in range(d)]
        Y = []
        for j in range(d):
            acc = None
            for k in range(d):
                t = R[k][j] * u[k]
                acc = t if acc is None else acc + t
            Y.append(acc)
        return R, dR, d2R, u, Y, E

    def _jw(self, R, dR, u, B):
        """J_w per w-row: a list over q of columns (n-arrays) or scalars, None for an exact 0."""
        d, nr = self.dim, self.n_rotation
        p = d + nr + d
        J = []
        for j in range(d):
            row = [None] * p
            for k in range(d):
                row[k] = -R[k][j]
            for s in range(nr):
                acc = None
                for k in range(d):
                    t = dR[s][k][j] * u[k]
                    acc = t if acc is None else acc + t
                row[d + s] = acc
            J.append(row)
        for j in range(d):
            row = [None] * p
            row[d + nr + j] = 1
            J.append(row)
        return J

    def objective(self, q, chart, X, B, order=2):
        from .base import CHUNK

        d, nr = self.dim, self.n_rotation
        p = d + nr + d
        E_tot = B.number(0)
        g = B.zeros(p) if order >= 1 else None
        Hq = B.zeros((p, p)) if order >= 2 else None
        for start in range(0, X.shape[0], CHUNK):
            Xc = X[start : start + CHUNK]
            R, dR, d2R, u, Y, E = self._frame(q, chart, Xc, B, order)
            _, phi, D, H = distance_terms(Y, E, B, order)
            E_tot = E_tot + phi.sum()
            if order == 0:
                continue
            J = self._jw(R, dR, u, B)
            k = 2 * d
            for r in range(p):
                acc = None
                for a in range(k):
                    if J[a][r] is None:
                        continue
                    t = D[a] * J[a][r]
                    acc = t if acc is None else acc + t
                if acc is not None:
                    g[r] = g[r] + acc.sum()
            if order == 1:
                continue
            # K = ∇²_w φ J_w, then Jᵀ K, summed over the points
            K = [[None] * p for _ in range(k)]
            for a in range(k):
                for r in range(p):
                    acc = None
                    for b in range(k):
                        if J[b][r] is None:
                            continue
                        t = H[a][b] * J[b][r]
                        acc = t if acc is None else acc + t
                    K[a][r] = acc
            for r in range(p):
                for s in range(r, p):
                    acc = None
                    for a in range(k):
                        if J[a][r] is None or K[a][s] is None:
                            continue
                        t = J[a][r] * K[a][s]
                        acc = t if acc is None else acc + t
                    # Σ_j φ_{y_j} ∂²y_j/∂q_r∂q_s
                    extra = None
                    rr, ss = sorted((r, s))
                    if rr < d and d <= ss < d + nr:
                        for j in range(d):
                            t = D[j] * (-dR[ss - d][rr][j])
                            extra = t if extra is None else extra + t
                    elif d <= rr < d + nr and d <= ss < d + nr:
                        for j in range(d):
                            for kk in range(d):
                                t = D[j] * (d2R[rr - d][ss - d][kk][j] * u[kk])
                                extra = t if extra is None else extra + t
                    if extra is not None:
                        acc = extra if acc is None else acc + extra
                    if acc is not None:
                        v = acc.sum() if getattr(acc, "ndim", 0) > 0 else acc * Xc.shape[0]
                        Hq[r, s] = Hq[r, s] + v
        if order == 0:
            return E_tot, None, None
        if order == 1:
            return E_tot, g, None
        for r in range(p):
            for s in range(r):
                Hq[r, s] = Hq[s, r]
        return E_tot, g, Hq

    def system(self, q, chart, X, B, order=2):
        return self.objective(q, chart, X, B, order)

    def mixed(self, q, chart, X, B=F64):
        from .base import CHUNK

        d, nr = self.dim, self.n_rotation
        p = d + nr + d
        out = []
        for start in range(0, X.shape[0], CHUNK):
            Xc = X[start : start + CHUNK]
            n = Xc.shape[0]
            R, dR, d2R, u, Y, E = self._frame(q, chart, Xc, B, 1)
            _, _, D, H = distance_terms(Y, E, B, 2)
            J = self._jw(R, dR, u, B)
            M = B.zeros((n, p, d))
            for kx in range(d):
                # ∇²_w φ · ∂w/∂x_k: only the y-rows move, ∂y_b/∂x_k = R_kb
                Hx = []
                for a in range(2 * d):
                    acc = None
                    for b in range(d):
                        t = H[a][b] * R[kx][b]
                        acc = t if acc is None else acc + t
                    Hx.append(acc)
                for r in range(p):
                    acc = None
                    for a in range(2 * d):
                        if J[a][r] is None:
                            continue
                        t = J[a][r] * Hx[a]
                        acc = t if acc is None else acc + t
                    if d <= r < d + nr:
                        for j in range(d):
                            t = D[j] * dR[r - d][kx][j]
                            acc = t if acc is None else acc + t
                    M[:, r, kx] = acc
            out.append(M)
        return np.concatenate(out, axis=0)

    def residuals(self, q, chart, X, B):
        R, dR, d2R, u, Y, E = self._frame(q, chart, X, B, 0)
        t, phi, _, _ = distance_terms(Y, E, B, 0)
        root = B.sqrt(phi)
        if B is F64:
            return np.where(t >= 0, root, -root)
        return np.array([r if tt >= 0 else -r for r, tt in zip(root, t)], dtype=object)

    def residual_sigma(self, q, chart, X, B=F64, E=None):
        from .base import Feature

        return Feature.residual_sigma(self, q, chart, X, B, E)

    def initial_estimates(self, X):
        """The quadratic-form fit (seed 002 §6.1) solved in float64, and that criterion's own starts."""
        from ..fitting.solver import solve_from, subsample

        qf = self.quadratic_form_feature
        starts = qf.initial_estimates(X)
        out = list(starts)
        size = max(float(np.max(np.abs(X))), 1e-300)
        Xs = subsample(X)
        sols = [solve_from(qf, X, s, size, Xs) for s in starts]
        sols = [s for s in sols if np.isfinite(s.objective)]
        if sols:
            best = min(sols, key=lambda s: s.objective)
            out.insert(0, qf.orient(qf.canonical_f64(best.q, best.chart)))
        return out
