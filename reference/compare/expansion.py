"""The objective excess of an axis feature, a 3D circle, a torus or range data from per-dataset derivatives at R.

:mod:`reference.compare.taylor` does this for the distance ‖x − a‖ − r with
hand-made moments; here the same idea is carried to every other feature whose
distance is smooth in its written parameters, with the derivatives made by
forward differentiation (jets) of one distance formula.

Let q be the written parameters of the reference R and of the submission T in
the same names (a cylinder's point, direction and radius: seven numbers; the
direction is used through n/‖n‖, so any length will do), δ = q_T − q_R exactly
(decimal arithmetic), and f(t) = E(q_R + tδ) with E = Σ_i d_i(q)².  By Taylor's
theorem with the integral remainder,

.. math::
   E_T - E_R = f'(0) + \\int_0^1 (1 - t) f''(t)\\,dt
             \\in g^T δ + \\tfrac12\\, δ^T H(\\mathcal B)\\, δ ,

where g = ∇E(q_R) = Σ_i 2 d_i ∇d_i is the gradient at R and H(𝓑) an interval
enclosure of the Hessian ∇²E = Σ_i 2(∇d_i ∇d_iᵀ + d_i ∇²d_i) over a box 𝓑
around q_R that contains the whole segment (∫(1 − t) f''(t) dt lies between
½ min f'' and ½ max f'' because 1 − t ≥ 0).  Both are made once per dataset
and reference and kept with the prepared points:

* H(𝓑) in float64 interval arithmetic with outward rounding
  (:mod:`reference.numerics.fastiv`), the points enclosed from their exact
  decimals, the parameters as the intervals of 𝓑 (a relative half-width
  :data:`BOX` of each parameter's scale): second-order jets over every point
  at numpy speed.  Where a distance is not smooth somewhere in 𝓑 (a square root
  whose argument reaches 0, a scan ray whose hit or miss the box does not
  decide) the enclosure is not finite or not made, and the caller sums over
  the points instead.
* g first in double-double with running error bounds
  (:mod:`reference.compare.fast`), enough for a submission that differs from R
  in the 16th digit.  It nearly vanishes at the reference (R is the minimiser
  to its last digit), so for a submission equal to R to 30 digits or more its
  double-double error outweighs ½δᵀHδ; :func:`expansion` with ``previous``
  then sums it in Arb ball arithmetic at 240 bits from the exact points
  (first-order jets over numpy object arrays of python-flint balls), and
  encloses H over a second, fine box (:data:`FINE_BOX`), where the width of
  H(𝓑) is that of its float64 rounding alone, so that the six printed digits
  of such a tiny excess settle.

Per submission the excess is then a few dozen ball operations, whatever the
number of points; the bound is an enclosure for the data as published.  The
submission is used in R's names and convention only, with a direction's sign
turned toward R's where the sign is free (an exact negation), and only when δ
lies in 𝓑.

The distances are those of :func:`reference.compare.measures.distances`
(seed 002, §4 and §7–8: cylinder, cone, 3D circle, torus; the projected 3D
circle's two stages h and ρ − r) and, for range data, the scan-ray errors of
seed 000, eq. 3.1.3–3.1.4, each ray on the branch that the whole box gives it.

References
----------
Taylor's theorem with the integral form of the remainder (Apostol, *Calculus* I,
§7.5); L. B. Rall, *Automatic Differentiation: Techniques and Applications*,
LNCS 120 (1981) (forward differentiation, second order); R. E. Moore,
R. B. Kearfott, M. J. Cloud, *Introduction to Interval Analysis*, SIAM 2009,
§6 (interval enclosures of derivatives over a box).
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal, Inexact, InvalidOperation, localcontext

import flint
import numpy as np
from mpmath import iv, mp

from ..numerics import fastiv as FV
from ..numerics.arith import arb_mid_rad, arb_precision
from . import fast as F

__all__ = ["CASES", "BOX", "Expansion", "expansion", "parameter_delta", "excess"]

#: (feature, criterion) pairs this module covers
CASES = {("cylinder", "orthogonal"), ("cone", "orthogonal"), ("circle3d", "orthogonal"),
         ("circle3d", "projected"), ("torus", "orthogonal"), ("sphere", "directional")}

#: the box's half-width, relative to each parameter's scale (float64 and last-digit results lie far inside)
BOX = 2.0**-40
#: the second, fine box of the precise expansion (results equal to R to some 20 digits or more): there H(𝓑) is as
#: narrow as its float64 rounding, so the printed digits of a tiny excess settle
FINE_BOX = 2.0**-64

_ARB_PREC = 240
# the written names, in order, of each feature's parameters (the canonical ones)
_NAMES = {"cylinder": ("point", "direction", "radius"),
          "cone": ("point", "direction", "radius", "apex_angle_deg"),
          "circle3d": ("center", "normal", "radius"),
          "torus": ("center", "normal", "major_radius", "minor_radius"),
          "sphere": ("center", "radius")}
_POSITIONS = ("point", "center")
_FREE_SIGN = ("cylinder", "circle3d", "torus")    # d depends on the direction's line, not its sense


# --- jets: a value with its gradient and (second order) Hessian in the parameters, sparse ------------------------
class Jet:
    """A value with its first (and, when ``h`` is a dict, second) derivatives; absent entries are zero.

    ``g`` maps a parameter index to ∂v/∂q_j, ``h`` an index pair j ≤ k to
    ∂²v/∂q_j∂q_k.  The values are anything with ``+ − * /`` (numbers, numpy
    object arrays of balls, double-double or interval arrays).
    """

    __slots__ = ("v", "g", "h")

    def __init__(self, v, g=None, h=None):
        self.v, self.g, self.h = v, g if g is not None else {}, h

    def _lift(self, y):
        return y if isinstance(y, Jet) else Jet(y, {}, {} if self.h is not None else None)

    def __add__(self, y):
        y = self._lift(y)
        return Jet(self.v + y.v, _merge(self.g, y.g, 1), None if self.h is None else _merge(self.h, y.h, 1))

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.v, {j: -x for j, x in self.g.items()},
                   None if self.h is None else {j: -x for j, x in self.h.items()})

    def __sub__(self, y):
        y = self._lift(y)
        return Jet(self.v - y.v, _merge(self.g, y.g, -1), None if self.h is None else _merge(self.h, y.h, -1))

    def __rsub__(self, y):
        return self._lift(y) - self

    def __mul__(self, y):
        if not isinstance(y, Jet):
            return Jet(self.v * y, {j: x * y for j, x in self.g.items()},
                       None if self.h is None else {j: x * y for j, x in self.h.items()})
        a, b = self, y
        g = {}
        for j, x in a.g.items():
            g[j] = x * b.v
        for j, x in b.g.items():
            g[j] = g[j] + a.v * x if j in g else a.v * x
        h = None
        if a.h is not None:
            h = {}
            for jk, x in a.h.items():
                h[jk] = x * b.v
            for jk, x in b.h.items():
                h[jk] = h[jk] + a.v * x if jk in h else a.v * x
            for j, x in a.g.items():
                for k, z in b.g.items():
                    t = x * z
                    if j == k:
                        t = t + t
                    key = (j, k) if j <= k else (k, j)
                    h[key] = h[key] + t if key in h else t
        return Jet(a.v * b.v, g, h)

    __rmul__ = __mul__

    def __truediv__(self, y):
        if not isinstance(y, Jet):
            return self * (1 / y)
        return self * y.reciprocal()

    def reciprocal(self):
        r = 1 / self.v
        f1 = -(r * r)
        return self._chain(r, f1, None if self.h is None else -2 * f1 * r)

    def _chain(self, f0, f1, f2):
        """φ(self) from φ, φ′ and φ″ at the value."""
        g = {j: f1 * x for j, x in self.g.items()}
        h = None
        if self.h is not None:
            h = {jk: f1 * x for jk, x in self.h.items()}
            keys = sorted(self.g)
            for a, j in enumerate(keys):
                for k in keys[a:]:
                    t = f2 * (self.g[j] * self.g[k])
                    h[(j, k)] = h[(j, k)] + t if (j, k) in h else t
        return Jet(f0, g, h)


def _merge(a, b, sign):
    out = dict(a)
    for k, x in b.items():
        if k in out:
            out[k] = out[k] + x if sign > 0 else out[k] - x
        else:
            out[k] = x if sign > 0 else -x
    return out


def _sqrt(x: Jet, B) -> Jet:
    s = B.sqrt(x.v)
    f1 = 0.5 / s
    return x._chain(s, f1, None if x.h is None else -(f1 * f1) / s)


def _cos_sin(x: Jet, B):
    c, s = B.cos_sin(x.v)
    second = x.h is not None
    return x._chain(c, -s, -c if second else None), x._chain(s, c, -s if second else None)


def _dot(u, v):
    out = u[0] * v[0]
    for a, b in zip(u[1:], v[1:]):
        out = out + a * b
    return out


# --- the three arithmetics ---------------------------------------------------------------------------------------
class _DDB:
    """Double-double with error bounds (:class:`reference.compare.fast.DD`): the gradient, cheaply."""

    def __init__(self, rel):
        self.rel = rel
        self.raw = {}           # the parameters' decimals, by name (the cone's angle)

    def num(self, d):
        return F.DD.from_mpf(mp.mpf(d) if not isinstance(d, Decimal) else _mpf(d), self.rel)

    def sqrt(self, x):
        return x.sqrt()

    def cos_sin(self, x):
        raise ValueError("no double-double cosine")      # the cone's angle is made in mpmath (``angle``)

    def angle(self, deg):
        b = _mpf(deg) * mp.pi / 360
        return self.num(mp.cos(b)), self.num(mp.sin(b)), self.num(mp.pi / 360)

    def take(self, x, idx):
        return F.take(x, idx) if isinstance(x, F.DD) else x

    def total(self, x, n):
        if not isinstance(x, F.DD):
            return _exact_arb(x) * n
        if np.ndim(x.hi) == 0:
            return _dd_ball(x) * n
        return _dd_ball(x.sum())

    def ball(self, x):
        return _dd_ball(x) if isinstance(x, F.DD) else _exact_arb(x)


class _FIVB:
    """Float64 intervals with outward rounding: the Hessian over the box."""

    def num(self, d):
        return FV.fiv(d)

    def sqrt(self, x):
        return FV.fsqrt(x)

    def cos_sin(self, x):
        return FV.fcos_sin(x)

    def pi360(self):
        return FV.fiv(iv.pi) / 360

    def take(self, x, idx):
        return x[idx] if isinstance(x, FV.FIV) and x.ndim else x

    def total(self, x, n):
        if not isinstance(x, FV.FIV):
            return _exact_arb(x) * n
        if x.ndim == 0:
            return _fiv_ball(x) * n
        return _fiv_ball(x.sum())

    def ball(self, x):
        return _fiv_ball(x) if isinstance(x, FV.FIV) else _exact_arb(x)


_arb_sqrt = np.frompyfunc(lambda x: x.sqrt(), 1, 1)


class _ArbB:
    """Arb balls (python-flint) at 240 bits, over numpy object arrays: the gradient, precisely."""

    def num(self, d):
        return _exact_arb(d)

    def sqrt(self, x):
        return _arb_sqrt(x) if isinstance(x, np.ndarray) else x.sqrt()

    def cos_sin(self, x):
        return x.cos(), x.sin()

    def pi360(self):
        return flint.arb.pi() / 360

    def take(self, x, idx):
        return x[idx] if isinstance(x, np.ndarray) else x

    def total(self, x, n):
        if isinstance(x, np.ndarray):
            return sum(x.tolist(), flint.arb(0))
        return flint.arb(x) * n

    def ball(self, x):
        return flint.arb(x)


def _mpf(d: Decimal):
    return mp.mpf(str(d))


def _exact_arb(x):
    if isinstance(x, flint.arb):
        return x
    if isinstance(x, Decimal):
        return flint.arb(flint.fmpq(*x.as_integer_ratio()))
    if isinstance(x, int):
        return flint.arb(x)
    return flint.arb(float(x))      # a float, exactly


def _dd_ball(x):
    return flint.arb(float(x.hi)) + flint.arb(float(x.lo)) + flint.arb(0, float(x.err) * (1 + 2.0**-40))


def _fiv_ball(x):
    lo, hi = float(x.lo), float(x.hi)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return flint.arb(0, float("inf"))
    return flint.arb(lo).union(flint.arb(hi))


# --- the distances ------------------------------------------------------------------------------------------------
def _layout(feature, values):
    """[(name, component or None)] of the flattened parameters."""
    out = []
    for name in _NAMES[feature]:
        v = values[name]
        out.extend((name, i) for i in range(len(v))) if isinstance(v, list) else out.append((name, None))
    return out


def _pieces(feature, criterion, q, X, B, origin, branches=None):
    """Per stage, a list of jets over the points whose squares sum to the stage's d² (for range data, over the
    subsets of scan rays that hit and that miss)."""
    if criterion == "directional":
        c, R = q["center"], q["radius"]
        U = [x - o for x, o in zip(c, origin)]
        out = []
        for idx in branches:
            if idx.size == 0:
                continue
            Xs = [B.take(x, idx) for x in X]
            w = [x - o for x, o in zip(Xs, origin)]
            dist = B.sqrt(_dot(w, w))
            A = [x / dist for x in w]
            p = _dot(U, A)
            V = [u - p * a for u, a in zip(U, A)]
            q2 = _dot(V, V)
            if idx is branches[0]:        # the rays that hit: e = p − √(R² − q²) − d
                out.append(p - _sqrt(R * R - q2, B) - dist)
            else:                         # those that miss: e² = (p − d)² + (q − R)²
                out.extend((p - dist, _sqrt(q2, B) - R))
        return [out]
    a = q["point"] if "point" in q else q["center"]
    n = q["direction"] if "direction" in q else q["normal"]
    inv = _sqrt(_dot(n, n), B).reciprocal()
    nh = [x * inv for x in n]
    u = [y._lift(x) - y for x, y in zip(X, a)]
    h = _dot(u, nh)
    rho = _sqrt(_dot(u, u) - h * h, B)
    if feature == "cylinder":
        return [[rho - q["radius"]]]
    if feature == "cone":
        if isinstance(B, _DDB):
            cb, sb, k = B.angle(B.raw["apex_angle_deg"])
            # β's derivatives (its value is not needed): cos β and sin β from their mpmath values at β_R
            beta = Jet(0, {j: x * k for j, x in q["apex_angle_deg"].g.items()}, None)
            cb, sb = beta._chain(cb, -sb, None), beta._chain(sb, cb, None)
        else:
            cb, sb = _cos_sin(q["apex_angle_deg"] * B.pi360(), B)
        return [[rho * cb - h * sb - q["radius"] * cb]]
    e = rho - q["radius"] if feature == "circle3d" else rho - q["major_radius"]
    if feature == "circle3d" and criterion == "projected":
        return [[h], [e]]
    if feature == "circle3d":
        return [[h, e]]           # d² = h² + e²: no square root, smooth where d vanishes
    return [[_sqrt(h * h + e * e, B) - q["minor_radius"]]]


def _jets(feature, values, layout, B, second, box=None):
    """The parameters as jets: value (a point, or the box's interval), the unit gradient."""
    q = {}
    for j, (name, i) in enumerate(layout):
        x = values[name] if i is None else values[name][i]
        v = B.num(x) if box is None else B.num(x) + FV.FIV(-box[j], box[j])
        jet = Jet(v, {j: 1}, {} if second else None)
        if isinstance(B, _DDB):
            B.raw[name] = values[name]
        if i is None:
            q[name] = jet
        else:
            q.setdefault(name, []).append(jet)
    return q


@dataclass(frozen=True)
class Expansion:
    """Per stage the gradient g (balls) and the Hessian over the box H(𝓑) (balls, j ≤ k) of E at R."""

    layout: tuple
    gradient: tuple         # per stage: tuple of p balls
    boxes: tuple            # ((half-width per parameter, per stage {(j, k): ball}), ...), the smallest box first


def _box(feature, values, layout, P, rel_width):
    """Half-widths of 𝓑: ``rel_width`` times each parameter's scale (a position's includes the data's extent)."""
    if P.coordinates == "cartesian":
        reach = float(max(np.max(np.abs(P.hi)), 1e-300))
    else:
        reach = float(max(abs(r[0]) for r in P.rows))
    out = []
    for name, i in layout:
        v = values[name]
        s = max(abs(float(x)) for x in v) if isinstance(v, list) else abs(float(v))
        if name in _POSITIONS:
            s = max(s, reach)
        out.append(rel_width * s if s > 0 else rel_width)
    return tuple(out)


def _centred_values(feature, values, c0):
    out = {}
    for name in _NAMES[feature]:
        v = values[name]
        if name in _POSITIONS:
            with localcontext() as ctx:
                ctx.prec = 10000
                ctx.traps[Inexact] = True
                v = [x - c for x, c in zip(v, c0)]
        out[name] = v
    return out


def _branches(q_box, X_box, origin_box, n):
    """The hit and miss rays as index arrays, each certain over the whole box; None when a ray is undecided."""
    c, R = [x.v for x in q_box["center"]], q_box["radius"].v
    U = [x - o for x, o in zip(c, origin_box)]
    w = [x - o for x, o in zip(X_box, origin_box)]
    dist = FV.fsqrt(_dot(w, w))
    A = [x / dist for x in w]
    p = _dot(U, A)
    V = [u - p * a for u, a in zip(U, A)]
    S2 = R * R - _dot(V, V)
    hit, miss = S2.lo > 0, S2.hi < 0
    if not np.all(hit | miss):
        return None
    return np.flatnonzero(hit), np.flatnonzero(miss)


def _sums(stages, B, n, p, second):
    """Per stage Σ 2 d ∇d (and Σ 2(∇d∇dᵀ + d∇²d)) over the pieces, as balls."""
    grads, hessians = [], []
    for pieces in stages:
        g = [flint.arb(0)] * p
        H = {}
        for d in pieces:
            m = _size(d.v, n)
            for j, x in d.g.items():
                g[j] += 2 * B.total(d.v * x, m)
            if second:
                terms = {}
                keys = sorted(d.g)
                for a, j in enumerate(keys):
                    for k in keys[a:]:
                        terms[(j, k)] = d.g[j] * d.g[k]
                for jk, x in d.h.items():
                    t = d.v * x
                    terms[jk] = terms[jk] + t if jk in terms else t
                for jk, x in terms.items():
                    H[jk] = H.get(jk, flint.arb(0)) + 2 * B.total(x, m)
        grads.append(tuple(g))
        hessians.append(H)
    return tuple(grads), tuple(hessians)


def _size(v, n):
    if isinstance(v, F.DD):
        return np.size(v.hi)
    if isinstance(v, (FV.FIV, np.ndarray)):
        return v.size
    return n


def expansion(feature, criterion, R, P, rel, previous=None, precise=False):
    """(:class:`Expansion` of E at the reference ``R`` (parsed) over the prepared points ``P``, scan-ray branches), or None.

    ``rel`` is the relative rounding of the mpmath numbers the double-double
    gradient starts from.  With ``precise`` (and the ``previous`` expansion,
    whose box and Hessian are kept) the gradient is summed in Arb at 240 bits
    from the exact points.  None when the distance is not smooth over the
    box, or R is not in the canonical names.  The branches are (hit, miss)
    index arrays of the scan rays for range data (else None).
    """
    if (feature, criterion) not in CASES or tuple(R.names) != _NAMES[feature] or R.convention != "fitref":
        return None
    values = _centred_values(feature, R.values, P.c0)
    layout = tuple(_layout(feature, values))
    p = len(layout)
    origin = [-c for c in P.c0]
    with arb_precision(_ARB_PREC), np.errstate(all="ignore"):
        if previous is None:
            made = _box_hessian(feature, criterion, values, layout, P, origin, BOX, None)
            if made is None:
                return None
            box, hessian, branches = made
            DB = _DDB(rel)
            qd = _jets(feature, values, layout, DB, False)
            grads, _ = _sums(_pieces(feature, criterion, qd, P.columns(), DB, [DB.num(o) for o in origin],
                                     branches), DB, P.n, p, False)
            return Expansion(layout, grads, ((box, hessian),)), branches
        prev, branches = previous
        AB = _ArbB()
        qa = _jets(feature, values, layout, AB, False)
        grads, _ = _sums(_pieces(feature, criterion, qa, _arb_points(P), AB, [AB.num(o) for o in origin],
                                 branches), AB, P.n, p, False)
        fine = _box_hessian(feature, criterion, values, layout, P, origin, FINE_BOX, branches)
        boxes = prev.boxes if fine is None else ((fine[0], fine[1]),) + prev.boxes
        return Expansion(prev.layout, grads, boxes), branches


def _box_hessian(feature, criterion, values, layout, P, origin, rel_width, branches):
    """(half-widths, per stage H(𝓑) as balls, scan-ray branches) over the box of ``rel_width``, or None."""
    box = _box(feature, values, layout, P, rel_width)
    FB = _FIVB()
    X = _fiv_points(P)
    qb = _jets(feature, values, layout, FB, True, box)
    ob = [FB.num(o) for o in origin]
    if criterion == "directional":
        found = _branches(qb, X, ob, P.n)
        if found is None:
            return None
        if branches is not None and not all(np.array_equal(a, b) for a, b in zip(found, branches)):
            return None
        branches = found
    try:
        stages = _pieces(feature, criterion, qb, X, FB, ob, branches)
    except ValueError:          # a square root reaching below 0 somewhere in the box
        return None
    _, hessian = _sums(stages, FB, P.n, len(layout), True)
    if not all(x.is_finite() for H in hessian for x in H.values()):
        return None
    return box, hessian, branches


def _fiv_points(P):
    if P.coordinates == "cartesian":
        X = FV.from_decimals(P.rows)
        return [X[:, j] for j in range(P.dim)]
    pts = P.exact_points()
    lo = np.array([[float(x.lower()) for x in r] for r in pts])
    hi = np.array([[float(x.upper()) for x in r] for r in pts])
    lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
    return [FV.FIV(lo[:, j], hi[:, j]) for j in range(P.dim)]


def _arb_points(P):
    pts = P.exact_points()
    cols = []
    for j in range(P.dim):
        col = np.empty(P.n, dtype=object)
        col[:] = [_exact_arb(r[j]) for r in pts]
        cols.append(col)
    return cols


def parameter_delta(feature, R, T):
    """q_T − q_R (exact decimals, flattened in the layout's order), or None when T is not in R's names and convention
    or the differences are not exact within 1000 digits.  A direction whose sign is free is first turned toward R's."""
    if tuple(T.names) != tuple(R.names) or T.convention != R.convention or tuple(R.names) != _NAMES.get(feature):
        return None
    with localcontext() as ctx:
        ctx.prec = 1000
        ctx.traps[Inexact] = True
        try:
            tv = dict(T.values)
            for name in ("direction", "normal"):
                if name in tv and feature in _FREE_SIGN and sum(a * b for a, b in zip(tv[name], R.values[name])) < 0:
                    tv[name] = [-x for x in tv[name]]
            out = []
            for name in _NAMES[feature]:
                t, r = tv[name], R.values[name]
                if isinstance(r, list):
                    out.extend(a - b for a, b in zip(t, r))
                else:
                    out.append(t - r)
            return out
        except (Inexact, InvalidOperation, TypeError):
            return None


def excess(X: Expansion, delta, stage: int):
    """E_T − E_R of one stage enclosed as ``(value, error bound, the gradient's part of the bound)`` mpmath numbers,
    from the smallest box that holds the segment from R to T; None when δ leaves every box."""
    for box, hessian in X.boxes:
        with localcontext() as ctx:
            ctx.prec = 100
            if all(abs(d) <= Decimal(w) * Decimal("0.999") for d, w in zip(delta, box)):
                break
    else:
        return None
    with arb_precision(_ARB_PREC):
        dl = [_exact_arb(d) for d in delta]
        first = sum((g * d for g, d, x in zip(X.gradient[stage], dl, delta) if x != 0), flint.arb(0))
        second = flint.arb(0)
        for (j, k), h in hessian[stage].items():
            if delta[j] == 0 or delta[k] == 0:
                continue
            second += h * dl[j] * dl[k] * (1 if j == k else 2)
        total = first + second / 2
        if not total.is_finite():
            return None
        value, err = arb_mid_rad(total)
        return value, err, arb_mid_rad(first.rad())[0]
