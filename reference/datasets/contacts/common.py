"""What every construction for a contact-based criterion returns.

A construction module (``reference/datasets/contacts/<feature>.py``) exposes
``CONSTRUCTIONS: dict[str, Callable]`` mapping a criterion name to
``construct(rng, level, n_points, decimals) -> Construction``; ``level`` is one
of :data:`reference.datasets.suites.LEVELS`.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Construction"]


@dataclass(frozen=True)
class Construction:
    """A dataset built around a known contact-determined optimum.

    points : the published points, one list of decimal strings per point.
    truth : the canonical parameters (``zone`` included for ``minimum_zone``)
        as decimal strings: the exact optimum of the published (rounded) points,
        re-certified by the criterion's solver after rounding.
    contacts : indices (into ``points``) of the points that decide the optimum.
    description : one sentence saying what was built.
    """

    points: tuple
    truth: dict
    contacts: tuple
    description: str
