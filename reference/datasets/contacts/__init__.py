"""Datasets by construction for the contact-based criteria.

The counterpart of the null-space method (:mod:`reference.datasets.generate`):
choose the true feature and zone, put contact points exactly on the boundaries
in a pattern whose optimality conditions hold with strictly positive
multipliers, every other point strictly inside by a margin; one module per
feature.
"""
from __future__ import annotations

# one line per feature module: its CONSTRUCTIONS (criterion -> construct(rng, level, n_points, decimals))
from .circle2d import CONSTRUCTIONS as _circle2d
from .sphere import CONSTRUCTIONS as _sphere
from .line2d import CONSTRUCTIONS as _line2d
from .plane import CONSTRUCTIONS as _plane
from .line3d import CONSTRUCTIONS as _line3d
from .cylinder import CONSTRUCTIONS as _cylinder
from .cone import CONSTRUCTIONS as _cone

CONSTRUCTIONS = {
    (feature, criterion): construct
    for feature, module in (
        ("circle2d", _circle2d),
        ("sphere", _sphere),
        ("line2d", _line2d),
        ("plane", _plane),
        ("line3d", _line3d),
        ("cylinder", _cylinder),
        ("cone", _cone),
    )
    for criterion, construct in module.items()
}

__all__ = ["CONSTRUCTIONS"]
