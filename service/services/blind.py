"""Blind datasets for test runs, made by the reference library's null-space generator.

Each is designed like the open suite's datasets of the same difficulty
(``reference.suites``) from a seed the participant cannot know, then built and
re-certified by ``reference.generate.generate_document``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["blind_dataset"]

ATTEMPTS = 3


def blind_dataset(*, feature: str, criterion: str, difficulty: str, seed: int, dataset_id: str, max_points: int) -> dict:
    """A certified blind dataset document for one (feature, difficulty, secret seed)."""
    from reference.generate import GenerationError, generate_document
    from reference.suites import _design

    rng = np.random.default_rng(seed)
    last = None
    for attempt in range(ATTEMPTS):
        design = _design(feature, criterion, difficulty, int(rng.integers(0, 2**31 - 1)), rng)
        if design.n_points > max_points:
            design = dataclasses.replace(design, n_points=max_points)
        try:
            return generate_document(design, id=dataset_id, suite="blind", difficulty=difficulty)
        except GenerationError as exc:  # a design the certification refused: draw another
            last = exc
    raise last
