"""Screening the data points in float64: which of them can attain a maximum over the data.

The axis and plane separations (:mod:`reference.compare.measures`) take a
maximum over the data points, and their guaranteed bounds take it over boxes of
parameters as well.  Evaluating every point in ``mpmath.iv`` costs tens of
microseconds a point; here every point is first enclosed in float64 (numpy,
vectorised) with a rigorous a-priori error bound, and only the points that can
still be the maximiser somewhere in the box go on to ``mpmath.iv``.

**Why the maximum survives.**  Let each point's quantity q_i(x) (an axial
position, or the plane distance's numerator) be enclosed, for every parameter
set x in the box, by [l_i, h_i].  If h_j < max_k l_k, then for every x in the
box q_j(x) ≤ h_j < l_k ≤ q_k(x) for that k, so j is never the maximiser, and
``max_i q_i(x) = max_{i ∈ C} q_i(x)`` over the candidates
C = {i : h_i ≥ max_k l_k}.  The interval evaluation over C therefore encloses
the maximum over all points, everywhere in the box.  (The same holds for the
minimum with the roles of l and h exchanged.)  For the plane, the separation is
|num_i| / |n̂_R·n_T| with a denominator common to all points, so the
maximiser of the separation is the maximiser of |num_i|.

**The float64 enclosure.**  With the parameters' intervals written as balls
m ± r (:func:`reference.compare.fast.ball`) and each point as its nearest
double x̃ with |x − x̃| ≤ δ (double-double residue plus its bound),

.. math::
   |x\\cdot v - k - (\\tilde x\\cdot m_v - m_k)| \\le |\\tilde x|\\cdot r_v + r_k
     + \\delta\\cdot(|m_v| + r_v) + \\gamma_{d+1}(|\\tilde x|\\cdot|m_v| + |m_k|),

the last term being the rounding of the float64 dot product (Higham,
§3.1); the ends are rounded outward with ``nextafter``.  The balls of the
parameters enclose v and k independently (their correlation is dropped),
which only widens the screen.

**Many candidates.**  When more than :data:`MAX_EXACT` points remain (ties
on a grid, or a coarse submission whose box is wider than the spread of the
top values), the :data:`MAX_EXACT` with the largest upper ends are evaluated
in ``mpmath.iv`` and the others contribute their float64 upper ends to the
enclosure's upper end: still an enclosure, used only when it is wider than the
interval evaluation of the evaluated points by at most a millionth of that
width (else every candidate is evaluated).

References
----------
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM
2002, §3.1; docs/conventions.md, "Comparison measures" (the separations).
"""
from __future__ import annotations

import numpy as np

from .fast import _INFL, _TINY, ball, gamma
from .interval import GIV_CONTEXT

__all__ = ["MAX_EXACT", "Screen", "axial", "plane", "plane_reference"]

MAX_EXACT = 8


class Screen:
    """Float64 enclosures [lo_i, hi_i] of one quantity per point, valid over a whole parameter box."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo, self.hi = lo, hi

    def max_candidates(self) -> np.ndarray:
        """Indices that can be the maximiser: the :data:`MAX_EXACT` first by decreasing upper end, then the rest."""
        idx = np.flatnonzero(self.hi >= np.max(self.lo))
        return _first_sorted(idx, -self.hi[idx])

    def min_candidates(self) -> np.ndarray:
        """Indices that can be the minimiser: the :data:`MAX_EXACT` first by increasing lower end, then the rest."""
        idx = np.flatnonzero(self.lo <= np.min(self.hi))
        return _first_sorted(idx, self.lo[idx])


def _first_sorted(idx: np.ndarray, keys: np.ndarray, k: int = MAX_EXACT) -> np.ndarray:
    """``idx`` with its k smallest keys first, in the order of a stable sort, and the others after in index order.

    The first k are those a stable sort would put first (ties by position),
    without sorting all of them: only they are evaluated one by one, the rest
    enter by their largest float64 end.
    """
    if len(idx) <= 4 * k:
        return idx[np.argsort(keys, kind="stable")]
    kth = np.partition(keys, k - 1)[k - 1]
    below = keys < kth
    ties = np.flatnonzero(keys == kth)[: k - int(np.count_nonzero(below))]
    first = np.sort(np.concatenate([np.flatnonzero(below), ties]))
    first = first[np.argsort(keys[first], kind="stable")]
    rest = np.ones(len(idx), bool)
    rest[first] = False
    return np.concatenate([idx[first], idx[rest]])


def _affine(P, mv, rv, mk, rk, sign=1.0) -> Screen:
    """Enclosures of x_i·v + sign·k for v ∈ mv ± rv, k ∈ mk ± rk over the points of P."""
    X = P.hi
    aX, dX = P._memoised(("screen-magnitudes",), lambda: (np.abs(X), np.abs(P.lo) + P.err))
    mv, rv = np.asarray(mv), np.asarray(rv)
    val = X @ mv + sign * mk
    e = aX @ rv + rk + dX @ (np.abs(mv) + rv) + gamma(X.shape[1] + 1) * (aX @ np.abs(mv) + abs(mk))
    e = e * _INFL + _TINY
    with np.errstate(invalid="ignore"):
        lo = np.nextafter(val - e, -np.inf)
        hi = np.nextafter(val + e, np.inf)
    return Screen(np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi))


def _balls(xs):
    bs = [ball(x) for x in xs]
    return [b[0] for b in bs], [b[1] for b in bs]


def axial(P, R: dict) -> Screen:
    """The axial positions t_i = (p_i − a_R)·n̂_R, over R's box (an ``mpmath.iv`` geometry)."""
    from .measures import Arith

    I = Arith(GIV_CONTEXT)
    n = I.unit(R["dir"])
    k = I.dot(R["pos"], n)
    mv, rv = _balls(n)
    mk, rk = ball(k)
    return _affine(P, mv, rv, mk, rk, sign=-1.0)


def plane_reference(R: dict) -> tuple:
    """(n̂_R, a_R·n̂_R) over R's box: what :func:`plane` needs of the reference alone."""
    from .measures import Arith

    I = Arith(GIV_CONTEXT)
    nR = I.unit(R["dir"])
    return nR, I.dot(R["pos"], nR)


def plane(P, R: dict, T: dict, reference=None) -> tuple[Screen, list, object, object]:
    """|num_i| of the plane separation over the boxes of R and T, and the common denominator n̂_R·n_T.

    num_i = (f_i − a_T)·n_T with the foot f_i = p_i − ((p_i − a_R)·n̂_R) n̂_R is
    affine in p_i: num_i = p_i·w + k with w = n_T − (n̂_R·n_T) n̂_R and
    k = (a_R·n̂_R)(n̂_R·n_T) − a_T·n_T.  Returns the screen of |num_i| (as
    [max(lo, 0), hi] of the absolute value) and the intervals of w, k and the
    denominator, with which ``|p_i·w + k| / |den|`` encloses each point's
    separation in ``mpmath.iv`` the way the screen does in float64.
    ``reference``: :func:`plane_reference` of R, when already made.
    """
    from .measures import Arith

    I = Arith(GIV_CONTEXT)
    nR, kR = plane_reference(R) if reference is None else reference
    nT = T["dir"]
    den = I.dot(nR, nT)
    w = [t - den * r for t, r in zip(nT, nR)]
    k = kR * den - I.dot(T["pos"], nT)
    mv, rv = _balls(w)
    mk, rk = ball(k)
    s = _affine(P, mv, rv, mk, rk)
    mag = np.maximum(np.abs(s.lo), np.abs(s.hi))
    mig = np.where((s.lo > 0) | (s.hi < 0), np.minimum(np.abs(s.lo), np.abs(s.hi)), 0.0)
    return Screen(mig, mag), w, k, den
