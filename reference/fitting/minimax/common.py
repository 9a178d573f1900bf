"""What every contact-based (minimax) solver returns.

A solver takes the points as exact decimal strings and returns a
:class:`ContactSolution`; :mod:`reference.fitting.fit` turns it into the
published :class:`~reference.fitting.fit.FitResult`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["ContactSolution", "OPTIMALITY"]

# "global": the optimum over all features of the type is proven (an exact
# algorithm or an exhaustive argument); "local": the contacts' optimality
# conditions are proven (a strict local optimum), and a search found nothing better
OPTIMALITY = ("global", "local")


@dataclass(frozen=True)
class ContactSolution:
    """A certified contact-determined optimum.

    parameters : canonical parameters as decimal strings, in the data's own
        coordinates, with ``zone`` (the full width) for ``minimum_zone``.
    bounds : the same shape; each bounds |published value − exact optimum's value|,
        the rounding of the published string included.
    optimality : one of :data:`OPTIMALITY`.
    contacts : indices (into the points) of the points on the zone's boundaries
        or on the feature, in a fixed order.
    multipliers : for each contact, a certified lower bound (decimal string,
        > 0) of its multiplier in the optimality conditions; empty where the
        certificate is combinatorial rather than by multipliers.
    margin : a certified lower bound of how far every non-contact point lies
        inside the zone (or on the allowed side of the feature).  Where every
        point is a contact there is no other point, and "0" is published (a
        true but empty bound; committed datasets carry it, so it is kept).
    certificate : one sentence saying how optimality was proven.
    """

    feature: str
    criterion: str
    parameters: dict
    bounds: dict
    optimality: str
    contacts: tuple
    multipliers: tuple = ()
    margin: str = "0"
    certificate: str = ""
    warnings: tuple = ()
    trace: tuple = field(default=(), repr=False)

    def __post_init__(self):
        if self.optimality not in OPTIMALITY:
            raise ValueError(f"optimality must be one of {OPTIMALITY}, got {self.optimality!r}")
