"""The submission's deviation beside the uncertainty propagated from the range noise (reference.compare.noise)."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from reference.compare import compare
from reference.fitting.fit import fit
from tests.reference.test_sphere_directional import cartesian_rows, scan


@pytest.fixture(scope="module")
def scanned():
    """A 100 mm sphere 5 m from the scanner, 0.5 mm range noise, fitted by the directional criterion."""
    rows = cartesian_rows(scan(sigma=5e-4, step=0.006, seed=3))
    res = fit("sphere", rows, criterion="directional", digits=20)
    assert res.status == "certified"
    return rows, res.to_dict()


def _centre_cov(ref):
    return np.array([[float(x) for x in r[:3]] for r in ref["covariance"]["matrix"][:3]])


def _shifted(ref, delta, dr=0.0):
    c = [float(x) + float(d) for x, d in zip(ref["parameters"]["center"], delta)]
    return {"feature": "sphere", "parameters": {"center": [repr(x) for x in c],
                                                "radius": repr(float(ref["parameters"]["radius"]) + dr)}}


def _score(scanned, delta, dr=0.0, ref=None):
    rows, r0 = scanned
    ref = ref or r0
    return compare("sphere", ref, _shifted(ref, delta, dr), rows, criterion="directional").to_dict("scan")


def test_separation_noise_is_the_centre_spread_along_the_deviation(scanned):
    _, ref = scanned
    S = _centre_cov(ref)
    w, V = np.linalg.eigh(S)
    # range data: the centre is better known along some directions than others
    assert w[-1] > 2 * w[0]
    for k in (0, 2):
        e = V[:, k]
        doc = _score(scanned, 1e-5 * e)
        m = doc["measures"]["separation"]
        assert float(m["noise_uncertainty"]) == pytest.approx(np.sqrt(e @ S @ e), rel=5e-3)
        assert float(m["deviation_to_noise"]) == pytest.approx(float(m["value"]) / np.sqrt(w[k]), rel=5e-3)


def test_radius_noise_is_the_radius_standard_deviation(scanned):
    _, ref = scanned
    doc = _score(scanned, (0, 0, 0), dr=2e-5)
    m = doc["measures"]["radius_difference"]
    u = np.sqrt(float(ref["covariance"]["matrix"][3][3]))
    assert float(m["noise_uncertainty"]) == pytest.approx(u, rel=5e-3)
    assert float(m["deviation_to_noise"]) == pytest.approx(2e-5 / u, rel=1e-2)


@pytest.mark.parametrize("factor, start", [
    (0.01, "The software's numerical error does not matter: its largest deviation, in the separation, is 0.01 of "
           "the standard uncertainty propagated from the range noise"),
    (0.5, "The software's numerical error is noticeable beside the measurement's own: its separation deviation is "
          "0.5 of the standard uncertainty propagated from the range noise"),
    (3.0, "The software's numerical error matters: its separation deviation is 3.0 times the standard uncertainty "
          "propagated from the range noise"),
])
def test_the_assessment_sentence_follows_the_ratio(scanned, factor, start):
    _, ref = scanned
    S = _centre_cov(ref)
    e = np.array([0.0, 1.0, 0.0])
    doc = _score(scanned, factor * np.sqrt(e @ S @ e) * e)
    noise = doc["measurement_noise"]
    assert noise["noise"] == "range noise" and noise["sigma_source"] == "residuals"
    assert float(noise["largest_ratio"]) == pytest.approx(factor, rel=1e-2)
    assert noise["assessment"].startswith(start), noise["assessment"]


def test_the_reference_itself_has_ratio_zero(scanned):
    _, ref = scanned
    rows, _ = scanned
    doc = compare("sphere", ref, {"feature": "sphere", "parameters": ref["parameters"]}, rows,
                  criterion="directional").to_dict()
    assert float(doc["measurement_noise"]["largest_ratio"]) == 0
    assert doc["measurement_noise"]["assessment"].startswith("The software's numerical error does not matter")


def test_a_known_radius_has_no_noise_uncertainty(scanned):
    rows, _ = scanned
    ref = fit("sphere", rows, criterion="directional", radius="100", digits=20).to_dict()
    doc = compare("sphere", ref, _shifted(ref, (1e-6, 0, 0), 1e-6), rows, criterion="directional").to_dict()
    assert doc["measures"]["radius_difference"]["noise_uncertainty"] is None
    assert doc["measures"]["radius_difference"]["deviation_to_noise"] is None
    assert doc["measures"]["separation"]["noise_uncertainty"] is not None


def test_noise_free_data_say_so(scanned):
    _, ref = scanned
    ref = copy.deepcopy(ref)
    ref["covariance"]["sigma"] = "0"
    ref["covariance"]["matrix"] = [["0"] * 4 for _ in range(4)]
    doc = _score(scanned, (1e-6, 0, 0), ref=ref)
    assert doc["measures"]["separation"]["deviation_to_noise"] is None
    assert doc["measurement_noise"]["assessment"] == (
        "The data carry no range noise (σ = 0.0, estimated from the residuals), so the numerical deviation cannot "
        "be set against a measurement uncertainty.")


def test_a_reference_without_covariance_reports_no_noise(scanned):
    _, ref = scanned
    ref = {k: v for k, v in ref.items() if k != "covariance"}
    doc = _score(scanned, (1e-6, 0, 0), ref=ref)
    assert "measurement_noise" not in doc
    assert "noise_uncertainty" not in doc["measures"]["separation"]
