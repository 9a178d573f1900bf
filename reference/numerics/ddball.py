"""Double-double balls: numpy arrays of (hi + lo) ± rad with a rigorous radius.

The published covariance, σ̂ and condition number are the exact quantities at
the certified minimiser rounded once to 7 (or 4) digits.  Evaluating them in
128-bit MPFR object arrays costs about 0.2 µs per element operation; the same
sums in double-double (about 106 bits) on float64 numpy arrays cost a few per
cent of that.  :class:`DDB` carries, for every element, an unevaluated sum
``hi + lo`` of two float64 numbers (the midpoint, an exact real) and a float64
radius ``rad`` such that the exact value of the formula lies in
[hi + lo − rad, hi + lo + rad].  A caller that needs a printed digit checks
that the whole ball rounds to it, and otherwise falls back to MPFR
(:func:`reference.fitting.sensitivity.canonical_covariance`).

**Why the radius is rigorous.**  Every float64 operation rounds to nearest, so
its error is at most u = 2⁻⁵³ of its computed result's magnitude.  The
error-free transformations are exact in float64 whenever nothing overflows
or underflows:

* TwoSum (Knuth; Møller): s = fl(a + b), e exactly a + b − s (6 operations,
  no condition on the operands);
* TwoProduct (Dekker, with Veltkamp's splitting by 2²⁷ + 1): p = fl(a·b) and
  e exactly a·b − p, for |a|, |b| below 2⁹⁹⁵.

Addition of (a_h + a_l) and (b_h + b_l): s + e = a_h + b_h exactly, t = fl(a_l
+ b_l), w = fl(e + t), and the new midpoint is s + w (renormalised by TwoSum,
exactly); the midpoint's error is at most u(|t| + |w|).  Multiplication:
p + e = a_h·b_h exactly, c = fl(fl(a_h b_l) + fl(a_l b_h)), w = fl(e + c); the
error is at most |a_l b_l| + u(|a_h b_l| + |a_l b_h| + |c| + |w|), which
with |a_l| ≤ u|a_h| and |b_l| ≤ u|b_h| (TwoSum's output always satisfies it)
is at most 8u²|a_h b_h|(1 + O(u)), taken as 10u²|p|; the balls add
|a_h| r_b + |b_h| r_a + r_a r_b (times 1 + u for the low parts).  The radius itself is computed
in float64 from nonnegative terms, each rounding to nearest, and is then
multiplied by 1 + 2⁻⁴⁶ (more than the relative error of the dozen operations
that formed it) and increased by 2⁻¹⁰⁰⁰ (for any product's low part lost to
underflow).  Quotients and square roots are taken by a residual: for a
double-double candidate z, a/b − z = (a − z b)/b and √a − z = (a − z²)/(√a + z),
whose numerators are evaluated as balls by the operations above, so
|a/b − z| ≤ |a − z b| / min|b| and |√a − z| ≤ |a − z²| / z.  Sums over an axis
are pairwise trees of ball additions; sums of products over the points are
taken in row blocks that stay in the cache, and the Gram-type ones (AᵀC with
many more products than columns: the covariance's Σ_i A_i A_iᵀ) by
error-free slices: each column's midpoints split exactly into six 18-bit
slices on a common grid (Rump's ExtractScalar), whose products BLAS sums
exactly, the remainders and the radii bounded by BLAS sums of magnitudes
(:func:`_gram_block`).  sin and cos are evaluated per element
at 160 bits by mpmath from the exact midpoint, the ball widened by the
argument's radius (both functions are 1-Lipschitz) and 2⁻¹⁵⁰.

Decimal inputs are split exactly: hi = float(x) (correctly rounded), lo =
float(x − hi) with x − hi computed exactly in Decimal, rad = 2⁻⁵²|lo|.  mpmath
numbers are split exactly the same way with mpmath's exact subtraction.

Comparisons, ``bool``, ``float`` and ``abs`` of a ball that straddles 0 raise
``TypeError``; an operand beyond 2⁹⁹⁵, a square root of a ball reaching below
0 and a quotient by one containing 0 raise ``ArithmeticError``.  The caller
treats any of them as "this route cannot evaluate the formula" and takes the
MPFR route.

References
----------
T. J. Dekker, A floating-point technique for extending the available
precision, Numer. Math. 18 (1971) 224–242; D. E. Knuth, TAOCP vol. 2, §4.2.2;
J.-M. Muller et al., *Handbook of Floating-Point Arithmetic*, 2nd ed. (2018),
§4.3–4.4 (TwoSum, Veltkamp splitting, Dekker's product); S. M. Rump,
Verification methods, Acta Numerica 19 (2010), §3 (midpoint-radius
arithmetic).
"""
from __future__ import annotations

import decimal
from dataclasses import dataclass
from decimal import Decimal

import mpmath
import numpy as np
from mpmath import libmp

from .fastiv import tensordot_by_matmul

__all__ = ["DDB", "DDBall", "ddb", "from_decimals", "to_mpf", "mid_rad_mpf", "outer_sum", "pair_sums"]

_U = 2.0**-53
_K_ADD = 1.0 + 2.0**-48
_K_MUL = 1.0 + 2.0**-46
_ETA = 2.0**-1000
_BIG = 2.0**995
_SPLIT = 134217729.0  # 2**27 + 1
_TRIG_BITS = 160
_TRIG_ERR = 2.0**-150
_DEC = decimal.Context(prec=1200, traps=[decimal.Inexact, decimal.InvalidOperation, decimal.Overflow])


def _quiet():
    return np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore")


def _two_sum(a, b):
    s = a + b
    bb = s - a
    e = (a - (s - bb)) + (b - bb)
    return s, e


def _split(a):
    c = _SPLIT * a
    ah = c - (c - a)
    return ah, a - ah


def _two_prod(a, b):
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


def _check_abs_range(*xs):
    """Refuse magnitudes (arrays of |hi|) at or beyond 2⁹⁹⁵, where the splitting is no longer exact, and NaN."""
    for x in xs:
        if x.size and not x.max() < _BIG:
            raise ArithmeticError("a double-double operand is not finite or too large to split exactly")


class DDBall:
    """An array of balls (hi + lo) ± rad, float64 components of one shape.

    Every operation here returns pairs with |lo| ≤ 2⁻⁵³|hi| (TwoSum's), and the product's error bound
    relies on it: a ball built by hand must keep it (lo = 0 always does).
    """

    __slots__ = ("hi", "lo", "rad")
    __array_ufunc__ = None  # numpy's binary operators defer to ours
    __hash__ = None
    dtype = object          # containers built from a ball's dtype hold ball scalars

    def __init__(self, hi, lo=None, rad=None):
        hi = np.asarray(hi, dtype=float)
        lo = np.zeros_like(hi) if lo is None else np.asarray(lo, dtype=float)
        rad = np.zeros_like(hi) if rad is None else np.asarray(rad, dtype=float)
        if not (hi.shape == lo.shape == rad.shape):
            hi, lo, rad = np.broadcast_arrays(hi, lo, rad)
        self.hi, self.lo, self.rad = hi, lo, rad

    # -- array protocol -------------------------------------------------------
    @property
    def shape(self):
        return self.hi.shape

    @property
    def ndim(self):
        return self.hi.ndim

    @property
    def size(self):
        return self.hi.size

    def __len__(self):
        if self.hi.ndim == 0:
            raise TypeError("len() of a scalar ball")
        return self.hi.shape[0]

    def __iter__(self):
        if self.hi.ndim == 0:
            raise TypeError("iteration over a scalar ball")
        return (self[i] for i in range(self.hi.shape[0]))

    def __getitem__(self, key):
        return DDBall(self.hi[key], self.lo[key], self.rad[key])

    def __setitem__(self, key, value):
        v = ddb(value)
        for name in ("hi", "lo", "rad"):
            arr = getattr(self, name)
            if not arr.flags.writeable:          # a broadcast view: give this ball its own array
                arr = arr.copy()
                setattr(self, name, arr)
            arr[key] = getattr(v, name)

    def copy(self):
        return DDBall(self.hi.copy(), self.lo.copy(), self.rad.copy())

    @property
    def T(self):
        return DDBall(self.hi.T, self.lo.T, self.rad.T)

    def transpose(self, *axes):
        return DDBall(self.hi.transpose(*axes), self.lo.transpose(*axes), self.rad.transpose(*axes))

    def reshape(self, *shape):
        return DDBall(self.hi.reshape(*shape), self.lo.reshape(*shape), self.rad.reshape(*shape))

    def __repr__(self):
        return f"DDBall(hi={self.hi!r}, lo={self.lo!r}, rad={self.rad!r})"

    # -- what a ball cannot answer ------------------------------------------------
    def _undecided(self, *_):
        raise TypeError("a ball has no order or truth value; this formula needs MPFR")

    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = _undecided
    __bool__ = __float__ = __int__ = __index__ = _undecided

    # -- arithmetic --------------------------------------------------------------
    def __neg__(self):
        return DDBall(-self.hi, -self.lo, self.rad)

    def __pos__(self):
        return self

    def __abs__(self):
        if np.any(~(np.abs(self.hi) - np.abs(self.lo) * 2 > self.rad * 2)):
            raise TypeError("the sign of a ball that reaches 0 is undecided")
        s = np.sign(self.hi)
        return DDBall(s * self.hi, s * self.lo, self.rad)

    def __add__(self, other):
        return _add(self, ddb(other))

    __radd__ = __add__

    def __sub__(self, other):
        return _add(self, -ddb(other))

    def __rsub__(self, other):
        return _add(ddb(other), -self)

    def __mul__(self, other):
        return _mul(self, ddb(other))

    __rmul__ = __mul__

    def __truediv__(self, other):
        return _div(self, ddb(other))

    def __rtruediv__(self, other):
        return _div(ddb(other), self)

    def __pow__(self, n):
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"DDBall supports integer powers only, got {n!r}")
        n = int(n)
        if n < 0:
            return _div(DDBall(np.ones(self.shape)), self ** (-n))
        if n == 0:
            return DDBall(np.ones(self.shape))
        out = self
        for _ in range(n - 1):
            out = _mul(out, self)
        return out

    def __matmul__(self, other):
        return _matmul(self, ddb(other))

    def __rmatmul__(self, other):
        return _matmul(ddb(other), self)

    def sum(self, axis=None):
        return _sum(self, axis)

    def __array_function__(self, func, types, args, kwargs):
        impl = _FUNCTIONS.get(func)
        if impl is None:
            return NotImplemented
        return impl(*args, **kwargs)


# --- conversion ------------------------------------------------------------------------
def _split_mpf(x) -> tuple[float, float, float]:
    """(hi, lo, rad) of an mpf exactly: hi + lo + t = x with |t| ≤ rad."""
    return _split_raw(x._mpf_)


def _split_raw(raw) -> tuple[float, float, float]:
    if raw in (libmp.fnan, libmp.finf, libmp.fninf):
        raise ArithmeticError("a non-finite number has no ball")
    hi = libmp.to_float(raw)
    r1 = libmp.mpf_sub(raw, libmp.from_float(hi))           # exact (no precision given)
    lo = libmp.to_float(r1)
    r2 = libmp.mpf_sub(r1, libmp.from_float(lo))
    if r2 == libmp.fzero:
        rad = 0.0
    else:
        rad = libmp.to_float(libmp.mpf_abs(r2), rnd=libmp.round_ceiling) * 2 + _ETA
    return hi, lo, rad


def _scalar(x) -> tuple[float, float, float]:
    if isinstance(x, DDBall):
        if x.ndim != 0:
            raise ValueError("an array ball inside an object array")
        return float(x.hi), float(x.lo), float(x.rad)
    if isinstance(x, (bool, np.bool_)):
        raise TypeError("a truth value is not a number")
    if isinstance(x, (float, np.floating)):
        if not np.isfinite(x):
            raise ArithmeticError("a non-finite number has no ball")
        return float(x), 0.0, 0.0
    if isinstance(x, (int, np.integer)):
        x = int(x)
        if abs(x) <= 2**53:
            return float(x), 0.0, 0.0
        return _split_raw(libmp.from_int(x))
    if isinstance(x, mpmath.mpf):
        return _split_mpf(x)
    if isinstance(x, (str, Decimal)):
        return _split_decimal(Decimal(x))
    raise TypeError(f"cannot convert {type(x).__name__} to a ball")


def _split_decimal(x: Decimal) -> tuple[float, float, float]:
    if not x.is_finite():
        raise ArithmeticError("a non-finite number has no ball")
    hi = float(x)                                    # correctly rounded
    rem = _DEC.subtract(x, Decimal(hi))              # exact (Inexact traps)
    lo = float(rem)
    rad = abs(lo) * 2.0**-52 + (_ETA if rem and not lo else 0.0)
    return hi, lo, rad


def ddb(x) -> DDBall:
    """x as a ball: exact for floats and small ints, split exactly for mpf, Decimal and strings."""
    if isinstance(x, DDBall):
        return x
    if isinstance(x, np.ndarray):
        k = x.dtype.kind
        if k == "f":
            if not np.all(np.isfinite(x)):
                raise ArithmeticError("a non-finite number has no ball")
            return DDBall(x.astype(float))
        if k in "iu":
            if x.size and np.max(np.abs(x)) > 2**53:
                return _from_objects(x.astype(object))
            return DDBall(x.astype(float))
        if k == "O":
            return _from_objects(x)
        raise TypeError(f"cannot convert an array of {x.dtype} to balls")
    return DDBall(*(np.float64(c) for c in _scalar(x)))


def _from_objects(arr: np.ndarray) -> DDBall:
    flat = arr.ravel()
    out = np.empty((3, flat.size))
    for i, x in enumerate(flat):
        out[:, i] = _scalar(x)
    return DDBall(*(c.reshape(arr.shape) for c in out))


def from_decimals(rows) -> DDBall:
    """Balls of exact decimal values (nested rows of Decimal or str, or :class:`~reference.numerics.numbers.ScaledRows`), split exactly.

    A value N/D in lowest terms with |N|, D ≤ 2⁵³ (every coordinate of a few
    decimals) is split on arrays: hi = fl(N/D) is the correctly rounded value
    (IEEE division of exact operands), N − hi·D = (N − p) − e exactly with
    p + e = hi·D by TwoProduct and N − p exact (Sterbenz: p is within a factor
    2 of N), renormalised by TwoSum into r + r'; lo = fl(r/D), and
    |x − hi − lo| ≤ u|lo| + |r'|/D, which the radius covers twice over.  Other
    values are split one by one in Decimal.  ScaledRows are already such N over
    D = 10^places, not necessarily in lowest terms, which changes nothing:
    N − hi·D is then a multiple of ulp(hi) below D·ulp(hi) in magnitude, exact in
    float64, so r' = 0 and lo = fl((N − hi·D)/D) = fl(x − hi) either way.
    """
    from .numbers import ScaledRows

    if isinstance(rows, ScaledRows):
        if rows.denominator > 2**53:
            rows = rows.decimals()
        else:
            num = rows.numerators
            return _from_ratios(num.reshape(-1), np.full(num.size, rows.denominator, dtype=np.int64), num.shape, [])
    arr = np.asarray(rows, dtype=object)
    flat = arr.ravel()
    num = np.empty(flat.size, dtype=np.int64)
    den = np.empty(flat.size, dtype=np.int64)
    big = []
    for i, v in enumerate(flat):
        d = v if isinstance(v, Decimal) else Decimal(v)
        if not d.is_finite():
            raise ArithmeticError("a non-finite number has no ball")
        a, b = d.as_integer_ratio()
        if abs(a) <= 2**53 and b <= 2**53:
            num[i], den[i] = a, b
        else:
            num[i], den[i] = 0, 1
            big.append((i, d))
    return _from_ratios(num, den, arr.shape, big)


def _from_ratios(num, den, shape, big) -> DDBall:
    """The balls of num/den (int64 arrays, every |N|, D ≤ 2⁵³; see :func:`from_decimals`), then ``big`` split in Decimal."""
    N = num.astype(float)
    D = den.astype(float)
    with _quiet():
        hi = N / D
        p, e = _two_prod(hi, D)
        r, r2 = _two_sum(N - p, -e)
        lo = r / D
        rad = (np.abs(lo) * 2.0**-52 + np.abs(r2) / D * 2) * _K_ADD
        rad = np.where((lo == 0) & (r != 0), rad + _ETA, rad)
    for i, d in big:
        hi[i], lo[i], rad[i] = _split_decimal(d)
    return DDBall(hi.reshape(shape), lo.reshape(shape), rad.reshape(shape))


#: elements per operand in one block of a sum of products over the points: numpy's temporaries of that
#: size stay in the cache (the whole (n, k(k+1)/2) products of 10⁴ points took twice as long)
_BLOCK = 1 << 15


def _row_blocks(m: int, width: int):
    """Slices of ``m`` rows, each holding about :data:`_BLOCK` elements of ``width`` per row."""
    step = max(16, _BLOCK // max(width, 1))
    return [slice(s, min(s + step, m)) for s in range(0, m, step)]


def _sum_blocks(parts):
    """The ball sum of partial sums (a pairwise tree over the blocks)."""
    return parts[0] if len(parts) == 1 else _sum(_stack(parts), 0)


def _sum_products(A: DDBall, C: DDBall, fa=None, fc=None) -> DDBall:
    """Σ_i fa(A[i]) · fc(C[i]) over the first axis, in row blocks of about :data:`_BLOCK` elements.

    ``fa``/``fc`` (default: none) pick the columns of each block (a fancy index
    taken per block, not on the whole array).  Each block is a ball product and
    a pairwise tree (the same operations as ``_sum(_mul(A, C), 0)``, in another
    order, which changes only the radius, never whether the exact value is
    enclosed); the blocks' sums are added in a tree too.
    """
    m = max(A.shape[0], C.shape[0])
    a_one, c_one = A.shape[0] == 1, C.shape[0] == 1     # a row broadcast over the points
    tail_a = A.shape[1:] if fa is None else (len(fa),)
    tail_c = C.shape[1:] if fc is None else (len(fc),)
    width = int(np.prod(np.broadcast_shapes(tail_a, tail_c)))
    if m == 0:
        return _sum(_mul(A, C), 0)
    parts = []
    for b in _row_blocks(m, width):
        a = A if a_one else A[b]
        c = C if c_one else C[b]
        if fa is not None:
            a = a[:, fa]
        if fc is not None:
            c = c[:, fc]
        prod = _mul(a, c)
        if prod.shape[0] != b.stop - b.start:           # both operands broadcast rows: one row stands for all
            prod = DDBall(*(np.broadcast_to(x, (b.stop - b.start,) + prod.shape[1:]) for x in (prod.hi, prod.lo, prod.rad)))
        parts.append(_sum(prod, 0))
    return _sum_blocks(parts)


# --- sums of products over the points by error-free slices and BLAS ------------------------------
#: bits per slice; a block of at most _GRAM_ROWS rows keeps every partial sum of the products of up to
#: _SLICES pairs of slices below 2⁵³: 6 · 4096 · (2¹⁹ + 2)² < 2⁵³
_SLICE_BITS = 18
_SLICES = 6
_GRAM_ROWS = 1 << 12
#: below this many rows the products and trees of balls cost less than the slices
_GRAM_MIN_ROWS = 64


def _slices(x: DDBall):
    """(Q, ρ): x = Σ_s Q[s] + r exactly, with |r| ≤ ρ elementwise, Q[s] on a grid g_s per column.

    For a column of x (m × k) whose midpoints' high parts are below 2^E in
    magnitude, slice s (1 … :data:`_SLICES`) lies on the grid g_s = 2^(E − sβ)
    (β = :data:`_SLICE_BITS`).  Each of the two float64 parts is sliced by
    Rump's ExtractScalar (Rump, Ogita, Oishi, SIAM J. Sci. Comput. 31 (2008),
    Lemma 3.3: for σ = 2^k and |p| ≤ σ, q = fl(fl(σ + p) − σ) is a multiple of
    2⁻⁵³σ, and p − q is exact and at most 2⁻⁵³σ in magnitude) with
    σ_s = 2⁵³ g_s: before slice s the part's remainder is at most g_{s−1} (2^E
    for s = 1; the low part starts below 2^(E−53)), within σ_s.  The two
    parts' slices are multiples of g_s of at most 2^β + 1 units each, so their
    sum Q[s] is exact and at most 2^(β+1) + 2 units of g_s; the two remainders
    left after the last slice are exact floats, and ρ is the sum of their
    magnitudes, rounded up.  Raises ArithmeticError for values out of the
    range where the grids stay normal numbers.
    """
    if x.hi.size and not np.all(np.isfinite(x.hi)):
        raise ArithmeticError("a double-double operand is not finite")
    top = np.max(np.abs(x.hi), axis=0) if x.hi.shape[0] else np.zeros(x.hi.shape[1:])
    _, E = np.frexp(top)                         # top < 2^E (E = 0 for a zero column, which slices to 0)
    if np.any((top > 0) & ((E > 900) | (E < -800))):
        raise ArithmeticError("a double-double operand is out of the range of the sliced products")
    Q = np.empty((_SLICES,) + x.hi.shape)
    ph, pl = x.hi, x.lo
    with _quiet():
        for s in range(_SLICES):
            sigma = np.ldexp(1.0, E - _SLICE_BITS * (s + 1) + 53)
            qh = (sigma + ph) - sigma
            ql = (sigma + pl) - sigma
            ph = ph - qh
            pl = pl - ql
            Q[s] = qh + ql
        rho = (np.abs(ph) + np.abs(pl)) * (1 + 2.0**-52)
    return Q, rho


def _gram_block(A: DDBall, C: DDBall) -> DDBall:
    """AᵀC (ka × kc) for (m × ka) and (m × kc) balls, m ≤ :data:`_GRAM_ROWS`: slices' products by BLAS, exactly.

    With A = Σ_s Q_s + r_A and C = Σ_t R_t + r_C (:func:`_slices`), every entry
    of Q_sᵀ R_t is a sum of m products of integers of at most 2^(β+1) + 2 units
    of g_s g_t, and the pairs with one s + t share that grid; with
    S m (2^(β+1) + 2)² < 2⁵³ every partial sum of the S or fewer products of one
    s + t, taken as one product over the stacked rows, is an exactly
    representable multiple of it, so any BLAS order, blocking or FMA returns it
    exactly.  These 2S − 1 sums are added as balls (:func:`_add`, rigorous),
    smallest first.  The radius adds, per entry, the remainders'
    part |Ã|ᵀρ_C + ρ_Aᵀ|C̃| + ρ_Aᵀρ_C (Ã = A − r_A, |Ã| ≤ |hi|(1 + 2⁻⁵²) + ρ_A)
    and the balls' own radii Σ_i (|a_i| r_c + r_a |c_i| + r_a r_c) with
    |a_i| ≤ |hi|(1 + 2⁻⁵²): sums of nonnegative terms by BLAS, within γ_m of
    their value, so inflated by (1 + 2γ_m)(1 + 2⁻⁵⁰).
    """
    m = A.shape[0]
    QA, rhoA = _slices(A)
    QC, rhoC = (QA, rhoA) if C is A else _slices(C)
    S = _SLICES
    acc = None
    for total in range(2 * S - 2, -1, -1):          # the smallest terms first
        # Σ_s Q_sᵀ R_{total−s}: every term and partial sum an exact multiple of one grid, so float64 adds them exactly
        P = None
        for s in range(max(0, total - S + 1), min(S, total + 1)):
            t = QA[s].T @ QC[total - s]
            P = t if P is None else P + t
        P = DDBall(P)
        acc = P if acc is None else _add(acc, P)
    with _quiet():
        absA = np.abs(A.hi) * (1 + 2.0**-52)
        absC = np.abs(C.hi) * (1 + 2.0**-52)
        own = (absA.T @ (C.rad + rhoC) + (A.rad + rhoA).T @ absC + (A.rad + rhoA).T @ (C.rad + rhoC)
               + rhoA.T @ (C.rad + rhoC) + (A.rad + rhoA).T @ rhoC)
        gamma = m * _U / (1 - m * _U)
        extra = own * ((1 + 2 * gamma) * (1 + 2.0**-50)) * _K_MUL + _ETA * (m + 1)
    if not np.all(np.isfinite(extra)):
        raise ArithmeticError("a sliced product's bound overflowed")
    return _add(acc, DDBall(np.zeros_like(extra), None, extra))


def _slices_cost_more(A: DDBall, C: DDBall, products: int) -> bool:
    """Whether ``products`` ball products per row cost less than slicing A and C (about 40 array operations a column
    each against about 60 a product: measured, the slices pay from k(k+1)/2 products of k columns up)."""
    columns = A.shape[1] + (0 if C is A else C.shape[1])
    return products < 2 * columns


def _gram(A: DDBall, C: DDBall) -> DDBall:
    """AᵀC for (m × ka) and (m × kc) ball arrays: blocks of :func:`_gram_block`, their sums added as balls."""
    m = A.shape[0]
    if m < _GRAM_MIN_ROWS:
        return _sum(_mul(A[:, :, None], C[:, None, :]), 0)
    if _slices_cost_more(A, C, A.shape[1] * C.shape[1]):
        return _sum_products(A[:, :, None], C[:, None, :])
    blocks = [slice(s, min(s + _GRAM_ROWS, m)) for s in range(0, m, _GRAM_ROWS)]
    parts = []
    for b in blocks:
        Ab = A[b]
        parts.append(_gram_block(Ab, Ab if C is A else C[b]))
    return _sum_blocks(parts)


def pair_sums(sym, cross, k):
    """Upper triangle (np.triu_indices(k) order) of Σ_{(A, C) in sym} AᵀC + Σ_{(A, C) in cross} (AᵀC + CᵀA).

    Each A, C is an (n, k) ball array; a symmetric pair's product is taken for
    the upper triangle only and a cross pair's once for both of its terms
    (the products over the points in blocks, :func:`_sum_products`).
    """
    rows, cols = np.triu_indices(k)
    acc = None
    for A, C in sym:
        if _slices_cost_more(A, C, len(rows)):
            t = _sum_products(A, C, rows, cols)
        else:
            t = _gram(A, C)[rows, cols]
        acc = t if acc is None else _add(acc, t)
    for A, C in cross:
        T = _gram(A, C)
        t = _add(T[rows, cols], T[cols, rows])
        acc = t if acc is None else _add(acc, t)
    return acc


def outer_sum(A: DDBall) -> np.ndarray:
    """A Aᵀ for a (k, m) ball array, summed over m in one pass: a (k, k) object array of ball scalars."""
    k = A.shape[0]
    rows, cols = np.triu_indices(k)
    At = A.T                                      # points first: the tree sums contiguous halves
    S = _gram(At, At)[rows, cols]                 # the upper triangle of the sliced products
    out = np.empty((k, k), dtype=object)
    for i, (r, c) in enumerate(zip(rows, cols)):
        out[r, c] = out[c, r] = S[i]
    return out


def to_mpf(x: DDBall):
    """The exact midpoint hi + lo of a scalar ball as an mpf."""
    return mpmath.mp.make_mpf(libmp.mpf_add(libmp.from_float(float(x.hi)), libmp.from_float(float(x.lo))))


def mid_rad_mpf(x):
    """(midpoint, radius) of a scalar ball (or 0-d object holding one) as exact mpf numbers."""
    x = ddb(x)
    return to_mpf(x), mpmath.mp.make_mpf(libmp.from_float(float(x.rad)))


# --- the operations ------------------------------------------------------------------------
def _add(a: DDBall, b: DDBall) -> DDBall:
    with _quiet():
        return DDBall(*_add_arrays(a.hi, a.lo, a.rad, b.hi, b.lo, b.rad))


def _add_arrays(ah, al, ar, bh, bl, br):
    """The ball sum on the components (within :func:`_quiet`): (hi, lo, rad)."""
    s, e = _two_sum(ah, bh)
    t = al + bl
    w = e + t
    hi, lo = _two_sum(s, w)
    rad = (ar + br + _U * (np.abs(t) + np.abs(w))) * _K_ADD
    if not np.all(np.isfinite(rad)):            # an overflow of s makes w, and so rad, NaN
        raise ArithmeticError("a double-double sum overflowed")
    return hi, lo, rad


def _mul(a: DDBall, b: DDBall) -> DDBall:
    abs_a, abs_b = np.abs(a.hi), np.abs(b.hi)       # for the range check and the radius
    _check_abs_range(abs_a, abs_b)
    with _quiet():
        p, e = _two_prod(a.hi, b.hi)
        c = a.hi * b.lo + a.lo * b.hi
        w = e + c
        hi, lo = _two_sum(p, w)
        # with |lo| ≤ u|hi| for both operands the midpoint's error (a_l b_l dropped, four roundings) is at
        # most 8u²|a_h b_h|(1 + O(u)) ≤ 10u²|p|
        rad = ((_U * _U * 10) * np.abs(p) + abs_a * b.rad + abs_b * a.rad + a.rad * b.rad) * _K_MUL + _ETA
    if not np.all(np.isfinite(rad)):
        raise ArithmeticError("a double-double product overflowed")
    return DDBall(hi, lo, rad)


def _abs_upper(x: DDBall):
    """An upper bound of |value| over the ball."""
    return (np.abs(x.hi) + np.abs(x.lo) + x.rad) * _K_ADD


def _div(a: DDBall, b: DDBall) -> DDBall:
    with _quiet():
        # a lower bound of |b| over the ball: the 2⁻⁵⁰ margins exceed the three roundings
        low_b = np.abs(b.hi) * (1 - 2.0**-50) - (np.abs(b.lo) + b.rad) * (1 + 2.0**-50)
        if np.any(~(low_b > 0)):
            raise ArithmeticError("a double-double quotient by a ball that may contain 0")
        z1 = a.hi / b.hi
        r = _add(a, -_mul(DDBall(z1), b))
        z2 = (r.hi + r.lo) / b.hi
        zh, zl = _two_sum(z1, z2)
        z = DDBall(zh, zl)
        rho = _add(a, -_mul(z, b))
        rad = (_abs_upper(rho) / low_b) * _K_MUL + _ETA
    return DDBall(zh, zl, rad)


def dsqrt(x) -> DDBall:
    """√x; a ball reaching below 0 raises ArithmeticError."""
    x = ddb(x)
    with _quiet():
        # hi ≥ fl((|lo| + rad)(1 + 2⁻⁵⁰)) implies hi ≥ |lo| + rad exactly: the ball lies in [0, ∞)
        if np.any(~(x.hi >= (np.abs(x.lo) + x.rad) * (1 + 2.0**-50))):
            raise ArithmeticError("square root of a ball that reaches below 0")
        s = np.sqrt(x.hi)
        pos = s > 0
        safe = np.where(pos, s, 1.0)
        p, e = _two_prod(safe, safe)
        corr = ((x.hi - p) - e + x.lo) / (2 * safe)
        zh, zl = _two_sum(np.where(pos, s, 0.0), np.where(pos, corr, 0.0))
        z = DDBall(zh, zl)
        rho = _add(x, -_mul(z, z))
        zlow = (zh - np.abs(zl)) * (1 - 2.0**-50)
        rad_pos = (_abs_upper(rho) / np.where(pos, zlow, 1.0)) * _K_MUL + _ETA
        # a ball around 0 (x ≥ 0 on it): √x ∈ [0, √(|mid| + rad)]
        rad_zero = np.sqrt(_abs_upper(x)) * _K_MUL + _ETA
        if np.any(pos & ~(zlow > 0)):
            raise ArithmeticError("square root of a ball too close to 0")
        rad = np.where(pos, rad_pos, rad_zero)
    return DDBall(zh, zl, rad)


def _trig(x, fn) -> DDBall:
    x = ddb(x)
    out = np.empty((3, x.size))
    hi, lo, rad = x.hi.ravel(), x.lo.ravel(), x.rad.ravel()
    with mpmath.workprec(_TRIG_BITS):
        for i in range(x.size):
            m = mpmath.mp.make_mpf(libmp.mpf_add(libmp.from_float(float(hi[i])), libmp.from_float(float(lo[i]))))
            h, l, r = _split_mpf(fn(m))
            out[:, i] = h, l, (r + float(rad[i]) + _TRIG_ERR) * _K_ADD
    return DDBall(*(c.reshape(x.shape) for c in out))


def dsin(x) -> DDBall:
    return _trig(x, mpmath.sin)


def dcos(x) -> DDBall:
    return _trig(x, mpmath.cos)


def _sum(x: DDBall, axis=None) -> DDBall:
    if axis is None:
        x, axis = x.reshape(-1), 0
    if axis < 0:
        axis += x.ndim
    h, l, r = (np.moveaxis(c, axis, 0) for c in (x.hi, x.lo, x.rad))
    if h.shape[0] == 0:
        return DDBall(np.zeros(h.shape[1:]))
    # the pairwise tree of ball additions, on the components
    with _quiet():
        while h.shape[0] > 1:
            m = h.shape[0]
            half = m // 2
            ph, pl, pr = _add_arrays(h[:half], l[:half], r[:half], h[half:2 * half], l[half:2 * half], r[half:2 * half])
            if m % 2:
                ph, pl, pr = (np.concatenate([p, c[2 * half:]], axis=0) for p, c in ((ph, h), (pl, l), (pr, r)))
            h, l, r = ph, pl, pr
    return DDBall(h[0], l[0], r[0])


def _matmul(a: DDBall, b: DDBall) -> DDBall:
    if a.ndim == 0 or b.ndim == 0:
        raise ValueError("matmul: scalar operands are not allowed")
    if a.ndim > 2 or b.ndim > 2:
        raise ValueError("DDBall matmul supports 1-D and 2-D operands")
    if a.ndim == 1 and b.ndim == 1:
        return _sum_products(a, b)
    if b.ndim == 1:                      # (n, k) @ (k,)
        return _sum(_mul(a, b[None, :]), 1)
    if a.ndim == 1:                      # (k,) @ (k, m)
        return _sum_products(a[:, None], b)
    # the contracted axis first
    return _gram(a.T, b)


def _dot(a, b, out=None):
    if out is not None:
        raise TypeError("np.dot(out=) is not supported for balls")
    a, b = ddb(a), ddb(b)
    if a.ndim == 0 or b.ndim == 0:
        return _mul(a, b)
    return _matmul(a, b)


def _outer(a, b, out=None):
    if out is not None:
        raise TypeError("np.outer(out=) is not supported for balls")
    a, b = ddb(a).reshape(-1), ddb(b).reshape(-1)
    return _mul(a[:, None], b[None, :])


def _tensordot(a, b, axes=2):
    return tensordot_by_matmul(ddb(a), ddb(b), axes, _matmul)


def _stack(arrays, axis=0, out=None, **kw):
    if out is not None or kw:
        raise TypeError("np.stack options are not supported for balls")
    xs = [ddb(x) for x in arrays]
    return DDBall(*(np.stack([getattr(x, c) for x in xs], axis=axis) for c in ("hi", "lo", "rad")))


def _concatenate(arrays, axis=0, out=None, **kw):
    if out is not None or kw:
        raise TypeError("np.concatenate options are not supported for balls")
    xs = [ddb(x) for x in arrays]
    return DDBall(*(np.concatenate([getattr(x, c) for x in xs], axis=axis) for c in ("hi", "lo", "rad")))


def _einsum(subscripts, *operands, **kw):
    """Two-operand (or one-operand) ``np.einsum`` with explicit output: a broadcast product, then sums."""
    if kw or "->" not in subscripts or "." in subscripts:
        raise TypeError("only explicit einsum subscripts without options are supported for balls")
    ins, out = subscripts.replace(" ", "").split("->")
    terms = ins.split(",")
    if len(terms) != len(operands) or len(terms) > 2:
        raise TypeError("einsum on balls takes one or two operands")
    letters = []
    for t in terms:
        for c in t:
            if c not in letters:
                letters.append(c)
    full = []
    for t, op in zip(terms, operands):
        x = ddb(op)
        if len(set(t)) != len(t) or len(t) != x.ndim:
            raise TypeError("einsum on balls: repeated or mismatched indices")
        order = [t.index(c) for c in letters if c in t]
        x = x.transpose(*order)
        shape = []
        it = iter(x.shape)
        for c in letters:
            shape.append(next(it) if c in t else 1)
        full.append(x.reshape(*shape))
    prod = full[0] if len(full) == 1 else _mul(full[0], full[1])
    summed = [i for i, c in enumerate(letters) if c not in out]
    for i in reversed(summed):
        prod = _sum(prod, i)
    kept = [c for c in letters if c in out]
    return prod.transpose(*[kept.index(c) for c in out])


_FUNCTIONS = {
    np.einsum: _einsum,
    np.dot: _dot,
    np.outer: _outer,
    np.tensordot: _tensordot,
    np.stack: _stack,
    np.concatenate: _concatenate,
}


@dataclass(frozen=True, eq=False)
class _DDBackend:
    """The backend interface of :mod:`reference.numerics.arith` over :class:`DDBall`."""

    name: str = "ddb"
    dtype: object = object  # small parameter vectors stay object arrays of ball scalars
    #: sums of products over the points may be taken as a few array products (the order of a sum of
    #: balls changes only the radius, never whether the exact value is enclosed)
    pair_sums = staticmethod(lambda sym, cross, k: pair_sums(sym, cross, k))

    number = staticmethod(ddb)
    sqrt = staticmethod(dsqrt)
    sin = staticmethod(dsin)
    cos = staticmethod(dcos)

    def array(self, values) -> DDBall:
        return from_decimals(values)

    def zeros(self, shape) -> DDBall:
        return DDBall(np.zeros(shape))

    def square(self, x):
        return x**2


DDB = _DDBackend()


DDBall.outer_sum = lambda self: outer_sum(self)
