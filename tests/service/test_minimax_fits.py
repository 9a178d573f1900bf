"""The contact-based criteria through the command line and POST /v1/fits (issue 14)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpmath import mp
from typer.testing import CliRunner

from reference.datasets.contacts.circle2d import CONSTRUCTIONS
from reference.fitting.fit import fit
from service.cli import app


def _constructed(criterion):
    con = CONSTRUCTIONS[criterion](np.random.default_rng(7), "average", 30, 6)
    return con, [list(p) for p in con.points]


def test_fitref_fit_takes_a_contact_based_criterion(tmp_path):
    con, pts = _constructed("minimum_zone")
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", "circle2d", str(f), "--criterion", "minimum_zone"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["optimality"] == "global"
    with mp.workdps(50):
        assert abs(mp.mpf(doc["parameters"]["zone"]) - mp.mpf(con.truth["zone"])) <= \
            mp.mpf(doc["bounds"]["zone"]) + mp.mpf(con.truth["zone"]) * mp.mpf(10) ** -39


def test_fitref_fit_names_the_available_criteria_for_a_feature_without_them(tmp_path):
    f = tmp_path / "pts.txt"
    f.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 1\n2 1 0\n0 2 1\n1 0 2\n3 3 1\n")
    r = CliRunner().invoke(app, ["fit", "torus", str(f), "--criterion", "minimum_zone"])
    assert r.exit_code == 2
    assert "is not available for a torus; available: orthogonal" in r.stderr


def test_post_fits_answers_the_certified_contact_based_fit(fit_client):
    for criterion in CONSTRUCTIONS:
        con, pts = _constructed(criterion)
        r = fit_client.post("/v1/fits", json={"feature": "circle2d", "criterion": criterion, "points": pts})
        assert r.status_code == 200, r.text
        got = r.json()
        assert got == fit("circle2d", pts, criterion=criterion).to_dict()
        assert got["status"] == "certified" and sorted(got["contacts"]["points"]) == sorted(con.contacts)
        assert got["optimality"] == "global"


# the features whose only contact-based criterion is minimum_zone (line2d, plane: global; the others: local)
FLAT = {"line2d": "global", "plane": "global", "line3d": "local", "cylinder": "local", "cone": "local"}


def _flat_constructed(feature, seed=3, n=20):
    from reference.datasets.contacts import CONSTRUCTIONS as ALL

    con = ALL[(feature, "minimum_zone")](np.random.default_rng(seed), "average", n, 5)
    return con, [list(p) for p in con.points]


@pytest.mark.parametrize("feature", sorted(FLAT))
def test_fitref_fit_takes_minimum_zone_for_every_registered_feature(feature, tmp_path):
    con, pts = _flat_constructed(feature)
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", feature, str(f), "--criterion", "minimum_zone"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["optimality"] == FLAT[feature]
    assert sorted(doc["contacts"]["points"]) == sorted(con.contacts)
    with mp.workdps(50):
        assert abs(mp.mpf(doc["parameters"]["zone"]) - mp.mpf(con.truth["zone"])) <= \
            mp.mpf(doc["bounds"]["zone"]) + mp.mpf(con.truth["zone"]) * mp.mpf(10) ** -39


@pytest.mark.parametrize("feature", sorted(FLAT))
def test_post_fits_answers_minimum_zone_for_every_registered_feature(feature, fit_client):
    con, pts = _flat_constructed(feature, seed=4)
    r = fit_client.post("/v1/fits", json={"feature": feature, "criterion": "minimum_zone", "points": pts})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got == fit(feature, pts, criterion="minimum_zone").to_dict()
    assert got["status"] == "certified" and got["optimality"] == FLAT[feature]
    assert sorted(got["contacts"]["points"]) == sorted(con.contacts)
    assert "zone" in got["parameters"] and got["certified_digits"] >= 30


def test_post_fits_refuses_a_degenerate_minimum_zone_plane_in_one_sentence(fit_client):
    r = fit_client.post("/v1/fits", json={"feature": "plane", "criterion": "minimum_zone",
                                          "points": [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"] == "the points are collinear, so they do not determine a plane"


def test_an_unprovable_flat_optimum_is_reported_uncertified_not_as_bad_input(monkeypatch):
    from reference.fitting.minimax import _contact

    con, pts = _flat_constructed("cylinder", seed=5)
    monkeypatch.setattr(_contact, "exchange_and_certify", lambda *a, **k: (None, []))
    res = fit("cylinder", pts, criterion="minimum_zone")
    assert res.status == "uncertified" and "could not be certified" in res.message


def test_post_fits_refuses_bad_contact_based_requests_in_one_sentence(fit_client):
    r = fit_client.post("/v1/fits", json={"feature": "circle2d", "criterion": "minimum_zone",
                                          "points": [[0, 0], [1, 1], [2, 2], [3, 3]]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"] == "the points are collinear, so no circle is defined"


# --- the catalogue, evaluations, fitref compare and test runs -------------------------------------------------

from fastapi.testclient import TestClient  # noqa: E402

from service.config import Settings  # noqa: E402
from service.main import create_app  # noqa: E402

from .factories import write_suite  # noqa: E402


def _open_doc(criterion, level="average", i=2):
    from reference.datasets.dataset_file import DATASETS_DIR

    return json.loads((DATASETS_DIR / "open" / f"circle2d-{criterion.replace('_', '-')}-{level}-{i:03d}.json")
                      .read_text(encoding="ascii"))


@pytest.fixture(scope="module")
def docs():
    return [_open_doc(c) for c in CONSTRUCTIONS]


@pytest.fixture(scope="module")
def client(tmp_path_factory, docs):
    suite = write_suite(tmp_path_factory.mktemp("suite"), docs)
    settings = Settings(data_dir=tmp_path_factory.mktemp("data"), datasets_dir=suite, secret_key="test-secret",
                        run_max_points=60, run_max_datasets=4)
    with TestClient(create_app(settings)) as c:
        yield c


def test_the_catalogue_lists_and_filters_the_contact_based_datasets(client, docs):
    body = client.get("/v1/datasets", params={"criterion": "minimum_zone"}).json()
    assert [d["id"] for d in body["data"]] == [docs[0]["id"]] and body["data"][0]["criterion"] == "minimum_zone"
    body = client.get("/v1/features").json()
    feats = {f["name"]: f for f in (body["data"] if isinstance(body, dict) else body)}
    assert set(CONSTRUCTIONS) <= set(feats["circle2d"]["criteria"])
    assert [p["name"] for p in feats["circle2d"]["criterion_parameters"]["minimum_zone"]] == ["zone"]
    assert "zone_difference" in feats["circle2d"]["measures"]
    for d in docs:
        for page in ("", "/picture.svg"):     # the residual plot is least squares' only (refused in one sentence)
            r = client.get(f"/datasets/{d['id']}{page}")
            assert r.status_code == 200, (d["id"], page, r.text[:300])
    html = client.get(f"/datasets/{docs[0]['id']}").text
    # the minimum-zone circle's reference is certified global (reference/fitting/minimax/_annulus2d.py)
    assert "certified global optimum" in html and "zone (objective)" in html
    page = client.get("/datasets", params={"criterion": "minimum_zone"})
    assert page.status_code == 200 and docs[0]["id"] in page.text


def test_the_catalogue_offers_minimum_zone_for_every_registered_feature(client):
    body = client.get("/v1/features").json()
    feats = {f["name"]: f for f in (body["data"] if isinstance(body, dict) else body)}
    for feature in FLAT:
        assert "minimum_zone" in feats[feature]["criteria"], feature
        # the cylinder alone of these has circumscribed and inscribed features (a shaft's and a bore's size)
        assert ("minimum_circumscribed" in feats[feature]["criteria"]) == (feature == "cylinder"), feature
        assert ("maximum_inscribed" in feats[feature]["criteria"]) == (feature == "cylinder"), feature
        assert [p["name"] for p in feats[feature]["criterion_parameters"]["minimum_zone"]] == ["zone"], feature
        assert "zone_difference" in feats[feature]["measures"], feature


def test_an_evaluation_scores_the_zone_difference_and_the_zone_of_a_result_without_one(client, docs):
    doc = docs[0]
    ref = doc["reference"]
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": ref["parameters"],
                                              "mpe": {"length": "0.000001"}})
    assert r.status_code == 201, r.text
    e = r.json()
    assert e["measures"]["zone_difference"]["value"] == "0" and e["verdict"] == "conformance"
    # a least-squares circle: its zone over the data is wider than the minimum zone
    ls = fit("circle2d", doc["points"]).parameters
    e = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": ls,
                                              "mpe": {"length": "0.000001"}}).json()
    z = e["measures"]["zone_difference"]
    with mp.workdps(50):
        c = [mp.mpf(v) for v in ls["center"]]
        d = [mp.sqrt(sum((mp.mpf(a) - b) ** 2 for a, b in zip(p, c))) for p in doc["points"]]
        want = max(d) - min(d) - mp.mpf(ref["parameters"]["zone"])
        assert want > 0 and abs(mp.mpf(z["value"]) - want) <= mp.mpf(z["bound"]) + mp.mpf(10) ** -30
    assert e["verdict"] == "non-conformance" and e["deviation_kind"] == "different answer"


def test_fitref_compare_scores_a_contact_based_dataset(docs, tmp_path):
    doc = docs[0]
    ds, res = tmp_path / "ds.json", tmp_path / "res.json"
    ds.write_text(json.dumps(doc))
    res.write_text(json.dumps({"feature": "circle2d", "parameters": fit("circle2d", doc["points"]).parameters}))
    r = CliRunner().invoke(app, ["compare", str(ds), str(res), "--json"])
    assert r.exit_code in (0, 1), r.output
    out = json.loads(r.stdout)
    assert out["criterion"] == "minimum_zone" and mp.mpf(out["measures"]["zone_difference"]["value"]) > 0


def test_a_test_run_hands_out_and_scores_minimum_zone_circles(client, make_participant_here):
    key = make_participant_here()
    r = client.post("/v1/test-runs", headers={"X-API-Key": key},
                    json={"features": ["circle2d"], "criteria": {"circle2d": "minimum_zone"}, "datasets_per_feature": 2,
                          "difficulty": "average", "mpe": {"length": "0.0000001"}})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [d["criterion"] for d in view["datasets"]] == ["minimum_zone", "minimum_zone"]
    results = [{"dataset_id": d["id"], "parameters": fit("circle2d", d["points"], criterion="minimum_zone").parameters}
               for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "ZoneFit", "version": "1"}, "results": results}).json()
    assert rep["verdict"] == "conformance", rep
    assert all(e["criterion"] == "minimum_zone" and "zone_difference" in e["measures"] for e in rep["evaluations"])


@pytest.mark.parametrize("feature", sorted(FLAT))
def test_a_minimum_zone_test_run_hands_out_constructed_datasets_of_every_registered_feature(
        feature, client, make_participant_here):
    key = make_participant_here()
    r = client.post("/v1/test-runs", headers={"X-API-Key": key},
                    json={"features": [feature], "criteria": {feature: "minimum_zone"}, "datasets_per_feature": 2,
                          "difficulty": "higher", "mpe": {"length": "0.0000001"}})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [d["criterion"] for d in view["datasets"]] == ["minimum_zone", "minimum_zone"]
    assert all("reference" not in d for d in view["datasets"])        # blind: the answer is withheld
    ours = [fit(feature, d["points"], criterion="minimum_zone") for d in view["datasets"]]
    assert [f.status for f in ours] == ["certified", "certified"]
    results = [{"dataset_id": d["id"], "parameters": f.parameters} for d, f in zip(view["datasets"], ours)]
    # the second result: the least-squares feature, whose zone over the data is wider than the minimum
    ls = fit(feature, view["datasets"][1]["points"])
    results[1] = {"dataset_id": view["datasets"][1]["id"], "parameters": ls.parameters}
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "FormFit", "version": "2"}, "results": results}).json()
    evs = rep["evaluations"]
    assert [e["criterion"] for e in evs] == ["minimum_zone", "minimum_zone"]
    assert evs[0]["verdict"] == "conformance" and evs[0]["measures"]["zone_difference"]["value"] == "0"
    assert mp.mpf(evs[1]["measures"]["zone_difference"]["value"]) > 0
    assert evs[1]["verdict"] == "non-conformance" and rep["verdict"] == "non-conformance"


@pytest.fixture(scope="module")
def flat_client(tmp_path_factory):
    from reference.datasets.dataset_file import DATASETS_DIR

    docs = [json.loads((DATASETS_DIR / "open" / f"{f}-minimum-zone-average-003.json").read_text(encoding="ascii"))
            for f in sorted(FLAT)]
    suite = write_suite(tmp_path_factory.mktemp("flatsuite"), docs)
    settings = Settings(data_dir=tmp_path_factory.mktemp("flatdata"), datasets_dir=suite, secret_key="test-secret")
    with TestClient(create_app(settings)) as c:
        yield c, docs


def test_the_flat_minimum_zone_datasets_are_listed_shown_and_scored(flat_client):
    client, docs = flat_client
    body = client.get("/v1/datasets", params={"criterion": "minimum_zone"}).json()
    assert sorted(d["id"] for d in body["data"]) == sorted(d["id"] for d in docs)
    for d in docs:
        r = client.get(f"/datasets/{d['id']}")
        assert r.status_code == 200, (d["id"], r.text[:300])
        assert f"certified {FLAT[d['feature']]} optimum" in r.text and "zone (objective)" in r.text
        r = client.get(f"/datasets/{d['id']}/picture.svg")
        assert r.status_code == 200 and "<svg" in r.text, (d["id"], r.text[:300])
        e = client.post("/v1/evaluations", json={"dataset_id": d["id"], "parameters": d["reference"]["parameters"],
                                                  "mpe": {"length": "0.000001", "angle": "0.000001"}})
        assert e.status_code == 201, e.text
        assert e.json()["measures"]["zone_difference"]["value"] == "0" and e.json()["verdict"] == "conformance"


@pytest.mark.parametrize("feature", ["plane", "cone"])
def test_fitref_compare_scores_a_flat_minimum_zone_dataset(feature, tmp_path):
    from reference.datasets.dataset_file import DATASETS_DIR

    text = (DATASETS_DIR / "open" / f"{feature}-minimum-zone-average-003.json").read_text(encoding="ascii")
    doc = json.loads(text)
    ds, res = tmp_path / "ds.json", tmp_path / "res.json"
    ds.write_text(text)
    res.write_text(json.dumps({"feature": feature, "parameters": fit(feature, doc["points"]).parameters}))
    r = CliRunner().invoke(app, ["compare", str(ds), str(res), "--json"])
    assert r.exit_code in (0, 1), r.output
    out = json.loads(r.stdout)
    assert out["criterion"] == "minimum_zone" and mp.mpf(out["measures"]["zone_difference"]["value"]) > 0


@pytest.fixture
def make_participant_here(client):
    import secrets

    from sqlalchemy.orm import Session

    from service import crud

    def make():
        with Session(client.app.state.engine) as s, s.begin():
            return crud.create_participant(session=s, name=f"zone-{secrets.token_hex(4)}")[1]
    return make


def test_the_maximum_inscribed_sphere_through_fitref_fit_and_post_fits(tmp_path, fit_client):
    from reference.datasets.contacts.sphere import CONSTRUCTIONS as SPHERES

    con = SPHERES["maximum_inscribed"](np.random.default_rng(7), "average", 30, 6)
    pts = [list(p) for p in con.points]
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", "sphere", str(f), "--criterion", "maximum_inscribed"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["optimality"] == "local"
    assert sorted(doc["contacts"]["points"]) == sorted(con.contacts)
    with mp.workdps(50):
        assert abs(mp.mpf(doc["parameters"]["radius"]) - mp.mpf(con.truth["radius"])) <= \
            mp.mpf(doc["bounds"]["radius"]) + mp.mpf(con.truth["radius"]) * mp.mpf(10) ** -39
    got = fit_client.post("/v1/fits", json={"feature": "sphere", "criterion": "maximum_inscribed", "points": pts})
    assert got.status_code == 200, got.text
    assert got.json() == fit("sphere", pts, criterion="maximum_inscribed").to_dict()


# --- the minimum circumscribed cylinder through the command line, POST /v1/fits and a test run ---------------

def _shaft(seed=3, n=24):
    from reference.datasets.contacts.cylinder import construct_minimum_circumscribed

    con = construct_minimum_circumscribed(np.random.default_rng(seed), "average", n, 5)
    return con, [list(p) for p in con.points]


def test_fitref_fit_takes_the_minimum_circumscribed_cylinder(tmp_path):
    con, pts = _shaft()
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", "cylinder", str(f), "--criterion", "minimum_circumscribed"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "certified" and doc["optimality"] == "local" and doc["criterion"] == "minimum_circumscribed"
    assert sorted(doc["contacts"]["points"]) == sorted(con.contacts)
    with mp.workdps(50):
        assert abs(mp.mpf(doc["parameters"]["radius"]) - mp.mpf(con.truth["radius"])) <= \
            mp.mpf(doc["bounds"]["radius"]) + mp.mpf(con.truth["radius"]) * mp.mpf(10) ** -39


def test_post_fits_answers_the_minimum_circumscribed_cylinder(fit_client):
    con, pts = _shaft(seed=4)
    r = fit_client.post("/v1/fits", json={"feature": "cylinder", "criterion": "minimum_circumscribed", "points": pts})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got == fit("cylinder", pts, criterion="minimum_circumscribed").to_dict()
    assert got["status"] == "certified" and got["optimality"] == "local" and got["certified_digits"] >= 30
    assert sorted(got["contacts"]["points"]) == sorted(con.contacts) and "zone" not in got["parameters"]
    r = fit_client.post("/v1/fits", json={"feature": "cylinder", "criterion": "minimum_circumscribed",
                                          "points": [[0, 0, 0], [1, 2, 3], [2, 4, 6], [3, 6, 9], [4, 8, 12]]})
    assert r.status_code == 422 and "collinear" in r.json()["detail"]


def test_a_test_run_hands_out_and_scores_minimum_circumscribed_cylinders(client, make_participant_here):
    key = make_participant_here()
    r = client.post("/v1/test-runs", headers={"X-API-Key": key},
                    json={"features": ["cylinder"], "criteria": {"cylinder": "minimum_circumscribed"},
                          "datasets_per_feature": 2, "difficulty": "average", "mpe": {"length": "0.0000001"}})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [d["criterion"] for d in view["datasets"]] == ["minimum_circumscribed"] * 2
    assert all("reference" not in d for d in view["datasets"])
    ours = [fit("cylinder", d["points"], criterion="minimum_circumscribed") for d in view["datasets"]]
    assert [f.status for f in ours] == ["certified", "certified"]
    results = [{"dataset_id": d["id"], "parameters": f.parameters} for d, f in zip(view["datasets"], ours)]
    # the second result: the least-squares cylinder, smaller than the circumscribed one (points lie outside it)
    ls = fit("cylinder", view["datasets"][1]["points"])
    results[1] = {"dataset_id": view["datasets"][1]["id"], "parameters": ls.parameters}
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "ShaftFit", "version": "1"}, "results": results}).json()
    evs = rep["evaluations"]
    assert [e["criterion"] for e in evs] == ["minimum_circumscribed"] * 2
    assert evs[0]["verdict"] == "conformance"
    assert evs[1]["verdict"] == "non-conformance" and rep["verdict"] == "non-conformance"


# --- the maximum inscribed cylinder through POST /v1/fits, the command line and a test run --------------------

def _bore(seed=3, n=24):
    from reference.datasets.contacts.cylinder import construct_maximum_inscribed

    con = construct_maximum_inscribed(np.random.default_rng(seed), "average", n, 5)
    return con, [list(p) for p in con.points]


def test_post_fits_and_fitref_fit_answer_the_maximum_inscribed_cylinder(fit_client, tmp_path):
    con, pts = _bore(seed=4)
    r = fit_client.post("/v1/fits", json={"feature": "cylinder", "criterion": "maximum_inscribed", "points": pts})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got == fit("cylinder", pts, criterion="maximum_inscribed").to_dict()
    assert got["status"] == "certified" and got["optimality"] == "local" and got["certified_digits"] >= 30
    assert sorted(got["contacts"]["points"]) == sorted(con.contacts)
    f = tmp_path / "pts.txt"
    f.write_text("\n".join(" ".join(p) for p in pts) + "\n")
    r = CliRunner().invoke(app, ["fit", "cylinder", str(f), "--criterion", "maximum_inscribed"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["parameters"] == got["parameters"]


def test_a_test_run_hands_out_and_scores_maximum_inscribed_cylinders(client, make_participant_here):
    key = make_participant_here()
    r = client.post("/v1/test-runs", headers={"X-API-Key": key},
                    json={"features": ["cylinder"], "criteria": {"cylinder": "maximum_inscribed"},
                          "datasets_per_feature": 2, "difficulty": "average", "mpe": {"length": "0.0000001"}})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [d["criterion"] for d in view["datasets"]] == ["maximum_inscribed"] * 2
    assert all("reference" not in d for d in view["datasets"])
    ours = [fit("cylinder", d["points"], criterion="maximum_inscribed") for d in view["datasets"]]
    assert [f.status for f in ours] == ["certified", "certified"]
    results = [{"dataset_id": d["id"], "parameters": f.parameters} for d, f in zip(view["datasets"], ours)]
    # the second result: the least-squares cylinder, larger than the inscribed one (points lie inside it)
    ls = fit("cylinder", view["datasets"][1]["points"])
    results[1] = {"dataset_id": view["datasets"][1]["id"], "parameters": ls.parameters}
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "BoreFit", "version": "1"}, "results": results}).json()
    evs = rep["evaluations"]
    assert [e["criterion"] for e in evs] == ["maximum_inscribed"] * 2
    assert evs[0]["verdict"] == "conformance"
    assert evs[1]["verdict"] == "non-conformance" and rep["verdict"] == "non-conformance"
