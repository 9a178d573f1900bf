import pytest

from .conftest import error_of
from .factories import sphere_points


@pytest.fixture
def fit_client(tmp_path, suite_dir):
    from fastapi.testclient import TestClient

    from service.config import Settings
    from service.main import create_app

    s = Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=False, fit_max_points=300,
                 fit_timeout_s=60)
    with TestClient(create_app(s)) as c:
        yield c


def test_fit_returns_the_certified_reference(fit_client):
    from reference.fit import fit

    pts = sphere_points(20)
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "points": pts, "digits": 25})
    assert r.status_code == 200, r.text
    assert r.json() == fit("sphere", pts, digits=25).to_dict()


@pytest.mark.parametrize("body, status, sentence", [
    ({"feature": "sphere", "points": [[1, 2, 3]] * 3}, 422, "a sphere needs at least 4 points, got 3"),
    ({"feature": "sphere", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]}, 422,
     "the points are coplanar, so no sphere is defined"),
    ({"feature": "sphere", "points": [[1, 2]] * 4}, 422, "point 1 has 2 coordinates, expected 3"),
    ({"feature": "sphere", "points": [[1, 2, 3]] * 301}, 422, "a reference fit takes at most 300 points, got 301"),
    ({"feature": "sphere", "points": [[1, 2, 3]] * 4, "digits": 80}, 422, "a reference fit certifies at most 50 digits, got 80"),
])
def test_bad_fits_get_one_sentence(fit_client, body, status, sentence):
    assert error_of(fit_client.post("/v1/fits", json=body), status)["detail"] == sentence


def _scan_rows():
    """Polar rows of the smallest committed scanned dataset, and its document."""
    import json

    from reference.dataset_file import DATASETS_DIR, read_manifest

    rows = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["suite"] == "scanned" and r["criterion"] == "directional"]
    if not rows:
        pytest.skip("no scanned suite committed")
    doc = json.loads((DATASETS_DIR / min(rows, key=lambda r: r["n_points"])["file"]).read_text())
    return doc


def test_a_fit_of_polar_range_readings_by_the_directional_criterion(fit_client):
    doc = _scan_rows()
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "directional", "coordinates": "polar",
                                          "points": doc["points"], "sigma": doc["design"]["noise_mm"]})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["coordinates"] == "polar" and got["status"] == "certified"
    assert got["parameters"] == doc["reference"]["parameters"]
    assert got["covariance"] == doc["reference"]["covariance"]


def test_a_fit_with_a_known_radius_holds_it(fit_client):
    from mpmath import mp

    doc = _scan_rows()
    known = "63.5"
    r = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "directional", "coordinates": "polar",
                                          "points": doc["points"], "radius": known, "digits": 20})
    assert r.status_code == 200, r.text
    got = r.json()
    assert mp.mpf(got["parameters"]["radius"]) == mp.mpf(known) and got["known"] == {"radius": known}
    assert got["parameters"]["center"] != doc["reference"]["parameters"]["center"]
    cov = got["covariance"]
    assert cov["parameters"] == ["center[0]", "center[1]", "center[2]", "radius"]
    assert all(float(x) == 0 for x in cov["matrix"][3]) and float(cov["matrix"][0][0]) > 0   # the radius is not random


@pytest.mark.parametrize("body, sentence", [
    ({"feature": "plane", "coordinates": "polar", "points": [[1, 0, 0]] * 4},
     "polar range data are not available for a plane fitted by the orthogonal criterion"),
    ({"feature": "sphere", "criterion": "directional", "coordinates": "polar", "points": [[1, 0, 0]] * 4,
      "radius": -2}, "the known radius must be positive, got '-2'"),
    ({"feature": "cylinder", "points": [[1, 0, 0]] * 6, "radius": 2},
     "a known radius is not supported for this cylinder fit"),
])
def test_bad_polar_or_known_radius_fits_get_one_sentence(fit_client, body, sentence):
    assert error_of(fit_client.post("/v1/fits", json=body), 422)["detail"] == sentence


def test_unknown_feature(fit_client):
    e = error_of(fit_client.post("/v1/fits", json={"feature": "spear", "points": [[1, 2, 3]] * 4}), 422)
    assert e["error"] == "UnknownFeatureError"


def test_a_fit_beyond_the_time_limit_is_stopped(tmp_path, suite_dir):
    from fastapi.testclient import TestClient

    from service.config import Settings
    from service.main import create_app

    s = Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=False, fit_timeout_s=0.001)
    with TestClient(create_app(s)) as c:
        e = error_of(c.post("/v1/fits", json={"feature": "sphere", "points": sphere_points(200)}), 422)
        assert e["detail"] == ("the reference fit did not finish within the 0.001 s limit; "
                               "send fewer points or ask for fewer digits")
        workers = list(c.app.state.fit_pool._all)
    assert workers == []   # the worker that ran over was killed
