"""The scanned suite in the service: polar rows in the catalogue, downloads, pages and evaluations."""
from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from service.config import Settings
from service.main import create_app
from service.web.pictures import cartesian_points

from .factories import dataset_document, scipy_range_sphere_fit, write_suite

ROWS = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["suite"] == "scanned"]


@pytest.fixture(scope="module")
def pair():
    """The smallest committed scan: its directional and its orthogonal dataset."""
    small = min(r["n_points"] for r in ROWS)
    docs = {}
    for r in ROWS:
        if r["n_points"] == small:
            doc = json.loads((DATASETS_DIR / r["file"]).read_text())
            docs[doc["criterion"]] = doc
    assert set(docs) == {"directional", "orthogonal"}
    return docs


@pytest.fixture(scope="module")
def client(tmp_path_factory, pair):
    docs = [dataset_document("sphere", "sphere-test-001", 24, "lower"), pair["directional"], pair["orthogonal"]]
    suite = write_suite(tmp_path_factory.mktemp("suite"), docs)
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), datasets_dir=suite, secret_key="test-secret")
    with TestClient(create_app(settings)) as c:
        yield c


def test_the_catalogue_lists_the_scanned_suite_as_polar_rows(client, pair):
    body = client.get("/v1/datasets", params={"suite": "scanned"}).json()
    assert sorted(d["id"] for d in body["data"]) == sorted(d["id"] for d in pair.values())
    assert {d["coordinates"] for d in body["data"]} == {"polar"}
    polar = client.get("/v1/datasets", params={"coordinates": "polar"}).json()
    assert polar["count"] == 2
    cart = client.get("/v1/datasets", params={"coordinates": "cartesian"}).json()
    assert [d["id"] for d in cart["data"]] == ["sphere-test-001"]
    bad = client.get("/v1/datasets", params={"coordinates": "spherical"})
    assert bad.status_code == 422 and bad.json()["error"] == "ValidationFailed"


def test_points_download_says_what_the_columns_are_and_refuses_a_cartesian_format(client, pair):
    doc = pair["directional"]
    r = client.get(f"/v1/datasets/{doc['id']}/points").json()
    assert r["coordinates"] == "polar" and r["columns"] == ["d", "phi", "theta"] and r["points"] == doc["points"]
    csv = client.get(f"/v1/datasets/{doc['id']}/points", params={"format": "csv"})
    assert csv.status_code == 200 and csv.text.splitlines()[0] == ",".join(doc["points"][0])
    ds = client.get(f"/v1/datasets/{doc['id']}/points", params={"format": "ds"})
    assert ds.status_code == 422
    assert ds.json() == {"error": "FormatUnavailable", "detail": ds.json()["detail"]}
    assert "polar range readings" in ds.json()["detail"] and "format=csv" in ds.json()["detail"]
    cart = client.get("/v1/datasets/sphere-test-001/points").json()
    assert cart["coordinates"] == "cartesian" and cart["columns"] == ["x", "y", "z"]


def test_the_reference_carries_sensitivities_and_the_covariance_from_range_noise(client, pair):
    doc = pair["directional"]
    ref = client.get(f"/v1/datasets/{doc['id']}/reference").json()
    assert ref["covariance"]["sigma_source"] == "stated" and ref["covariance"]["noise_in"] == ["d"]
    assert float(ref["covariance"]["sigma"]) == doc["design"]["noise_mm"]
    assert len(ref["sensitivities"]["rows"]) == doc["n_points"]


def test_dataset_page_names_the_rows_the_companion_and_draws_the_points_in_space(client, pair):
    doc = pair["directional"]
    page = client.get(f"/datasets/{doc['id']}")
    assert page.status_code == 200
    assert "polar range readings" in page.text and doc["description"] in page.text
    assert f'href="/datasets/{pair["orthogonal"]["id"]}"' in page.text
    assert "format=ds" not in page.text
    svg = client.get(f"/datasets/{doc['id']}/picture.svg")
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg")
    # the drawing converts the readings to where they are: on the sphere, within the range noise
    P = cartesian_points(doc["points"], "polar")
    c = np.array([float(x) for x in doc["reference"]["parameters"]["center"]])
    r = float(doc["reference"]["parameters"]["radius"])
    assert np.max(np.abs(np.linalg.norm(P - c, axis=1) - r)) < 6 * doc["design"]["noise_mm"]


@pytest.mark.parametrize("criterion", ["directional", "orthogonal"])
def test_a_float64_fit_of_the_scan_passes_and_its_error_does_not_matter_beside_the_noise(client, pair, criterion):
    doc = pair[criterion]
    params = scipy_range_sphere_fit(doc["points"], criterion)
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": params,
                                              "mpe": {"length": "0.000001"}, "software": {"name": "scipy lm"}})
    assert r.status_code == 201, r.text
    e = r.json()
    assert e["criterion"] == criterion and e["verdict"] == "conformance"
    # float64 cannot see the objective's decrease below about 1e-7 mm here: the fit stops there
    assert float(e["measures"]["separation"]["value"]) < 1e-6
    assert e["measurement_noise"]["noise"] == "range noise"
    assert e["measurement_noise"]["assessment"].startswith("The software's numerical error does not matter")


def test_a_directional_fit_that_stalls_where_rays_miss_is_caught(client, pair):
    """From a crude start the float64 fit stops where several rays miss its sphere, millimetres away."""
    doc = pair["directional"]
    e = client.post("/v1/evaluations", json={"dataset_id": doc["id"],
                                              "parameters": scipy_range_sphere_fit(doc["points"], "directional", start="centroid"),
                                              "mpe": {"length": "0.001"}}).json()
    assert e["verdict"] == "non-conformance"
    assert float(e["measures"]["separation"]["value"]) > 1.0
    assert float(e["objective_excess"]) > 1    # its sum of squares is several times the minimum
    assert float(e["measurement_noise"]["largest_ratio"]) > 1
    # a stalled fit in another minimum is a different answer, not a numerical error (issue 11)
    assert e["deviation_kind"] == "different answer"
    assert e["measurement_noise"]["assessment"].startswith("The software's deviation matters")


def test_fitting_the_wrong_criterion_shows_up_beside_the_range_noise(client, pair):
    """The orthogonal minimiser submitted for the directional dataset: a deviation of the order of the noise's."""
    doc = pair["directional"]
    wrong = dict(pair["orthogonal"]["reference"]["parameters"])
    e = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": wrong,
                                              "mpe": {"length": "0.01"}}).json()
    assert e["verdict"] == "non-conformance"
    ratio = float(e["measurement_noise"]["largest_ratio"])
    assert 0.05 < ratio < 5
    assert "range noise" in e["measurement_noise"]["assessment"]
    page = client.get(f"/evaluations/{e['id']}")
    assert page.status_code == 200 and e["measures"]["separation"]["noise_uncertainty"] in page.text


def test_catalogue_page_offers_the_suites_and_names_polar_rows(client, pair):
    page = client.get("/datasets", params={"suite": "scanned"})
    assert page.status_code == 200
    assert '<option selected>scanned</option>' in page.text and "<option>open</option>" in page.text
    assert page.text.count("d φ θ") == 2 and pair["directional"]["id"] in page.text
