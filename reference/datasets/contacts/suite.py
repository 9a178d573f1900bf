"""The contact-based criteria's datasets in the open suite: designs and documents.

:mod:`reference.datasets.suites` asks this module for the entries of every
(feature, criterion) that :data:`reference.datasets.contacts.CONSTRUCTIONS`
registers, and for the document of one entry.  A design is a pure function of
the dataset id (its seed comes from a hash of the id), so one dataset can be
regenerated alone, byte-identical.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from decimal import Decimal, localcontext

import numpy as np

from ...errors import GenerationError
from ..dataset_file import document, reference_record
from . import CONSTRUCTIONS

__all__ = ["ContactDesign", "CONTACT_GENERATOR_VERSION", "contact_design", "stress_contact_design", "contact_document",
           "STRESS_LEFT_OUT"]

CONTACT_GENERATOR_VERSION = "1"

# points and published decimals by difficulty: (fewest, most) points, decimals
_LEVELS = {
    "lower": ((40, 120), 5),
    "average": ((10, 300), 6),
    "higher": ((6, 40), 7),
}


@dataclass(frozen=True)
class ContactDesign:
    """What a construction needs: the pair, the difficulty, the number of points, the decimals and a seed.

    ``offset`` (decimal strings, one per coordinate; empty for the open suite)
    moves every point after the construction, exactly: the stress suite's
    datasets are built where their level puts them and then placed 10⁴–10⁶
    from the origin.  An empty offset is not written, so the open suite's
    designs read as before.
    """

    feature: str
    criterion: str
    level: str
    n_points: int
    decimals: int
    seed: int
    offset: tuple = ()

    def to_dict(self) -> dict:
        d = asdict(self)
        if self.offset:
            d["offset"] = list(self.offset)
        else:
            del d["offset"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ContactDesign":
        kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        kw["offset"] = tuple(kw.get("offset", ()))
        return cls(**kw)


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


# the stress suite's contact datasets: at most this many points (as for its least-squares ones)
STRESS_MOST_POINTS = 200
# pairs the stress suite leaves out, and why.  The inscribed cylinder's construction accepts a bore when its axis
# ends fall inside a Delaunay simplex in float64, which the solver must then prove in ball arithmetic; one of the
# three stress designs (17 points) fails that proof where it was built, before any move, so the pair waits for a
# construction whose acceptance is the solver's proof
STRESS_LEFT_OUT = {("cylinder", "maximum_inscribed"): "its construction's float64 hull test is weaker than the "
                                                       "solver's proof (one design is not certified where it is built)"}


def stress_contact_design(feature, criterion, position: float, rng) -> ContactDesign:
    """An average-level design moved ``position`` from the origin, in a random direction (the offset rounded to
    0.1, so that the moved points are still decimals of the published places)."""
    d = contact_design(feature, criterion, "average", rng)
    dim = 2 if feature in ("line2d", "circle2d") else 3
    v = rng.normal(size=dim)
    v = v / np.linalg.norm(v)
    offset = tuple(f"{position * x:.1f}" for x in v)
    return ContactDesign(d.feature, d.criterion, d.level, min(d.n_points, STRESS_MOST_POINTS), d.decimals, d.seed,
                         offset)


def _moved(value, offset):
    """A decimal string plus an offset, exactly (with as many places as the longer of the two)."""
    with localcontext() as ctx:
        ctx.prec = 400
        return format(Decimal(value) + Decimal(offset), "f")


def contact_document(design: ContactDesign, *, id: str, suite: str, difficulty: str, digits: int = 30) -> dict:
    """Construct, re-certify with the criterion's solver (through ``fit``), and return the dataset's document."""
    from ...fitting.fit import fit
    from ...geometry import get_feature

    construct = CONSTRUCTIONS[(design.feature, design.criterion)]
    con = construct(np.random.default_rng(design.seed), design.level, design.n_points, design.decimals)
    pts = [list(p) for p in con.points]
    truth, description = con.truth, con.description
    if design.offset:
        # a translation moves the positions and nothing else (directions, radii, zones, angles)
        pts = [[_moved(x, o) for x, o in zip(p, design.offset)] for p in pts]
        positions = get_feature(design.feature, design.criterion).position_entries
        truth = {k: ([_moved(x, o) for x, o in zip(v, design.offset)] if k in positions else v)
                 for k, v in truth.items()}
        description = f"{description} Then moved by ({', '.join(design.offset)}) from where it was built."
    result = fit(design.feature, pts, criterion=design.criterion, digits=digits)
    if result.status != "certified":
        raise GenerationError(f"dataset {id}: the reference fit is {result.status} ({result.message})")
    if sorted(result.contact["points"]) != sorted(con.contacts):
        raise GenerationError(f"dataset {id}: the certified contacts are not the constructed ones")
    design_doc = design.to_dict()
    design_doc["generator"] = f"reference.datasets.contacts.{design.feature} (construction)"
    design_doc["generator_version"] = CONTACT_GENERATOR_VERSION
    design_doc["true_parameters"] = truth
    design_doc["contacts"] = list(con.contacts)
    return document(id, suite, result, pts, difficulty=difficulty, description=description, design=design_doc,
                    reference=reference_record(result, frame_origin=None))
