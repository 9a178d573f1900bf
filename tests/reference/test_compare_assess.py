"""Words that match the numbers (issue 11): a numerical error told from a different answer by the relative
objective excess, and a non-conforming result's deviation never called negligible."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare_dataset
from reference.compare.assess import CHI2_DIFFERENT, DIFFERENT_ANSWER, NUMERICAL_ERROR, deviation_kind

OPEN = Path(__file__).resolve().parents[2] / "datasets" / "open"


def _cylinder():
    ds = json.loads((OPEN / "cylinder-average-001.json").read_text())
    P = ds["reference"]["parameters"]
    d = np.array([float(x) for x in P["direction"]])
    e = np.cross(d, [1.0, 0.0, 0.0])
    return ds, P, d, e / np.linalg.norm(e)


@pytest.mark.parametrize("excess, n, kind", [
    ("1e-6", 100, NUMERICAL_ERROR),
    (str(CHI2_DIFFERENT / 95), 100, NUMERICAL_ERROR),      # χ² = 25 exactly: still within five σ
    (str(CHI2_DIFFERENT / 95 * 1.01), 100, DIFFERENT_ANSWER),
    ("3.5", 100, DIFFERENT_ANSWER),
])
def test_the_kind_follows_the_excess_times_the_degrees_of_freedom(excess, n, kind):
    assert deviation_kind("cylinder", mp.mpf(excess), mp.one, n)[0] == kind


def test_no_kind_without_a_residual():
    assert deviation_kind("sphere", mp.mpf("0.1"), mp.zero, 100) == (None, None)
    assert deviation_kind("sphere", mp.inf, mp.one, 100) == (None, None)


def test_a_result_off_the_axis_by_a_micrometre_is_a_numerical_error_and_not_called_negligible():
    """The issue's case: 1.4 µm off a cylinder's axis at an MPE of 0.1 µm."""
    ds, P, d, e = _cylinder()
    sub = {"parameters": {"point": [float(x) + 1.4e-3 * ei for x, ei in zip(P["point"], e)],
                          "direction": [float(x) for x in P["direction"]], "radius": float(P["radius"])}}
    doc = compare_dataset(ds, sub, mpe_length="1e-4", mpe_angle="1e-6").to_dict()
    assert doc["verdict"] == "non-conformance"
    assert doc["deviation_kind"] == "numerical error"
    text = doc["measurement_noise"]["assessment"]
    assert "does not matter" not in text and text.endswith(doc["deviation_assessment"])
    assert "its deviation is a numerical error" in doc["deviation_assessment"]


def test_a_tiny_deviation_beyond_a_tiny_mpe_is_small_but_not_negligible():
    ds, P, d, e = _cylinder()
    sub = {"parameters": {"point": [float(x) + 1e-6 * ei for x, ei in zip(P["point"], e)],
                          "direction": [float(x) for x in P["direction"]], "radius": float(P["radius"])}}
    doc = compare_dataset(ds, sub, mpe_length="1e-8", mpe_angle="1e-6").to_dict()
    assert doc["verdict"] == "non-conformance" and float(doc["measurement_noise"]["largest_ratio"]) < 0.1
    assert doc["measurement_noise"]["assessment"].startswith(
        "The software's numerical error is small beside the measurement's own, but not negligible")
    # the same deviation without an MPE: it does not matter beside the noise
    doc = compare_dataset(ds, sub).to_dict()
    assert doc["measurement_noise"]["assessment"].startswith("The software's numerical error does not matter")


def test_a_wrong_axis_is_a_different_answer_and_never_a_numerical_error():
    ds, P, d, e = _cylinder()
    sub = {"parameters": {"point": [float(x) for x in P["point"]], "direction": list(e),
                          "radius": float(P["radius"])}}
    doc = compare_dataset(ds, sub, mpe_length="1e-4", mpe_angle="1e-6").to_dict()
    assert doc["deviation_kind"] == "different answer"
    text = doc["measurement_noise"]["assessment"]
    assert "The software's numerical error" not in text and text.startswith("The software's deviation matters")
    assert "a different answer, not a numerical error of this fit" in doc["deviation_assessment"]
    assert float(doc["objective_excess"]) > 1


def test_a_json_dumped_reference_is_a_numerical_error():
    ds, P, d, e = _cylinder()
    sub = json.loads(json.dumps({"parameters": {k: [float(x) for x in v] if isinstance(v, list) else float(v)
                                                for k, v in P.items()}}))
    doc = compare_dataset(ds, sub).to_dict()
    assert doc["deviation_kind"] == "numerical error" and abs(float(doc["objective_excess"])) < 1e-20
