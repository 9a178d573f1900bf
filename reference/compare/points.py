"""A dataset's points read once for any number of comparisons.

:func:`prepare` does the per-dataset work of :func:`reference.compare.compare`
ahead of time: reading the decimal strings, the exact frame origin c0 (the
rounded data centroid), the exactly centred decimals, their exact sums (the
cone's centroid), and their double-double copies for the vectorised paths.
Conversions to mpmath numbers and intervals happen per point and on demand
(only the points that can attain a maximum need them), and are kept.

A :class:`PreparedPoints` can be passed to ``compare`` in place of the raw
rows; the result is the same.  A service keeps them in a small cache keyed by
the dataset's points hash.
"""
from __future__ import annotations

import threading
from decimal import Decimal, Inexact, localcontext

import flint
import numpy as np
from mpmath import iv, mp

from ..numerics.arith import arb_precision
from ..errors import InputError, a_or_an
from ..fitting.fit import prepare_points
from .fast import DD, decimals_to_dd
from .submission import FEATURE_SPECS

__all__ = ["PreparedPoints", "prepare"]


class PreparedPoints:
    """The points of one dataset, read, centred and converted (see :func:`prepare`)."""

    def __init__(self, dim, coordinates, rows, c0):
        self.dim = dim
        self.coordinates = coordinates
        self.rows = rows            # exact decimals: centred (cartesian) or the range rows (polar)
        self.c0 = c0
        self.n = len(rows)
        self._memo: dict = {}
        self._lock = threading.Lock()
        if coordinates == "cartesian":
            with localcontext() as ctx:
                ctx.prec = 10000
                ctx.traps[Inexact] = True
                self.sums = [sum((r[j] for r in rows), Decimal(0)) for j in range(dim)]
            self.hi, self.lo, self.err = decimals_to_dd(rows, dim)
        else:
            self.sums = None
            self.hi = self.lo = self.err = None

    def _memoised(self, key, make):
        v = self._memo.get(key)
        if v is None:
            v = make()
            with self._lock:
                self._memo[key] = v
        return v

    def mp_points(self, idx=None):
        """The points in mpmath at the current precision (all, or those at ``idx``), Cartesian and centred."""
        if self.coordinates == "polar":
            allp = self._memoised(("mp-all", mp.prec), lambda: _polar(self.rows, mp))
            return allp if idx is None else [allp[i] for i in idx]
        if idx is None:
            return self._memoised(("mp-all", mp.prec), lambda: [[mp.mpf(str(x)) for x in r] for r in self.rows])
        return [self._memoised(("mp", i, mp.prec), lambda i=i: [mp.mpf(str(x)) for x in self.rows[i]])
                for i in idx]

    def iv_points(self, idx):
        """The points at ``idx`` as ``mpmath.iv`` enclosures of the exact centred decimals (Cartesian only)."""
        return [self._memoised(("iv", i, iv.prec), lambda i=i: [iv.mpf(str(x)) for x in self.rows[i]])
                for i in idx]

    def columns(self):
        """The centred points as double-double columns (one :class:`DD` of n values per coordinate)."""
        if self.coordinates == "cartesian":
            return [DD(self.hi[:, j], self.lo[:, j], self.err[:, j]) for j in range(self.dim)]

        def make():
            pts = self.mp_points()
            rel = float(mp.mpf(2) ** (12 - mp.prec))    # the mpmath evaluation of cos, sin and products
            cols = []
            for j in range(self.dim):
                dd = [DD.from_mpf(p[j], rel) for p in pts]
                cols.append(DD(np.array([d.hi for d in dd]), np.array([d.lo for d in dd]),
                               np.array([d.err for d in dd])))
            return cols
        return self._memoised(("dd-polar", mp.prec), make)

    def exact_points(self):
        """The centred points exactly: the decimals (Cartesian), or Arb balls at 240 bits of the range readings'
        Cartesian coordinates (polar), for sums that need more than double-double."""
        if self.coordinates == "cartesian":
            return self.rows

        def make():
            out = []
            with arb_precision(240):
                for d, phi, theta in self.rows:
                    d, phi, theta = (flint.arb(flint.fmpq(*x.as_integer_ratio())) for x in (d, phi, theta))
                    ct = theta.cos()
                    out.append([d * phi.cos() * ct, d * phi.sin() * ct, d * theta.sin()])
            return out
        return self._memoised(("arb-polar",), make)

    def centroid(self, B):
        """The exact centroid of the centred points in ``B``'s arithmetic (enclosed in intervals); made once per
        arithmetic and precision."""
        key = ("centroid", B.interval, getattr(B, "fast", False), B.ctx.prec)
        return list(self._memoised(key, lambda: [B.num(s) / self.n for s in self.sums]))


def _polar(rows, ctx):
    out = []
    for d, phi, theta in rows:
        d, phi, theta = ctx.mpf(str(d)), ctx.mpf(str(phi)), ctx.mpf(str(theta))
        ct = ctx.cos(theta)
        out.append([d * ctx.cos(phi) * ct, d * ctx.sin(phi) * ct, d * ctx.sin(theta)])
    return out


def prepare(feature: str, points, *, coordinates: str = "cartesian") -> PreparedPoints:
    """Read a dataset's points once for comparisons of ``feature`` (same checks and sentences as ``compare``).

    Cartesian rows are centred on c0, the data centroid rounded to a short
    decimal, exactly (decimal arithmetic with a trap on inexact results); range
    rows (d, φ, θ) of a scanner keep the scanner's frame (c0 = 0).
    """
    from ..geometry import NDIM_FEATURES

    if feature in NDIM_FEATURES:                     # issue 15: the points' width is the dimension
        if coordinates != "cartesian":
            raise InputError(f"{a_or_an(feature)} compares Cartesian points, not {coordinates!r} rows")
        try:
            dim = len(list(points)[0])
        except (TypeError, IndexError):
            raise InputError("the points must be a non-empty list of coordinate rows") from None
        dec, c0, centred, _ = prepare_points(points, dim, centre=True)
        return PreparedPoints(dim, "cartesian", centred, c0)
    if feature not in FEATURE_SPECS:
        raise InputError(f"unknown feature {feature!r}; known features: {', '.join(sorted(FEATURE_SPECS))}")
    if coordinates not in ("cartesian", "polar") or (coordinates == "polar" and feature != "sphere"):
        raise InputError(f"the coordinates {coordinates!r} are not available for comparing {a_or_an(feature)}")
    dim = FEATURE_SPECS[feature][0]
    dec, c0, centred, _ = prepare_points(points, dim, centre=coordinates == "cartesian")
    if coordinates == "polar":
        return PreparedPoints(dim, "polar", dec, [Decimal(0)] * 3)
    return PreparedPoints(dim, "cartesian", centred, c0)
