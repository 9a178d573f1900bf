"""Blind datasets for test runs, made by the reference library's null-space generator (or, for the
contact-based criteria, by ``reference.datasets.contacts``).

Each is designed like the open suite's datasets of the same difficulty
(``reference.datasets.suites``) from a seed the participant cannot know, then built and
re-certified by ``reference.datasets.generate.generate_document``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["blind_dataset"]

ATTEMPTS = 3


def blind_dataset(*, feature: str, criterion: str, difficulty: str, seed: int, dataset_id: str, max_points: int,
                  data: str = "designed") -> dict:
    """A certified blind dataset document for one (feature, difficulty, secret seed).

    ``data="scanned"``: a simulated scan of a sphere target, drawn like the
    scanned suite's of the same difficulty, on the finest resolution setting
    that stays within ``max_points``.
    """
    from reference.datasets.generate import GenerationError, generate_document
    from reference.datasets.suites import _design, scan_for

    rng = np.random.default_rng(seed)
    last = None
    if data == "scanned":
        from reference.datasets.scanned import scan_document

        from ..errors import LimitExceeded

        for attempt in range(ATTEMPTS):
            scan = scan_for(difficulty, rng, max_points=max_points)
            if scan.expected_points() > max_points:
                raise LimitExceeded(
                    f"a {difficulty} scanned sphere needs about {scan.expected_points():.0f} points even at the "
                    f"coarsest resolution, and this service's test runs take at most {max_points} per dataset"
                )
            try:
                doc = scan_document(scan, id=dataset_id, suite="blind", difficulty=difficulty, criterion=criterion)
            except GenerationError as exc:
                last = exc
                continue
            if doc["n_points"] <= max_points:
                return doc
            last = LimitExceeded(f"a scanned sphere came out with {doc['n_points']} points, more than the "
                                 f"{max_points} this service's test runs take per dataset")
        raise last
    from reference.datasets.contacts import CONSTRUCTIONS

    if (feature, criterion) in CONSTRUCTIONS:     # a contact-based criterion: built around a known optimum
        from reference.datasets.contacts.suite import contact_design, contact_document

        for attempt in range(ATTEMPTS):
            design = contact_design(feature, criterion, difficulty, rng)
            design = dataclasses.replace(design, n_points=min(design.n_points, max_points))
            try:
                return contact_document(design, id=dataset_id, suite="blind", difficulty=difficulty)
            except GenerationError as exc:
                last = exc
        raise last
    from reference.datasets.suites import quadric_design

    from reference.datasets.ndim import NDIM_PAIRS, nd_design, nd_document

    if (feature, criterion) in NDIM_PAIRS:        # issue 15: the n-D features, in 4 to 8 coordinates
        for attempt in range(ATTEMPTS):
            design = nd_design(feature, criterion, difficulty, int(rng.integers(1, 5)), rng)
            design = dataclasses.replace(design, n_points=max(design.dim + 2, min(design.n_points, max_points)))
            try:
                return nd_document(design, id=dataset_id, suite="blind", difficulty=difficulty)
            except GenerationError as exc:
                last = exc
        raise last
    for attempt in range(ATTEMPTS):
        if feature in ("ellipse", "ellipsoid"):   # issue 15: their own designs (both criteria)
            design = quadric_design(feature, criterion, difficulty, int(rng.integers(1, 5)), rng)
        else:
            design = _design(feature, criterion, difficulty, int(rng.integers(0, 2**31 - 1)), rng)
        if design.n_points > max_points:
            design = dataclasses.replace(design, n_points=max_points)
        try:
            return generate_document(design, id=dataset_id, suite="blind", difficulty=difficulty)
        except GenerationError as exc:  # a design the certification refused: draw another
            last = exc
    raise last
