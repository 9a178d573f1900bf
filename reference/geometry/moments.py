"""Exact moments of the points, for the features whose objective is a quadratic form in them.

For the orthogonal line in the plane, the orthogonal plane and the line in
space every per-point term is a polynomial of degree 2 in the point: with
u_i = x_i − a, h_i = u_i·n and P_i = ‖u_i‖² − h_i² (:mod:`reference.geometry.base`),

.. math::
   E = \\sum_i h_i^2 = n^T U_2 n \\quad\\text{(line2d, plane)}, \\qquad
   E = \\sum_i P_i = \\operatorname{tr} U_2 - n^T U_2 n \\quad\\text{(line3d)},

   U_1 = \\sum_i u_i = s - N a, \\qquad
   U_2 = \\sum_i u_i u_i^T = S - s a^T - a s^T + N a a^T,

where N, s = Σ x_i and S = Σ x_i x_iᵀ are the moments of the (centred) data:
seed 002 §4.1–4.2 writes the orthogonal line and plane through the centroid
and the scatter matrix, the same two moments.  Their gradients and Hessians
in v = (a, n) and the Gram sum Σ_i A_iA_iᵀ of the covariance (A_i = ∂²φ_i/∂v∂a,
affine in u_i) are polynomials in N, U_1, U_2 too (the features' ``_moment_*``
methods write them out), so after one exact pass over the points the polish,
Krawczyk's F(c) and J(X) and the covariance cost O(1) instead of O(n).

:func:`point_moments` makes that pass: the coordinates are decimals, i.e.
integers N_ij over a common 10^s, and N, Σ N_ij and Σ N_ij N_ik are summed
exactly (int64 in blocks that cannot overflow, Python integers across
blocks).  :class:`PointMoments` keeps them exact; :meth:`PointMoments.in_backend`
converts them into any backend as the points would be (decimal strings:
rounded to nearest in F64, MP and GM, enclosed in IV, ARB, the float64
intervals and the double-double balls), as a :class:`Moments` that a
moment-aware feature's ``system``, ``hessian_and_mixed_gram`` and
``residuals`` take in place of the point array.  In F64, MP and GM the
objective E itself is evaluated exactly, in rationals from the exact moments
and the exact binary values of a and n, and rounded once: E is a sum of
squares that the quadratic form writes as a difference of sums about
(extent/σ)² larger (the float64 search and the polish compare it step by
step, and it is published to 25 digits).  F and J need no such care: F ≈ 0
at the minimum, and the absolute error of either, a few units in the last
place of N·extent², moves the solution by a few units in the last place, as
the per-point sums do.

``fit`` makes the pass once, after the float64 points' degeneracy check, and
runs every later stage on the moments: the float64 start search (the
closed-form starts still read the float64 points), the polish, the
certificate, the publication (the rms from E; the extent from the largest
coordinate) and the covariance (``sensitivity``).  The result is the same
document as the per-point route's (tests/reference/test_moments.py) except
where a published number is set by rounding noise rather than by the data:
a bound that is the Krawczyk box's radius (a parameter whose printed string
is exact) comes out tighter, and the objective of points lying exactly on
the feature is E at the polished point (~1e-90) where the per-point sums
rounded every residual to 0.

:class:`MomentData` stands in for ``reference.fitting.fit._Data`` (the points
in each arithmetic, converted once per precision).
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal, InvalidOperation, localcontext
from fractions import Fraction
from itertools import chain

from typing import ClassVar

import gmpy2
import numpy as np
from mpmath import iv, libmp, mp

from ..errors import InputError
from ..numerics import fastiv
from ..numerics.arith import ARB, F64, GM, IV, MP, arb_precision, gm_precision

__all__ = ["PointMoments", "Moments", "MomentData", "MomentSums", "point_moments", "moment_sums", "moment_gram",
           "exact_value"]

#: rows per int64 block of the exact sums: |N| < 2^49 split as H·2^25 + L (0 ≤ L < 2^25, |H| < 2^24),
#: so every product is below 2^50 and a block's sum below 2^62
_BLOCK = 4096
_SPLIT = 25
_LIMIT = 2**49


@dataclass(frozen=True)
class PointMoments:
    """The exact moments of n centred decimal points of dimension d: coordinates N_ij / 10^scale.

    ``first[j]`` = Σ_i N_ij, ``second[j][k]`` = Σ_i N_ij N_ik, ``peak`` = max |N_ij| (Python integers).
    """

    n: int
    dim: int
    scale: int
    first: tuple
    second: tuple
    peak: int

    @property
    def shape(self):
        return (self.n, self.dim)

    def _decimal(self, value: int, power: int) -> Decimal:
        with localcontext() as ctx:
            ctx.prec = max(28, len(str(abs(value))) + 2)
            return Decimal(value).scaleb(-power * self.scale)

    def decimals(self):
        """(Σx, Σxxᵀ, max |x|) as exact Decimals."""
        s = [self._decimal(v, 1) for v in self.first]
        S = [[self._decimal(v, 2) for v in row] for row in self.second]
        return s, S, self._decimal(self.peak, 1)

    def in_backend(self, B) -> "Moments":
        """The moments as numbers of backend ``B`` (its ``array`` of the exact decimals, at its current precision)."""
        s, S, peak = self.decimals()
        return Moments(self.n, B.array([s])[0], B.array(S), B.array([[peak]])[0, 0], B, self)

    def rationals(self):
        """(Σx, Σxxᵀ) as exact gmpy2 rationals."""
        den = gmpy2.mpz(10) ** self.scale
        s = [gmpy2.mpq(v, den) for v in self.first]
        S = [[gmpy2.mpq(v, den * den) for v in row] for row in self.second]
        return s, S


@dataclass(frozen=True, eq=False)
class Moments:
    """:class:`PointMoments` in one backend: N (an int), s (d), S (d×d) as the backend's arrays, max |x|.

    It stands where a feature's formulas take the points: ``shape`` is that of
    the point array (n, d), and ``flatten()`` gives the one coordinate the
    fit's publication reads from the whole array, the largest magnitude (the
    data's extent).
    """

    n: int
    s: list
    S: list
    peak: object
    backend: object
    exact: PointMoments

    @property
    def shape(self):
        return (self.n, len(self.s))

    def __getitem__(self, rows):
        # a per-point formula (Feature.mixed, point_terms, ...) slices its points into chunks
        raise InputError("this needs the points one by one, not their moments")

    def flatten(self):
        return np.array([self.peak], dtype=object)


def _rational(x):
    """The exact value of an MP, GM or float64 number as a gmpy2 rational."""
    if isinstance(x, (float, type(gmpy2.mpfr(0)))):
        return gmpy2.mpq(x)
    sign, man, exp, _ = x._mpf_ if hasattr(x, "_mpf_") else mp.mpf(x)._mpf_
    if man == 0:
        return gmpy2.mpq(0)
    m = gmpy2.mpz(-man if sign else man)
    return m * gmpy2.mpq(2) ** exp if exp >= 0 else gmpy2.mpq(m, gmpy2.mpz(2) ** (-exp))


def exact_value(kind: str, a, nv, moments: PointMoments, B):
    """E at naive (a, n) exactly from the exact moments, rounded once into ``B`` (MP, GM or F64).

    ``kind`` is ``"h2"`` (E = nᵀU₂n: line2d, plane) or ``"P"`` (E = tr U₂ − nᵀU₂n: line3d).
    """
    s, S = moments.rationals()
    d = moments.dim
    N = moments.n
    ar = [_rational(x) for x in a]
    nr = [_rational(x) for x in nv]
    U2 = [[S[j][k] - s[j] * ar[k] - ar[j] * s[k] + N * ar[j] * ar[k] for k in range(d)] for j in range(d)]
    hh = sum(nr[j] * U2[j][k] * nr[k] for j in range(d) for k in range(d))
    E = hh if kind == "h2" else sum(U2[j][j] for j in range(d)) - hh
    if B is GM:
        return gmpy2.mpfr(E)
    if B is F64:
        return float(Fraction(int(E.numerator), int(E.denominator)))     # correctly rounded
    return mp.make_mpf(libmp.from_rational(int(E.numerator), int(E.denominator), mp.prec, libmp.round_nearest))


def _places(centred, sample: int = 64) -> int | None:
    """The smallest s ≥ 0 found with every coordinate an integer multiple of 10^-s (None if above 22).

    A guess from the first rows, checked on every coordinate: an exponent of
    exactly −s (Decimal's ``same_quantum``, the common case: the centred
    coordinates of points written to s places), else an exact quantize to s
    places that changes nothing; when the check fails, every coordinate's
    exponent.
    """
    rows = centred[:sample]
    s = max([0] + [-x.as_tuple().exponent for row in rows for x in row])
    if s <= 22:
        unit = Decimal(1).scaleb(-s)
        if all(map(unit.same_quantum, chain.from_iterable(centred))):
            return s
        try:
            with localcontext() as ctx:
                ctx.prec = 60
                if all(x == x.quantize(unit) for row in centred for x in row):
                    return s
        except InvalidOperation:
            pass
    s = max([0] + [-x.as_tuple().exponent for row in centred for x in row])
    return s if s <= 22 else None


def _exact_sums(N: np.ndarray):
    """(Σ_i N_ij, Σ_i N_ij N_ik) of an int64 array with |N| < 2^49, exactly, as Python integers."""
    n, d = N.shape
    first = [0] * d
    second = [[0] * d for _ in range(d)]
    L = N & ((1 << _SPLIT) - 1)
    H = N >> _SPLIT
    for start in range(0, n, _BLOCK):
        h, l = H[start:start + _BLOCK], L[start:start + _BLOCK]
        f = N[start:start + _BLOCK].sum(axis=0)
        hh, hl, ll = h.T @ h, h.T @ l, l.T @ l
        for j in range(d):
            first[j] += int(f[j])
            for k in range(d):
                second[j][k] += ((int(hh[j, k]) << (2 * _SPLIT)) + ((int(hl[j, k]) + int(hl[k, j])) << _SPLIT)
                                 + int(ll[j, k]))
    return first, second


def point_moments(centred, X64: np.ndarray) -> PointMoments:
    """The exact moments of the centred decimal points (rows of Decimal), with their float64 copy ``X64``.

    The integers N_ij = x_ij·10^s are read from ``X64`` (rint(X64·10^s); exact when
    |N_ij| < 2^49 and each float is the correctly rounded value of its decimal,
    which ``fit.prepare_points`` makes and which is checked: fl(N_ij/10^s), an
    IEEE quotient of exact operands, must give the float back); otherwise
    (more than 22 decimal places, larger integers, another float copy) they are
    taken from the decimals one by one, as Python integers.
    """
    n, d = X64.shape
    s = _places(centred)
    if s is not None:
        p = 10.0**s
        with np.errstate(all="ignore"):
            F = np.rint(X64 * p)
        if np.all(np.abs(F) < _LIMIT) and np.array_equal(F / p, X64):
            N = F.astype(np.int64)
            first, second = _exact_sums(N)
            peak = int(np.max(np.abs(N))) if n else 0
            return PointMoments(n, d, s, tuple(first), tuple(tuple(r) for r in second), peak)
    s = max([0] + [-x.as_tuple().exponent for row in centred for x in row])
    with localcontext() as ctx:
        ctx.prec = 10000
        ints = np.array([[int(x.scaleb(s)) for x in row] for row in centred], dtype=object).reshape(n, d)
    first = [int(v) for v in ints.sum(axis=0)] if n else [0] * d
    second = ints.T @ ints                     # Python integers: exact
    peak = int(np.max(np.abs(ints))) if n else 0
    return PointMoments(n, d, s, tuple(first), tuple(tuple(int(v) for v in r) for r in second), peak)


class MomentData:
    """The moments in each arithmetic, converted once per precision: ``fit._Data``'s interface over moments.

    ``mp()``, ``gm()`` at mp.prec; ``iv()``, ``arb()`` at iv.prec; ``fiv()``
    (float64 intervals); ``fiv_backend()`` the float64-interval backend.
    """

    def __init__(self, moments: PointMoments):
        self.moments = moments
        self._cache = {}

    def _get(self, key, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def mp(self):
        return self._get(("mp", mp.prec), lambda: self.moments.in_backend(MP))

    def gm(self):
        def make():
            with gm_precision(mp.prec):
                return self.moments.in_backend(GM)
        return self._get(("gm", mp.prec), make)

    def iv(self):
        return self._get(("iv", iv.prec), lambda: self.moments.in_backend(IV))

    def arb(self):
        def make():
            with arb_precision(iv.prec):
                return self.moments.in_backend(ARB)
        return self._get(("arb", iv.prec), make)

    def fiv(self):
        return self._get(("fiv",), lambda: self.moments.in_backend(fastiv.FIVB))

    def fiv_backend(self):
        return self._get(("fiv-backend",), fastiv.FIVB.remembering)


def _like(ref, values):
    """Backend scalars ``values`` as a 1-D array of the same kind as ``ref`` (object, float, FIV or ball array)."""
    if isinstance(ref, np.ndarray):
        return np.array(values, dtype=ref.dtype)
    if isinstance(ref, fastiv.FIV):
        return fastiv.fiv(np.array(values, dtype=object))
    from ..numerics.ddball import ddb
    return ddb(np.array(values, dtype=object))


def _parts(v, X: Moments):
    """(a, n, U₁, U₂, U₂n, nᵀU₂n, U₁·n) at naive v, as arrays of the moments' kind (U₂ symmetric exactly)."""
    d = len(X.s)
    a, nv = _like(X.s, list(v[:d])), _like(X.s, list(v[d:2 * d]))
    N = X.n
    U1 = X.s - N * a
    cross = X.s[:, None] * a[None, :] + a[:, None] * X.s[None, :]     # (j, l) and (l, j) the same sum
    U2 = X.S - cross + N * (a[:, None] * a[None, :])
    U2n = U2 @ nv
    return a, nv, U1, U2, U2n, (nv * U2n).sum(), (U1 * nv).sum()


def moment_sums(kind: str, v, X: Moments, B, order: int, parts=None):
    """Σφ_i, Σ∇_vφ_i (k) and Σ∇²_vφ_i (k×k) at naive v = (a, n) from the moments ``X`` (None below ``order``).

    ``kind`` ``"h2"``: φ = h² (line2d, plane), ∇φ = 2h ∇h with ∇h = (−n, u) and
    ∇²h = −I in the (a, n) block, so

        Σ∇φ = (−2 (U₁·n) n, 2 U₂n),  Σ∇²φ = [[2N nnᵀ, −2 n U₁ᵀ − 2 (U₁·n) I], [·ᵀ, 2 U₂]];

    ``kind`` ``"P"``: φ = P (line3d), ∇P = (−2(u − h n), −2h u) and the Hessian
    of P written out in :meth:`Feature.point_terms` (seed 001, Appendix), so

        Σ∇φ = (−2 (U₁ − (U₁·n) n), −2 U₂n),  Σ∇²φ = [[2N (I − nnᵀ), 2 n U₁ᵀ + 2 (U₁·n) I], [·ᵀ, −2 U₂]].

    In MP, GM and F64, E is :func:`exact_value` (exact, rounded once).  ``parts``:
    :func:`_parts` at (v, X) already evaluated.
    """
    d = len(X.s)
    N = X.n
    a, nv, U1, U2, U2n, hh, sh = _parts(v, X) if parts is None else parts
    if B is MP or B is GM or B is F64:
        E = exact_value(kind, list(v[:d]), list(v[d:2 * d]), X.exact, B)
    elif kind == "h2":
        E = hh
    else:
        E = U2[0, 0]
        for j in range(1, d):
            E = E + U2[j, j]
        E = E - hh
    if order == 0:
        return E, None, None
    k = 2 * d
    gv = B.zeros(k)
    if kind == "h2":
        gv[:d] = -2 * (sh * nv)
        gv[d:] = 2 * U2n
    else:
        gv[:d] = -2 * (U1 - sh * nv)
        gv[d:] = -2 * U2n
    if order == 1:
        return E, gv, None
    hv = B.zeros((k, k))
    I = np.eye(d, dtype=int)
    nn = nv[:, None] * nv[None, :]
    sign = 1 if kind == "h2" else -1
    hv[:d, :d] = 2 * N * nn if kind == "h2" else 2 * N * (I - nn)
    hv[d:, d:] = sign * 2 * U2
    hv[:d, d:] = -sign * 2 * (nv[:, None] * U1[None, :]) - sign * 2 * (sh * I)    # rows a, columns n
    hv[d:, :d] = -sign * 2 * (U1[:, None] * nv[None, :]) - sign * 2 * (sh * I)
    return E, gv, hv


def moment_gram(kind: str, v, X: Moments, B, parts=None):
    """Σ_i A_i A_iᵀ (k×k) at naive v, A_i = ∂²φ_i/∂v∂a (k×d, :meth:`Feature.point_mixed`), from the moments.

    A_i is affine in u_i: its a-rows are 2nnᵀ (``"h2"``) or 2Q = 2(I − nnᵀ)
    (``"P"``), its n-rows ∓(2 u_i nᵀ + 2h_i I).  So, with c = n·n (1 up to the
    rounding of n, kept as the per-point products keep it),

        aa = 4Nc nnᵀ (h2), 4N QQ (P);
        an = −4c n U₁ᵀ − 4 (U₁·n) nnᵀ (h2), 4 (Qn) U₁ᵀ + 4 (U₁·n) Q (P);
        nn = 4c U₂ + 4 (U₂n) nᵀ + 4 n (U₂n)ᵀ + 4 (nᵀU₂n) I (both).

    ``parts``: :func:`_parts` at (v, X) already evaluated.
    """
    d = len(X.s)
    N = X.n
    a, nv, U1, U2, U2n, hh, sh = _parts(v, X) if parts is None else parts
    c = (nv * nv).sum()
    k = 2 * d
    G = B.zeros((k, k))
    I = np.eye(d, dtype=int)
    nn = nv[:, None] * nv[None, :]
    if kind == "h2":
        G[:d, :d] = 4 * N * (c * nn)
        G[:d, d:] = -4 * (c * (nv[:, None] * U1[None, :])) - 4 * (sh * nn)
        G[d:, :d] = -4 * (c * (U1[:, None] * nv[None, :])) - 4 * (sh * nn)
    else:
        Q = I - nn
        Qn = Q @ nv
        G[:d, :d] = 4 * N * (Q @ Q)
        G[:d, d:] = 4 * (Qn[:, None] * U1[None, :]) + 4 * (sh * Q)
        G[d:, :d] = 4 * (U1[:, None] * Qn[None, :]) + 4 * (sh * Q)
    G[d:, d:] = 4 * (c * U2) + 4 * (U2n[:, None] * nv[None, :] + nv[:, None] * U2n[None, :]) + 4 * (hh * I)
    return G


def _chained(E, gv, hv, M, T, order):
    """(E, ∇_q E, ∇²_q E) from the sums in v by the chain rule, as :meth:`Feature.objective` takes it."""
    if order == 0:
        return E, None, None
    grad = M.T @ gv
    if order == 1:
        return E, grad, None
    return E, grad, M.T @ hv @ M + np.tensordot(gv, T, axes=(0, 0))


def _gram_in_q(S, M):
    """Mᵀ S M, symmetric exactly (as :meth:`Feature.mixed_gram` makes it)."""
    R = M.T @ S @ M
    for r in range(R.shape[0]):
        for c in range(r):
            R[r, c] = R[c, r]
    return R


class MomentSums:
    """Mixin of a feature whose terms are quadratic in the point: its formulas also take :class:`Moments`.

    ``moment_kind`` is ``"h2"`` or ``"P"`` (:func:`moment_sums`).  Given the point
    array instead, every method is the feature's per-point one.  ``fit`` asks
    :meth:`point_moments` for the exact moments (the one pass over the points)
    and runs the polish, the certificate and the covariance on them.  The
    per-point formulas (``mixed``, ``point_terms``) are the feature's own and
    refuse moments.
    """

    moment_kind: ClassVar[str]

    def point_moments(self, centred, X64) -> PointMoments:
        return point_moments(centred, X64)

    def objective(self, q, chart, X, B, order: int = 2):
        if not isinstance(X, Moments):
            return super().objective(q, chart, X, B, order)
        v, M, T = self.naive(q, chart, B, order)
        E, gv, hv = moment_sums(self.moment_kind, v, X, B, order)
        return _chained(E, gv, hv, M, T, order)

    def hessian_and_mixed_gram(self, q, chart, X, B, coordinates=None):
        """(J, Σ_i B_i B_iᵀ) as :meth:`system` and :meth:`mixed_gram` give them, from one chart and one set of parts."""
        if not isinstance(X, Moments):
            return super().hessian_and_mixed_gram(q, chart, X, B, coordinates)
        self._all_coordinates(coordinates)
        v, M, T = self.naive(q, chart, B, 2)
        parts = _parts(v, X)
        E, gv, hv = moment_sums(self.moment_kind, v, X, B, 2, parts)
        return _chained(E, gv, hv, M, T, 2)[2], _gram_in_q(moment_gram(self.moment_kind, v, X, B, parts), M)

    def mixed_gram(self, q, chart, X, B=F64, coordinates=None):
        if not isinstance(X, Moments):
            return super().mixed_gram(q, chart, X, B, coordinates)
        self._all_coordinates(coordinates)
        v, M, _ = self.naive(q, chart, B, 1)
        return _gram_in_q(moment_gram(self.moment_kind, v, X, B), M)

    def _all_coordinates(self, coordinates):
        if coordinates is not None and list(coordinates) != list(range(self.dim)):
            raise InputError(f"a {self.name} fit from moments propagates the noise of every coordinate")

    def residuals(self, q, chart, X, B):
        """Signed distances; from moments, one number of the same square sum, √E (all that ``fit`` sums)."""
        if not isinstance(X, Moments):
            return super().residuals(q, chart, X, B)
        v, _, _ = self.naive(q, chart, B, 0)
        E, _, _ = moment_sums(self.moment_kind, v, X, B, 0)
        if B is MP or B is GM:
            E = max(E, 0 * E)
        return B.sqrt(np.array([E], dtype=object))
