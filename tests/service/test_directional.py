"""Range-data spheres in the service: catalogue by criterion, evaluations, the report beside the range noise."""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from fastapi.testclient import TestClient

from reference.compare import compare_dataset
from service.config import Settings
from service.main import create_app

from .factories import dataset_document, directional_document, exact_parameters, write_suite


@pytest.fixture(scope="module")
def docs():
    return [dataset_document("sphere", "sphere-test-001", 24, "lower"), directional_document()]


@pytest.fixture(scope="module")
def client(tmp_path_factory, docs):
    suite = write_suite(tmp_path_factory.mktemp("suite"), docs)
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), datasets_dir=suite, secret_key="test-secret")
    with TestClient(create_app(settings)) as c:
        yield c


def _moved(doc, along, size):
    """The reference centre moved by ``size`` along the unit vector ``along`` (decimal strings)."""
    p = exact_parameters(doc)
    p["center"] = [str(Decimal(c) + Decimal(repr(float(size * a)))) for c, a in zip(p["center"], along)]
    return p


def _centre_cov(doc):
    return np.array([[float(x) for x in r[:3]] for r in doc["reference"]["covariance"]["matrix"][:3]])


def test_catalogue_filters_by_the_directional_criterion(client, docs):
    r = client.get("/v1/datasets", params={"criterion": "directional"})
    assert r.status_code == 200
    body = r.json()
    assert [d["id"] for d in body["data"]] == ["sphere-directional-test-001"] and body["count"] == 1
    assert body["data"][0]["criterion"] == "directional"
    other = client.get("/v1/datasets", params={"criterion": "orthogonal"}).json()
    assert [d["id"] for d in other["data"]] == ["sphere-test-001"]
    page = client.get("/datasets", params={"criterion": "directional"})
    assert page.status_code == 200 and "sphere-directional-test-001" in page.text and "sphere-test-001<" not in page.text


def test_directional_evaluation_reports_the_deviation_beside_the_range_noise(client, docs):
    doc = docs[1]
    S = _centre_cov(doc)
    e_dir = np.array([0.0, 0.0, 1.0])
    u = float(np.sqrt(e_dir @ S @ e_dir))
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": _moved(doc, e_dir, 2 * u),
                                              "mpe": {"length": "0.01"}})
    assert r.status_code == 201, r.text
    e = r.json()
    assert e["criterion"] == "directional"
    sep = e["measures"]["separation"]
    assert float(sep["value"]) == pytest.approx(2 * u, rel=1e-6)
    assert float(sep["noise_uncertainty"]) == pytest.approx(u, rel=5e-3)
    assert float(sep["deviation_to_noise"]) == pytest.approx(2.0, rel=5e-3)
    noise = e["measurement_noise"]
    assert noise["noise"] == "range noise"
    assert noise["assessment"].startswith("The software's numerical error matters: its separation deviation is 2.0 "
                                          "times the standard uncertainty propagated from the range noise")
    # the same document as the offline comparison
    offline = compare_dataset(doc, {"feature": "sphere", "parameters": _moved(doc, e_dir, 2 * u)},
                              mpe_length="0.01").to_dict(doc["id"])
    for key in ("measures", "measurement_noise", "objective_excess", "verdict"):
        assert e[key] == offline[key]
    assert client.get(f"/v1/evaluations/{e['id']}").json() == e


def test_report_page_shows_deviation_beside_the_range_noise(client, docs):
    doc = docs[1]
    e = client.post("/v1/evaluations", json={"dataset_id": doc["id"],
                                              "parameters": _moved(doc, (1.0, 0, 0), 1e-7)}).json()
    page = client.get(f"/evaluations/{e['id']}")
    assert page.status_code == 200
    assert 'id="noise"' in page.text and "standard uncertainty from the range noise" in page.text
    assert e["measurement_noise"]["assessment"].replace("'", "&#39;") in page.text
    assert e["measures"]["separation"]["noise_uncertainty"] in page.text
    assert e["measurement_noise"]["assessment"].startswith("The software's numerical error does not matter")


def test_dataset_page_of_a_directional_dataset_renders(client, docs):
    page = client.get(f"/datasets/{docs[1]['id']}")
    assert page.status_code == 200 and "directional" in page.text
