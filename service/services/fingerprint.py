"""Fingerprints of point sets, so that ``POST /v1/fits`` is no oracle for the blind datasets of an open test run.

A participant who posts a blind dataset's points to the fit route gets the hidden reference; so would one who
posts them shifted by 1e-9, reordered, rotated, or with a point dropped.  The exact points hash stops only the
first.  The fingerprint here stops them all: for every point, the distances to its two nearest neighbours,
rounded to ``GRID`` data units and hashed.  Distances do not change under a translation, a rotation or a
reordering; a perturbation far below the grid moves a rounded distance only when it lies within the perturbation
of a rounding boundary (a chance of 2·1e-9/1e-3 per distance for a shift of 1e-9); dropping a point changes the
signatures of the few points that had it as a neighbour.  Two point sets are "the same data" when at least half
of the smaller one's distinct signatures are shared (and at least 3).

Polar range readings are turned into Cartesian points first, so that posting a scan as x, y, z does not evade it.
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

__all__ = ["GRID", "NEIGHBOURS", "signatures", "same_data"]

GRID = 1e-3          # data units (mm): the coordinates are published to 5 decimals, so well above their rounding
NEIGHBOURS = 2
MIN_SHARED = 3
SHARED_FRACTION = 0.5


def _cartesian(points, coordinates: str) -> np.ndarray:
    rows = [[float(x) for x in row] for row in points]
    if coordinates == "polar":
        rows = [[d * math.cos(t) * math.cos(p), d * math.cos(t) * math.sin(p), d * math.sin(t)] for d, p, t in rows]
    return np.asarray(rows, dtype=float)


def signatures(points, coordinates: str = "cartesian") -> set[str]:
    """The distinct per-point signatures of a point set (empty for fewer than 3 points or non-finite values)."""
    from scipy.spatial import cKDTree

    try:
        P = _cartesian(points, coordinates)
    except (TypeError, ValueError):
        return set()
    if P.ndim != 2 or len(P) <= NEIGHBOURS or not np.all(np.isfinite(P)):
        return set()
    dist, _ = cKDTree(P).query(P, k=NEIGHBOURS + 1)
    q = np.rint(dist[:, 1:] / GRID).astype(np.int64)
    return {hashlib.sha256(",".join(map(str, row)).encode()).hexdigest()[:16] for row in q.tolist()}


def same_data(shared: int, n_query: int, n_dataset: int) -> bool:
    """Whether ``shared`` common signatures make two sets of ``n_query`` and ``n_dataset`` signatures the same data."""
    return shared >= max(MIN_SHARED, math.ceil(SHARED_FRACTION * min(n_query, n_dataset)))
