"""The contact-based criteria's datasets in the open suite: designs and documents.

:mod:`reference.datasets.suites` asks this module for the entries of every
(feature, criterion) that :data:`reference.datasets.contacts.CONSTRUCTIONS`
registers, and for the document of one entry.  A design is a pure function of
the dataset id (its seed comes from a hash of the id), so one dataset can be
regenerated alone, byte-identical.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ...errors import GenerationError
from ..dataset_file import points_sha256
from . import CONSTRUCTIONS

__all__ = ["ContactDesign", "CONTACT_GENERATOR_VERSION", "contact_design", "contact_document"]

CONTACT_GENERATOR_VERSION = "1"

# points and published decimals by difficulty: (fewest, most) points, decimals
_LEVELS = {
    "lower": ((40, 120), 5),
    "average": ((10, 300), 6),
    "higher": ((6, 40), 7),
}


@dataclass(frozen=True)
class ContactDesign:
    """What a construction needs: the pair, the difficulty, the number of points, the decimals and a seed."""

    feature: str
    criterion: str
    level: str
    n_points: int
    decimals: int
    seed: int

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ContactDesign":
        return cls(**{k: d[k] for k in cls.__dataclass_fields__})


# a feature whose contacts outnumber a level's fewest points: at least its contacts (the cone's seven,
# reference.datasets.contacts.cone); the others' designs are untouched by this.  A (feature, criterion) key:
# the circumscribed cylinder needs 16 points, since a handful of points on a shaft usually fits a smaller
# cylinder about another axis (reference.datasets.contacts.cylinder rejects such drawings); the inscribed one
# too, for a hull that holds its axis
_FEWEST = {"cone": 7, ("cylinder", "minimum_circumscribed"): 16, ("cylinder", "maximum_inscribed"): 16}


def contact_design(feature, criterion, level, rng) -> ContactDesign:
    (lo, hi), decimals = _LEVELS[level]
    n = int(np.exp(rng.uniform(np.log(lo), np.log(hi + 1))))
    return ContactDesign(feature, criterion, level, max(n, lo, _FEWEST.get(feature, 0), _FEWEST.get((feature, criterion), 0)),
                         decimals,
                         int(rng.integers(0, 2**31 - 1)))


def contact_document(design: ContactDesign, *, id: str, suite: str, difficulty: str, digits: int = 30) -> dict:
    """Construct, re-certify with the criterion's solver (through ``fit``), and return the dataset's document."""
    from ...fitting.fit import fit

    construct = CONSTRUCTIONS[(design.feature, design.criterion)]
    con = construct(np.random.default_rng(design.seed), design.level, design.n_points, design.decimals)
    pts = [list(p) for p in con.points]
    result = fit(design.feature, pts, criterion=design.criterion, digits=digits)
    if result.status != "certified":
        raise GenerationError(f"dataset {id}: the reference fit is {result.status} ({result.message})")
    if sorted(result.contact["points"]) != sorted(con.contacts):
        raise GenerationError(f"dataset {id}: the certified contacts are not the constructed ones")
    ref = result.to_dict()
    for k in ("feature", "criterion", "n_points"):
        ref.pop(k, None)
    design_doc = design.to_dict()
    design_doc["generator"] = f"reference.datasets.contacts.{design.feature} (construction)"
    design_doc["generator_version"] = CONTACT_GENERATOR_VERSION
    design_doc["true_parameters"] = con.truth
    design_doc["contacts"] = list(con.contacts)
    return {
        "id": id,
        "suite": suite,
        "feature": design.feature,
        "criterion": design.criterion,
        "units": "mm",
        "difficulty": difficulty,
        "n_points": len(pts),
        "description": con.description,
        "points_sha256": points_sha256(pts),
        "reference": ref,
        "design": design_doc,
        "points": pts,
    }
