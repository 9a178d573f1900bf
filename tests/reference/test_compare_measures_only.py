"""``compare(..., measures_only=True)``: the criterion modules (zone, algebraic) no longer pay for a least-squares
objective they discard (issue 16).

Checked from both sides: the measures-only comparison gives the very same measures, digits and verdict as the full
one, and the contact-based and exact-criterion comparisons run with the least-squares objective paths disabled
(they would raise if called) and still give the report they gave through the full comparison.
"""
from __future__ import annotations

import json

import pytest

from reference.compare import core
from reference.compare.core import compare, compare_dataset
from reference.datasets.dataset_file import DATASETS_DIR


def _doc(name):
    return json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text(encoding="ascii"))


def _float64_result(doc):
    """The reference rounded to float64, each number moved by two units in its last place (a good float64 fit)."""
    import numpy as np

    out = {}
    for k, v in doc["reference"]["parameters"].items():
        vals = np.array([float(x) for x in (v if isinstance(v, list) else [v])])
        moved = [float(x) for x in vals + 2 * np.spacing(vals)]
        out[k] = moved if isinstance(v, list) else moved[0]
    return out


def _blocked(*_, **__):
    raise AssertionError("the least-squares objective was computed for a criterion that supplies its own")


@pytest.mark.parametrize("name", ["cylinder-average-001", "plane-average-001", "cone-average-001"])
def test_measures_only_gives_the_full_comparisons_measures_and_no_objective(name):
    doc = _doc(name)
    sub = {"feature": doc["feature"], "parameters": _float64_result(doc)}
    full = compare(doc["feature"], doc["reference"], sub, doc["points"])
    only = compare(doc["feature"], doc["reference"], sub, doc["points"], measures_only=True)
    assert {k: m.to_dict("mm") for k, m in only.measures.items()} == \
        {k: m.to_dict("mm") for k, m in full.measures.items()}
    assert only.digits == full.digits and only.verdict == full.verdict
    assert full.objective_excess is not None and full.noise is not None
    assert only.objective_excess is None and only.objective_submission is None and only.objective_reference is None
    assert only.noise is None and only.deviation_kind is None


@pytest.mark.parametrize("name", ["cylinder-minimum-circumscribed-average-001", "plane-minimum-zone-average-001",
                                  "circle2d-maximum-inscribed-average-001", "sphere-squared-lengths-average-001",
                                  "plane-height-average-001", "circle2d-quadratic-coefficients-average-001"])
def test_criterion_modules_skip_the_least_squares_objective(name, monkeypatch):
    doc = _doc(name)
    sub = {"feature": doc["feature"], "parameters": _float64_result(doc)}
    before = compare_dataset(doc, sub).to_dict(doc["id"])
    monkeypatch.setattr(core, "_objectives_fast", _blocked)
    monkeypatch.setattr(core, "_objectives_mp", _blocked)
    after = compare_dataset(doc, sub).to_dict(doc["id"])
    assert after == before
    assert after["objective_excess"] is not None
