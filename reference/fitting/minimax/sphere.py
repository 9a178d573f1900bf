"""Spheres by the contact-based criteria, certified in exact arithmetic.

* ``minimum_circumscribed`` — Welzl's algorithm on rationals, with the
  convex problem's optimality conditions proven exactly; global
  (:func:`reference.fitting.minimax.exact.circumscribed`).
* ``minimum_zone`` — two concentric spheres of least radial separation:
  sequential linear programming from several starts, an exchange over the
  near-active points' 1+4, 2+3, 3+2 and 4+1 contact patterns, and the winner's
  optimality conditions proven (:mod:`reference.fitting.minimax.radial`); local.

``maximum_inscribed`` is not offered for spheres: its optimum may sit on the
boundary of the points' hull, whose 3D candidates (Voronoi edges and faces
crossing hull facets) this module does not search.

References
----------
seed 000_* §1 (the sphere and the orthogonal distance to it); seed 002_* §5.3
(spheres fitted to points).
"""
from __future__ import annotations

from .common import ContactSolution
from .exact import circumscribed
from .radial import concentric_zone

__all__ = ["SOLVERS", "minimum_circumscribed", "minimum_zone"]

_COPLANAR = "the points are coplanar, so no sphere is defined"


def minimum_circumscribed(points, *, digits: int = 30) -> ContactSolution:
    """The smallest sphere containing every point (exact, global)."""
    return circumscribed(points, dim=3, feature="sphere", digits=digits)


def minimum_zone(points, *, digits: int = 30, seed: int = 0) -> ContactSolution:
    """The narrowest shell (two concentric spheres) containing every point; a certified strict local minimum."""
    return concentric_zone(points, dim=3, feature="sphere", digits=digits, seed=seed, degenerate=_COPLANAR)


SOLVERS = {
    "minimum_zone": minimum_zone,
    "minimum_circumscribed": minimum_circumscribed,
}
