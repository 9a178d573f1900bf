"""Certified fits by the ISO GPS associations other than least squares.

The minimum-zone (Chebyshev), minimum-circumscribed and maximum-inscribed
criteria: the optimum is decided by a finite set of contact points, so each
feature's module finds the contacts, encloses the solution of their equations
and proves the optimality conditions in interval or exact arithmetic
(:mod:`reference.fitting.minimax.common` holds what they share).
"""
from __future__ import annotations

from .common import OPTIMALITY, ContactSolution

#: the contact-based criteria, in the order the documentation gives them
CONTACT_CRITERIA = ("minimum_zone", "minimum_circumscribed", "maximum_inscribed")

# one line per feature module: its SOLVERS (criterion -> solve(points, *, digits)) under its feature's name.
# A solver module must not import reference.geometry at import time (the geometry registry imports this package).
from .circle2d import SOLVERS as _circle2d  # noqa: E402
from .sphere import SOLVERS as _sphere  # noqa: E402
from .line2d import SOLVERS as _line2d  # noqa: E402
from .plane import SOLVERS as _plane  # noqa: E402
from .line3d import SOLVERS as _line3d  # noqa: E402
from .cylinder import SOLVERS as _cylinder  # noqa: E402
from .cone import SOLVERS as _cone  # noqa: E402

SOLVERS = {
    (feature, criterion): solve
    for feature, module in (
        ("circle2d", _circle2d),
        ("sphere", _sphere),
        ("line2d", _line2d),
        ("plane", _plane),
        ("line3d", _line3d),
        ("cylinder", _cylinder),
        ("cone", _cone),
    )
    for criterion, solve in module.items()
}

__all__ = ["SOLVERS", "CONTACT_CRITERIA", "ContactSolution", "OPTIMALITY", "get_solver"]


def get_solver(feature: str, criterion: str):
    """The registered solver of (feature, criterion), or None."""
    return SOLVERS.get((feature, criterion))
