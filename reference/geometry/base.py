"""Machinery shared by every feature: naive parameters, the chain rule, sums.

A feature is described in three layers.

1. **Internal parameters** ``q``: minimal and free of singularities (Hopp's
   angles and in-plane location for axes, seed 001).  The solver works on q.
2. **Naive parameters** ``v = m(q)``: the point ``a`` (axis point, centre or
   plane point), the unit direction or normal ``n`` (for features that have
   one), then the feature's extras (radii, angles).  ``m`` and its first and
   second derivatives ``M = ∂v/∂q`` and ``T = ∂²v/∂q²`` depend only on q.
3. **Per-point objective terms** ``φ_i(v) = d_i²``, the squared orthogonal
   distance, written through two building blocks with simple derivatives:

   .. math::
      h_i = (x_i - a)\\cdot n, \\qquad P_i = \\lVert x_i - a \\rVert^2 - h_i^2

   (for features without a direction, ``P_i = ‖x_i − a‖²``).  A feature
   supplies only the scalar function ``φ = F(h, P, extras)`` with its partial
   derivatives up to second order.

The gradient and Hessian of :math:`E(q) = \\sum_i φ_i(m(q))` follow by the
chain rule,

.. math::
   \\nabla_q E = M^T \\sum_i \\nabla_v φ_i, \\qquad
   \\nabla_q^2 E = M^T \\Big(\\sum_i \\nabla_v^2 φ_i\\Big) M
                 + \\sum_k \\Big(\\sum_i \\partial φ_i/\\partial v_k\\Big) T_k .

Because the data enter only through ``x_i − a``, the mixed derivatives needed
for sensitivities are ``∂²φ_i/∂v∂x_i = −∂²φ_i/∂v∂a`` (seed 000 §2.2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..numerics.arith import F64
from ..errors import InputError

__all__ = ["Partials", "Feature", "Chart", "CHUNK"]

CHUNK = 4096
#: backends (by name) whose sums may be taken in any order, because their results are enclosures, and
#: which pay per element operation (Arb balls in object arrays): :meth:`Feature.point_sums` takes the
#: gradient by moments in them (the double-double balls are enclosures too, but vectorised: no gain there)
ENCLOSING_BACKENDS = ("arb",)


@dataclass
class Partials:
    """Partial derivatives of φ = F(h, P, e) for every point (None = identically 0)."""

    value: Any
    h: Any = None
    P: Any = None
    hh: Any = None
    hP: Any = None
    PP: Any = None
    e: list = field(default_factory=list)        # ∂F/∂e_j
    he: list = field(default_factory=list)       # ∂²F/∂h∂e_j
    Pe: list = field(default_factory=list)       # ∂²F/∂P∂e_j
    ee: list = field(default_factory=list)       # ∂²F/∂e_j∂e_k (nested lists)


@dataclass(frozen=True)
class Chart:
    """The fixed part of a parameterisation: the axis mode (or None)."""

    mode: str | None = None


def axis_names(n: int) -> tuple:
    """The names of n data coordinates: x, y, z up to 3, x1 … xn from 4 on (the n-D features, issue 15)."""
    return ("x", "y", "z")[:n] if n <= 3 else tuple(f"x{i + 1}" for i in range(n))


def _z(x):
    return x is not None


class Feature:
    """Base class of every feature module in :mod:`reference.geometry`."""

    name: ClassVar[str]
    dim: ClassVar[int] = 3
    has_direction: ClassVar[bool] = False
    n_extras: ClassVar[int] = 0
    n_params: ClassVar[int]
    min_points: ClassVar[int]
    criteria: ClassVar[tuple[str, ...]] = ("orthogonal",)
    # canonical parameter name -> length (0 for a scalar)
    canonical_shape: ClassVar[dict[str, int]]
    param_names: ClassVar[tuple[str, ...]]
    # "angle" or "length", one per internal parameter (sets step scales)
    param_kinds: ClassVar[tuple[str, ...]]
    # canonical entries that are positions (shifted back by the frame origin)
    position_entries: ClassVar[tuple[str, ...]] = ("center", "point")
    direction_entry: ClassVar[str | None] = None
    # independent directions in which a point can leave the feature: 1 for
    # surfaces and plane curves, 2 for space curves (line3d, circle3d), whose
    # squared distance gathers two noise components per point
    codimension: ClassVar[int] = 1
    # False when the data's own frame carries meaning (a scanner at the origin),
    # so that the fit must not shift the points to their centroid
    centred: ClassVar[bool] = True
    # indices of the data coordinates that carry the stated noise (None: all)
    noise_coordinates: ClassVar[tuple[int, ...] | None] = None
    # True when the feature's formulas use only the backend's arithmetic (no
    # direct mpmath calls; a comparison of backend values only where it is
    # decided for every backend, raising an ArithmeticError where an enclosure
    # cannot decide it, as the directional sphere's branches do), so that the
    # fit may polish in MPFR and certify in Arb and float64 interval arrays
    # (reference.fitting.certify); False keeps mpmath throughout
    fast_intervals: ClassVar[bool] = True
    # True when the covariance's sums over the points may first be tried in double-double balls
    # (reference.numerics.ddball; reference.fitting.sensitivity falls back to MPFR when they cannot
    # decide a printed digit); False for a feature whose per-point formulas the balls evaluate slowly
    ball_covariance: ClassVar[bool] = True

    # -- to be provided by each feature -------------------------------------
    def F(self, h, P, ext, B, order: int) -> Partials:
        raise NotImplementedError

    def naive(self, q, chart: Chart, B, order: int):
        """Return v (k), M (k×p) and T (k×p×p) (M, T None below that order)."""
        raise NotImplementedError

    def canonical(self, q, chart: Chart, B) -> dict:
        """Canonical parameters (centred frame) as backend scalars or lists."""
        raise NotImplementedError

    def from_canonical(self, params: dict, chart: Chart) -> np.ndarray:
        """Internal float64 q for canonical float64 parameters (centred frame)."""
        raise NotImplementedError

    def chart_for(self, params: dict) -> Chart:
        return Chart(None)

    def renormalize(self, q, chart: Chart):
        """Return (q, chart), switching the axis mode when Hopp's rule says so."""
        return q, chart

    def initial_estimates(self, X: np.ndarray) -> list[dict]:
        """Float64 canonical starting values for centred float64 points."""
        raise NotImplementedError

    def check_points(self, X: np.ndarray) -> None:
        """Raise DegenerateDataError if the points cannot determine the feature."""


    def with_known(self, **known) -> "Feature":
        """The same fit with some canonical parameters held at known values."""
        name = sorted(known)[0]
        raise InputError(f"a known {name} is not supported for this {self.name} fit")

    def explain_failure(self, q, chart: Chart, X) -> str | None:
        """A sentence on why a fit near float64 ``q`` could not be certified, if the feature knows one."""
        return None

    def result_warnings(self, parameters: dict, bounds: dict, covariance, names) -> list[str]:
        """Sentences on what a published result means beyond its digits (none by default; the ellipse's near-circular case).

        ``covariance`` is the published canonical covariance (nested lists), ``names`` its rows' entries.
        """
        return []

    def known_parameters(self) -> dict:
        """Canonical entries held at known values, as decimal strings (none by default)."""
        return {}

    def residual_sigma(self, q, chart: Chart, X, B=F64, E=None):
        """Noise standard deviation estimated from the residuals, √(E/(k n − p)), k the codimension.

        ``q`` and ``X`` are numbers of backend ``B``; ``E``, when given, is the
        objective at the minimiser already evaluated (the fit's, at its working
        precision); the result is a float.
        """
        dof = self.codimension * X.shape[0] - self.n_params
        if dof <= 0:
            return float("nan")
        if E is None:
            E, _, _ = self.system(q if B is not F64 else np.asarray(q, float), chart, X, B, 0)
        # a sum that cancels (line3d's P = |x−a|² − h²) can round below 0 on exact data
        return math.sqrt(max(float(E), 0.0) / dof)

    # -- generic machinery -----------------------------------------------------
    def canonical_f64(self, q, chart: Chart) -> dict:
        out = {}
        for k, v in self.canonical(list(np.asarray(q, dtype=float)), chart, F64).items():
            out[k] = np.array(v, dtype=float) if isinstance(v, list) else float(v)
        return out

    def orient(self, params: dict) -> dict:
        """The conventional sign of a free direction: largest component positive."""
        key = self.direction_entry
        if key is None:
            return params
        d = np.asarray(params[key], dtype=float)
        if d[np.argmax(np.abs(d))] < 0:
            params = dict(params)
            params[key] = -d
        return params

    def comparable(self, q, chart: Chart) -> np.ndarray:
        """A flat vector that is the same for the same geometry (for telling minima apart)."""
        p = self.orient(self.canonical_f64(q, chart))
        return np.concatenate([np.atleast_1d(np.asarray(p[k], dtype=float)) for k in self.canonical_shape])

    def scales(self, q, size: float) -> list[float]:
        return [1.0 if kind == "angle" else size for kind in self.param_kinds]

    def solve_float(self, X, q0, chart: Chart, scales):
        from ..fitting.solver import solve_float

        return solve_float(self, X, q0, chart, scales)

    def perturb(self, params: dict, rng, size: float) -> dict:
        """A nearby starting value, for the extra starts on ill-conditioned data."""
        out = {}
        for k, v in params.items():
            if k == self.direction_entry:
                d = np.asarray(v, float) + 0.15 * rng.standard_normal(len(v))
                out[k] = d / np.linalg.norm(d)
            elif isinstance(v, np.ndarray):
                out[k] = v + 0.05 * size * rng.standard_normal(len(v))
            elif k == "apex_angle_deg":
                out[k] = float(np.clip(v * (1 + 0.1 * rng.standard_normal()), 0.5, 170))
            else:
                out[k] = abs(v * (1 + 0.1 * rng.standard_normal()))
        return out

    @property
    def k(self) -> int:
        return self.dim * (2 if self.has_direction else 1) + self.n_extras

    def blocks(self, v, X, B):
        """The building blocks at naive v: n, u = x − a, h = u·n, P, and the extras.

        Without a direction, h is None and P = ‖u‖².
        """
        d = self.dim
        u = X - np.array(v[:d], dtype=B.dtype)
        if self.has_direction:
            nv = np.array(v[d : 2 * d], dtype=B.dtype)
            h = u @ nv
            P = (u**2).sum(axis=1) - h**2
        else:
            nv = h = None
            P = (u**2).sum(axis=1)
        return nv, u, h, P, list(v[self.k - self.n_extras :])

    def point_terms(self, v, X, B, order: int = 2):
        """Per-point φ_i, ∇_v φ_i (n×k) and ∇²_v φ_i (n×k×k) for rows X."""
        d = self.dim
        k = self.k
        n_pts = X.shape[0]
        nv, u, h, P, ext = self.blocks(v, X, B)
        pt = self.F(h, P, ext, B, order)
        if order == 0:
            return pt.value, None, None
        off = k - self.n_extras
        # gradients of the building blocks
        Gh = GP = None
        if self.has_direction:
            Gh = B.zeros((n_pts, k))
            Gh[:, :d] = -nv
            Gh[:, d : 2 * d] = u
            w = u - h[:, None] * nv
            GP = B.zeros((n_pts, k))
            GP[:, :d] = -2 * w
            GP[:, d : 2 * d] = -2 * h[:, None] * u
        else:
            GP = B.zeros((n_pts, k))
            GP[:, :d] = -2 * u
        g = B.zeros((n_pts, k))
        if _z(pt.h):
            g = g + _col(pt.h, n_pts, B) * Gh
        if _z(pt.P):
            g = g + _col(pt.P, n_pts, B) * GP
        for j, fe in enumerate(pt.e):
            if _z(fe):
                g[:, off + j] = g[:, off + j] + fe
        if order == 1:
            return pt.value, g, None
        H = B.zeros((n_pts, k, k))

        def outer(wt, A, C):
            return _col(wt, n_pts, B)[:, :, None] * A[:, :, None] * C[:, None, :]

        if _z(pt.hh):
            H = H + outer(pt.hh, Gh, Gh)
        if _z(pt.PP):
            H = H + outer(pt.PP, GP, GP)
        if _z(pt.hP):
            t = outer(pt.hP, Gh, GP)
            H = H + t + t.transpose(0, 2, 1)
        I = np.eye(d, dtype=int)
        if _z(pt.h):
            fh = _col(pt.h, n_pts, B)[:, 0]
            for i in range(d):
                H[:, i, d + i] = H[:, i, d + i] - fh
                H[:, d + i, i] = H[:, d + i, i] - fh
        if _z(pt.P):
            fP = _col(pt.P, n_pts, B)[:, 0]
            if self.has_direction:
                aa = 2 * (I - np.outer(nv, nv))
                H[:, :d, :d] = H[:, :d, :d] + fP[:, None, None] * aa
                an = 2 * nv[None, :, None] * u[:, None, :] + 2 * h[:, None, None] * I
                an = fP[:, None, None] * an
                H[:, :d, d : 2 * d] = H[:, :d, d : 2 * d] + an
                H[:, d : 2 * d, :d] = H[:, d : 2 * d, :d] + an.transpose(0, 2, 1)
                nn = -2 * u[:, :, None] * u[:, None, :]
                H[:, d : 2 * d, d : 2 * d] = H[:, d : 2 * d, d : 2 * d] + fP[:, None, None] * nn
            else:
                H[:, :d, :d] = H[:, :d, :d] + fP[:, None, None] * (2 * I)
        for j in range(self.n_extras):
            col = B.zeros((n_pts, k))
            if j < len(pt.he) and _z(pt.he[j]):
                col = col + _col(pt.he[j], n_pts, B) * Gh
            if j < len(pt.Pe) and _z(pt.Pe[j]):
                col = col + _col(pt.Pe[j], n_pts, B) * GP
            H[:, :, off + j] = H[:, :, off + j] + col
            H[:, off + j, :] = H[:, off + j, :] + col   # col is 0 on the extras
            for m in range(self.n_extras):
                if j < len(pt.ee) and _z(pt.ee[j][m]):
                    H[:, off + j, off + m] = H[:, off + j, off + m] + pt.ee[j][m]
        return pt.value, g, H

    def terms(self, v, X, B, order: int = 2):
        """(n, u, h, P, extras, partials of F) at naive v for rows X: what point_sums and point_mixed share."""
        nv, u, h, P, ext = self.blocks(v, X, B)
        return nv, u, h, P, ext, self.F(h, P, ext, B, order)

    def point_sums(self, v, X, B, order: int = 2, pre=None):
        """Σ_i φ_i, Σ_i ∇_v φ_i (k) and Σ_i ∇²_v φ_i (k×k) for rows X, without per-point Hessians.

        The same sums as :meth:`point_terms` followed by a sum over points, in
        an order that costs O(n k) operations plus one dot product of length n
        per entry of the upper triangle, instead of O(n k²) temporaries:

        .. math::
           \\sum_i w_i A_i C_i^T = (w \\odot A)^T C, \\qquad
           \\sum_i φ_{P,i}\\,∂^2 P_i/∂a^2 = 2 (I - n n^T) \\sum_i φ_{P,i}, \\;\\ldots

        The Hessians of h and P in (a, n) are those written out in
        :meth:`point_terms` (the block structure of seed 001, Appendix).
        ``pre``, when given, is :meth:`terms` at (v, X, B, order) already evaluated.
        """
        d = self.dim
        k = self.k
        off = k - self.n_extras
        n_pts = X.shape[0]
        nv, u, h, P, ext, pt = self.terms(v, X, B, order) if pre is None else pre
        E = pt.value.sum() if _is_array(pt.value) else pt.value * n_pts
        if order == 0:
            return E, None, None

        def wsum(w):
            return w.sum() if _is_array(w) else w * n_pts

        def wcol(w):
            return w[:, None] if _is_array(w) else w

        if order == 1 and self.has_direction and getattr(B, "name", None) in ENCLOSING_BACKENDS:
            return E, self._gradient_by_moments(nv, u, h, pt, off, B, wsum), None
        Gh, GP = self._block_gradients(nv, u, h, n_pts, off, B)
        g = B.zeros(k)
        if _z(pt.h):
            g[:off] = g[:off] + _dot_cols(pt.h, Gh, B)
        if _z(pt.P):
            g[:off] = g[:off] + _dot_cols(pt.P, GP, B)
        for j, fe in enumerate(pt.e):
            if _z(fe):
                g[off + j] = g[off + j] + wsum(fe)
        if order == 1:
            return E, g, None

        H = B.zeros((k, k))
        # Σ w A Aᵀ-type terms, upper triangle of the first `off` rows/columns
        pairs = []
        if _z(pt.hh):
            pairs.append((wcol(pt.hh) * Gh, Gh))
        if _z(pt.PP):
            pairs.append((wcol(pt.PP) * GP, GP))
        if _z(pt.hP):
            wG = wcol(pt.hP) * Gh
            pairs.append((wG, GP))
            pairs.append((GP, wG))
        fused = getattr(B, "pair_sums", None)
        if fused is not None and pairs:
            # a backend whose sums need no fixed order (balls): the upper triangle in a few array products,
            # the φ_hP pair once for both of its terms
            sym = pairs[:-2] if _z(pt.hP) else pairs
            cross = pairs[-2:-1] if _z(pt.hP) else []
            got = fused(sym, cross, off)
            for i, (r, c) in enumerate(zip(*np.triu_indices(off))):
                H[r, c] = got[i]
        else:
            for r in range(off):
                for c in range(r, off):
                    acc = None
                    for A, C in pairs:
                        t = np.dot(A[:, r], C[:, c])
                        acc = t if acc is None else acc + t
                    if acc is not None:
                        H[r, c] = acc
        # second derivatives of h and P themselves, weighted by φ_h and φ_P
        I = np.eye(d, dtype=int)
        if _z(pt.h):
            sh = wsum(pt.h)
            for i in range(d):
                H[i, d + i] = H[i, d + i] - sh
        if _z(pt.P):
            sP = wsum(pt.P)
            if self.has_direction:
                aa = 2 * sP * (I - np.outer(nv, nv))
                wu = wcol(pt.P) * u
                su = wu.sum(axis=0)                 # Σ φ_P u
                sPh = np.dot(wcol(pt.P)[:, 0], h) if _is_array(pt.P) else pt.P * h.sum()
                an = 2 * np.outer(nv, su) + 2 * sPh * I
                for r in range(d):
                    for c in range(r, d):
                        H[r, c] = H[r, c] + aa[r, c]
                        H[d + r, d + c] = H[d + r, d + c] - 2 * np.dot(wu[:, r], u[:, c])
                    for c in range(d):
                        H[r, d + c] = H[r, d + c] + an[r, c]
            else:
                for i in range(d):
                    H[i, i] = H[i, i] + 2 * sP
        # extras: mixed columns and their own block
        for j in range(self.n_extras):
            col = None
            if j < len(pt.he) and _z(pt.he[j]):
                col = _dot_cols(pt.he[j], Gh, B)
            if j < len(pt.Pe) and _z(pt.Pe[j]):
                t = _dot_cols(pt.Pe[j], GP, B)
                col = t if col is None else col + t
            if col is not None:
                for r in range(off):
                    H[r, off + j] = H[r, off + j] + col[r]
            for m in range(j, self.n_extras):
                if j < len(pt.ee) and _z(pt.ee[j][m]):
                    H[off + j, off + m] = H[off + j, off + m] + wsum(pt.ee[j][m])
        for r in range(k):
            for c in range(r):
                H[r, c] = H[c, r]
        return E, g, H

    def objective(self, q, chart: Chart, X, B, order: int = 2):
        """E(q), ∇E and ∇²E (None below ``order``) for centred points X."""
        v, M, T = self.naive(q, chart, B, order)
        E = B.number(0)
        gv = B.zeros(self.k) if order >= 1 else None
        hv = B.zeros((self.k, self.k)) if order >= 2 else None
        # a feature that writes its own per-point terms is summed through them
        summed = type(self).point_terms is Feature.point_terms
        for start in range(0, X.shape[0], CHUNK):
            if summed:
                phi, g, H = self.point_sums(v, X[start : start + CHUNK], B, order)
            else:
                phi, g, H = self.point_terms(v, X[start : start + CHUNK], B, order)
                phi = phi.sum()
                g = g.sum(axis=0) if g is not None else None
                H = H.sum(axis=0) if H is not None else None
            E = E + phi
            if order >= 1:
                gv = gv + g
            if order >= 2:
                hv = hv + H
        if order == 0:
            return E, None, None
        grad = M.T @ gv
        if order == 1:
            return E, grad, None
        hess = M.T @ hv @ M + np.tensordot(gv, T, axes=(0, 0))
        return E, grad, hess

    def system(self, q, chart: Chart, X, B, order: int = 2):
        """(E, F, J): the equations F(q) = 0 that define the fit and their Jacobian.

        For a least-squares criterion F = ∇E and J = ∇²E; criteria defined in
        stages (the projected 3D circle) override this.
        """
        return self.objective(q, chart, X, B, order)

    def accepts(self, E_new, E_old) -> bool:
        """Whether a polishing step may be taken (the objective did not rise)."""
        from mpmath import mp

        return E_new <= E_old * (1 + 1000 * mp.eps) + mp.eps**4

    def condition_matrix(self, q, chart: Chart, X, B=F64, J=None) -> np.ndarray:
        """The matrix whose scaled condition number is reported: the Hessian of E (in backend ``B``).

        ``J``, when given, is ``system``'s matrix at ``q`` already evaluated.
        """
        return self.system(q, chart, X, B, 2)[2] if J is None else J

    def cusp_variant(self, q, chart: Chart, X):
        """(feature, float64 start) of a system that certifies a minimum on a kink of E near float64 ``q``, or None.

        Only criteria whose objective has kinks (the directional sphere) return one.
        """
        return None

    def verify_minimum(self, box, chart: Chart, points_iv) -> str | None:
        """Beyond Krawczyk's test and positive definiteness: why the verified zero in ``box`` is no minimum, or None.

        ``points_iv()`` returns the data as ``mpmath.iv`` intervals, built on its
        first call: a check that needs them calls it, and the features with
        nothing to check (all but the cusp of
        :class:`~reference.geometry.sphere_directional.SphereDirectionalCusp`)
        never pay for the conversion.
        """
        return None

    def pd_blocks(self) -> list[list[int]]:
        """Index sets of J that must be positive definite at a minimiser."""
        return [list(range(self.n_params))]

    def mixed(self, q, chart: Chart, X, B=F64) -> np.ndarray:
        """∂²φ_i/∂q∂x_i for every point (n×p×d) in backend ``B``: seed 000 eq. (2.2.7) rhs."""
        v, M, _ = self.naive(q, chart, B, 1)
        out = []
        for start in range(0, X.shape[0], CHUNK):
            _, _, H = self.point_terms(v, X[start : start + CHUNK], B, 2)
            Hva = -H[:, :, : self.dim]           # ∂²φ/∂v∂x = −∂²φ/∂v∂a
            out.append(np.einsum("kp,nkd->npd", M, Hva))
        return np.concatenate(out, axis=0)

    def mixed_gram(self, q, chart: Chart, X, B=F64, coordinates=None) -> np.ndarray:
        """Σ_i B_i B_iᵀ (p×p, backend ``B``) of the mixed derivatives B_i = :meth:`mixed`'s ∂F/∂x_i.

        ``coordinates`` restricts the sum to those data coordinates (the random
        ones: ``noise_coordinates``).  For a feature summed through the generic
        per-point terms, B_i = −Mᵀ A_i with A_i = ∂²φ_i/∂v∂a (k×d, the first d
        columns of the naive Hessian, :meth:`point_mixed`), so the sum is
        Mᵀ (Σ_i A_i A_iᵀ) M: no n×p×d array, no per-point product with M, and
        the k×k sum as k(k+1)/2 dot products over the points.  A feature with
        its own :meth:`mixed` is summed from it.
        """
        cols = None if coordinates is None else list(coordinates)
        if type(self).mixed is not Feature.mixed or type(self).point_terms is not Feature.point_terms:
            Bm = self.mixed(q, chart, X, B)
            if cols is not None:
                Bm = Bm[:, :, cols]
            return _gram(Bm.transpose(1, 0, 2).reshape(Bm.shape[1], -1))
        v, M, _ = self.naive(q, chart, B, 1)
        S = None
        for start in range(0, X.shape[0], CHUNK):
            A = self.point_mixed(v, X[start : start + CHUNK], B)
            if cols is not None:
                A = A[:, :, cols]
            part = _gram(A.transpose(1, 0, 2).reshape(A.shape[1], -1))
            S = part if S is None else S + part
        R = M.T @ S @ M
        for r in range(R.shape[0]):
            for c in range(r):
                R[r, c] = R[c, r]   # symmetric exactly, as a Gram matrix summed directly is
        return R

    def hessian_and_mixed_gram(self, q, chart: Chart, X, B, coordinates=None):
        """(J, Σ_i B_i B_iᵀ): :meth:`system`'s matrix and :meth:`mixed_gram` at q, from one pass over the points.

        For a feature summed through the generic per-point terms the blocks and
        the partials of F are evaluated once per chunk for both; J is summed
        exactly as :meth:`objective` sums it, so it is the same number.  Any
        other feature gets the two calls.
        """
        generic = (type(self).system is Feature.system and type(self).objective is Feature.objective
                   and type(self).mixed is Feature.mixed and type(self).point_terms is Feature.point_terms)
        if not generic:
            return self.system(q, chart, X, B, 2)[2], self.mixed_gram(q, chart, X, B, coordinates)
        cols = None if coordinates is None else list(coordinates)
        v, M, T = self.naive(q, chart, B, 2)
        gv = B.zeros(self.k)
        hv = B.zeros((self.k, self.k))
        S = None
        for start in range(0, X.shape[0], CHUNK):
            Xc = X[start : start + CHUNK]
            pre = self.terms(v, Xc, B, 2)
            _, g, H = self.point_sums(v, Xc, B, 2, pre)
            gv = gv + g
            hv = hv + H
            A = self.point_mixed(v, Xc, B, pre)
            if cols is not None:
                A = A[:, :, cols]
            part = _gram(A.transpose(1, 0, 2).reshape(A.shape[1], -1))
            S = part if S is None else S + part
        J = M.T @ hv @ M + np.tensordot(gv, T, axes=(0, 0))
        R = M.T @ S @ M
        for r in range(R.shape[0]):
            for c in range(r):
                R[r, c] = R[c, r]
        return J, R

    def _gradient_by_moments(self, nv, u, h, pt, off, B, wsum):
        """Σ_i ∇_v φ_i from weighted sums of the points, without the per-point gradients of h and P.

        With ∇h_i = (−n, u_i) and ∇P_i = (−2(u_i − h_i n), −2 h_i u_i) in (a, n)
        (:meth:`_block_gradients`), the sums are
        Σφ_h ∇h + Σφ_P ∇P = (−n Σφ_h − 2 Σφ_P u_i + 2 n Σφ_P h_i,  Σ(φ_h − 2 φ_P h_i) u_i):
        about a third of the operations of the per-point form.  The same
        number, summed in another order, so only for the backends whose
        results are enclosures (:data:`ENCLOSING_BACKENDS`), in which an order
        changes a radius, never what is enclosed.
        """
        d = self.dim
        k = self.k
        g = B.zeros(k)

        def wdot(w):                        # Σ_i w_i u_i (a d-vector)
            return w @ u if _is_array(w) else w * u.sum(axis=0)

        a = nw = None
        if _z(pt.h):
            a = -nv * wsum(pt.h)
            nw = pt.h
        if _z(pt.P):
            wPh = pt.P * h
            t = -2 * wdot(pt.P) + 2 * nv * wsum(wPh)
            a = t if a is None else a + t
            nw = -2 * wPh if nw is None else nw - 2 * wPh
        if a is not None:
            g[:d] = a
            g[d:off] = wdot(nw)
        for j, fe in enumerate(pt.e):
            if _z(fe):
                g[off + j] = g[off + j] + wsum(fe)
        return g

    def _block_gradients(self, nv, u, h, n_pts, off, B):
        """The nonzero columns (the first ``off``) of ∇h and ∇P per point; ∇h is None without a direction."""
        d = self.dim
        if not self.has_direction:
            return None, -2 * u
        Gh = B.zeros((n_pts, off))
        Gh[:, :d] = -nv
        Gh[:, d:] = u
        GP = B.zeros((n_pts, off))
        GP[:, :d] = -2 * (u - h[:, None] * nv)
        GP[:, d:] = -2 * h[:, None] * u
        return Gh, GP

    def point_mixed(self, v, X, B, pre=None) -> np.ndarray:
        """∂²φ_i/∂v∂a (n×k×d) for rows X: the first d columns of :meth:`point_terms`' Hessians, alone.

        The same terms as there (the block structure of seed 001, Appendix),
        restricted to the columns of the position a, on which the data enter
        (φ depends on x only through u = x − a), and grouped by the gradient
        they multiply: φ_hh ∇h ∇hᵀ + φ_hP (∇h ∇Pᵀ + ∇P ∇hᵀ) + φ_PP ∇P ∇Pᵀ restricted
        to the a-columns is ∇h ⊗ (φ_hh ∂_a h + φ_hP ∂_a P) + ∇P ⊗ (φ_PP ∂_a P + φ_hP ∂_a h).
        """
        d = self.dim
        k = self.k
        off = k - self.n_extras
        n_pts = X.shape[0]
        nv, u, h, P, ext, pt = self.terms(v, X, B, 2) if pre is None else pre
        Gh, GP = self._block_gradients(nv, u, h, n_pts, off, B)

        def add(acc, w, C):
            t = _col(w, n_pts, B) * C[:, :d]
            return t if acc is None else acc + t

        wh = wP = None                      # the n×d weights of ∇h and ∇P
        if _z(pt.hh):
            wh = add(wh, pt.hh, Gh)
        if _z(pt.hP):
            wh = add(wh, pt.hP, GP)
            wP = add(wP, pt.hP, Gh)
        if _z(pt.PP):
            wP = add(wP, pt.PP, GP)
        # Every entry is summed in the order written above; a term known to be an exact 0 (the
        # zeros H starts from, the off-diagonal entries of a multiple of I) is not added: in a
        # backend that rounds to nearest, x + 0 and x·1 are x, so the values are unchanged
        # (up to the sign of a zero) and the covariance's pass costs fewer operations.
        H = B.zeros((n_pts, k, d))
        if wh is not None:
            H[:, :off, :] = Gh[:, :, None] * wh[:, None, :]
        if wP is not None:
            t = GP[:, :, None] * wP[:, None, :]
            H[:, :off, :] = t if wh is None else H[:, :off, :] + t
        I = np.eye(d, dtype=int)
        if _z(pt.h):
            fh = _col(pt.h, n_pts, B)[:, 0]
            for i in range(d):
                H[:, d + i, i] = H[:, d + i, i] - fh
        if _z(pt.P):
            fP = _col(pt.P, n_pts, B)[:, 0]
            if self.has_direction:
                H[:, :d, :d] = H[:, :d, :d] + fP[:, None, None] * (2 * (I - np.outer(nv, nv)))
                # rows n, columns a: the transpose of point_terms' (a, n) block,
                # 2 n uᵀ + 2 h I, with 2h added on the diagonal only
                an = 2 * nv[None, :, None] * u[:, None, :]
                twice_h = 2 * h
                for i in range(d):
                    an[:, i, i] = an[:, i, i] + twice_h
                H[:, d : 2 * d, :d] = H[:, d : 2 * d, :d] + (fP[:, None, None] * an).transpose(0, 2, 1)
            else:
                twice_fP = fP * 2
                for i in range(d):
                    H[:, i, i] = H[:, i, i] + twice_fP
        for j in range(self.n_extras):
            col = None
            if j < len(pt.he) and _z(pt.he[j]):
                col = add(col, pt.he[j], Gh)
            if j < len(pt.Pe) and _z(pt.Pe[j]):
                col = add(col, pt.Pe[j], GP)
            if col is not None:
                H[:, off + j, :] = col          # rows of the extras hold nothing else
        return H

    def residuals(self, q, chart: Chart, X, B):
        """Signed orthogonal distances (the feature's own sign convention)."""
        v, _, _ = self.naive(q, chart, B, 0)
        _, _, h, P, ext = self.blocks(v, X, B)
        return self.signed_distance(h, P, ext, B)

    def signed_distance(self, h, P, ext, B):
        raise NotImplementedError


def _is_array(w) -> bool:
    """Whether a partial is per point (an array) rather than one constant.

    Asked by ``ndim`` rather than ``isinstance(w, np.ndarray)``, so that the
    interval arrays of :mod:`reference.numerics.fastiv` count as arrays too.
    """
    return getattr(w, "ndim", 0) > 0


def _dot_cols(w, A, B):
    """Σ_i w_i A_i (a k-vector) for per-point weights or a constant weight."""
    if _is_array(w):
        return w @ A
    return w * A.sum(axis=0)


def _gram(A) -> np.ndarray:
    """A Aᵀ for a (k, m) array: k(k+1)/2 dot products, each summed in order (object arrays: exactly so in any build)."""
    fused = getattr(A, "outer_sum", None)
    if fused is not None:       # balls: one product over all pairs (their sums need no fixed order)
        return fused()
    k = A.shape[0]
    S = np.empty((k, k), dtype=A.dtype)
    for r in range(k):
        for c in range(r, k):
            S[r, c] = np.dot(A[r], A[c])
            S[c, r] = S[r, c]
    return S


def _col(w, n_pts, B):
    """A weight as an (n, 1) column, broadcasting constants."""
    if _is_array(w) and w.ndim == 1:
        return w[:, None]
    return B.zeros((n_pts, 1)) + w
