import io

import pytest

import reference.datasets.suites  # noqa: F401  (blind datasets come from the null-space generator: a broken import must fail)

from .conftest import error_of


def _order(client, key, **kw):
    body = {"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower", "mpe": {"length": "0.01"}, **kw}
    return client.post("/v1/test-runs", json=body, headers={"X-API-Key": key})


def _fit_of(points):
    from reference.fitting.fit import fit

    return fit("sphere", points).parameters


@pytest.fixture
def run(client, make_participant):
    _, key = make_participant("maker")
    r = _order(client, key)
    assert r.status_code == 201, r.text
    return key, r.json()


def test_run_hands_out_points_only_and_withholds_the_answer(client, run):
    key, view = run
    assert view["status"] == "open" and len(view["datasets"]) == 1
    d = view["datasets"][0]
    assert set(d) == {"id", "feature", "criterion", "coordinates", "units", "n_points", "points_sha256", "points"}
    assert d["coordinates"] == "cartesian"
    doc = client.get(f"/v1/datasets/{d['id']}").json()
    assert "reference" not in doc and "design" not in doc          # the design holds the seed
    e = error_of(client.get(f"/v1/datasets/{d['id']}/reference"), 403)
    assert e["error"] == "ReferenceWithheld"
    assert d["id"] not in [x["id"] for x in client.get("/v1/datasets?limit=1000").json()["data"]]
    r = client.post("/v1/evaluations", json={"dataset_id": d["id"], "parameters": {"center": [0, 0, 0], "radius": 1}})
    assert error_of(r, 403)["error"] == "ReferenceWithheld"
    assert client.get(f"/v1/test-runs/{view['id']}", headers={"X-API-Key": key}).json() == view


def test_results_once_then_report_certificate_and_revealed_reference(client, run):
    key, view = run
    d = view["datasets"][0]
    results = {"software": {"name": "MyFit", "version": "2.1"},
               "results": [{"dataset_id": d["id"], "parameters": _fit_of(d["points"])}]}
    url = f"/v1/test-runs/{view['id']}/results"
    assert error_of(client.get(f"/v1/test-runs/{view['id']}/certificate"), 409)["error"] == "ResultsPending"
    r = client.post(url, json=results, headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    rep = r.json()
    assert rep["verdict"] == "conformance" and rep["software"] == {"name": "MyFit", "version": "2.1"}
    assert rep["evaluations"][0]["points_sha256"] == d["points_sha256"]
    again = client.post(url, json=results, headers={"X-API-Key": key})
    assert error_of(again, 409)["error"] == "AlreadySubmitted"
    assert client.get(f"/v1/test-runs/{view['id']}/report").json() == rep
    assert client.get(f"/v1/datasets/{d['id']}/reference").status_code == 200
    html = client.get(f"/v1/test-runs/{view['id']}/certificate").text
    for s in (d["points_sha256"], "MyFit 2.1", "separation", "conformance", rep["certificate_sha256"]):
        assert s in html
    pdf = client.get(f"/v1/test-runs/{view['id']}/certificate?format=pdf")
    assert pdf.headers["content-type"] == "application/pdf"
    from pypdf import PdfReader

    textpdf = "".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf.content)).pages)
    for s in (view["id"], "MyFit 2.1", "separation", "conformance", d["points_sha256"][:40]):
        assert s in textpdf.replace("\n", "")
    hist = client.get("/v1/participants/me/evaluations", headers={"X-API-Key": key}).json()
    assert hist["count"] == 1 and hist["data"][0]["test_run_id"] == view["id"]


def test_results_must_cover_the_run_exactly(client, run):
    key, view = run
    d = view["datasets"][0]
    url = f"/v1/test-runs/{view['id']}/results"
    sw = {"name": "X"}
    p = {"center": ["0", "0", "0"], "radius": "1"}
    e = error_of(client.post(url, json={"software": sw, "results": [{"dataset_id": "other", "parameters": p}]},
                             headers={"X-API-Key": key}), 422)
    assert e["detail"] == f"dataset 'other' is not part of test run '{view['id']}'"
    two = [{"dataset_id": d["id"], "parameters": p}] * 2
    e = error_of(client.post(url, json={"software": sw, "results": two}, headers={"X-API-Key": key}), 422)
    assert e["detail"] == f"dataset '{d['id']}' has more than one result; give each dataset one"
    # nothing was stored by the refusals: the run still takes its one submission
    assert client.get(f"/v1/test-runs/{view['id']}", headers={"X-API-Key": key}).json()["status"] == "open"


def test_runs_need_a_key_and_belong_to_their_participant(client, run, make_participant):
    key, view = run
    _, other = make_participant("intruder")
    assert error_of(client.post("/v1/test-runs", json={"features": ["sphere"]}), 401)["error"] == "AuthenticationRequired"
    assert error_of(client.get(f"/v1/test-runs/{view['id']}", headers={"X-API-Key": "fr_wrong"}), 401)["error"] == "InvalidAPIKey"
    assert error_of(client.get(f"/v1/test-runs/{view['id']}", headers={"X-API-Key": other}), 403)["error"] == "NotYourTestRun"
    assert error_of(client.get("/v1/test-runs/run_nope", headers={"X-API-Key": key}), 404)["error"] == "TestRunNotFound"


def test_order_limits_and_unknown_features(client, make_participant, settings):
    _, key = make_participant()
    e = error_of(_order(client, key, features=["spear"]), 422)
    assert e["error"] == "UnknownFeatureError" and e["detail"].startswith("unknown feature 'spear'")
    n = settings.run_max_datasets // 2 + 1
    e = error_of(_order(client, key, features=["sphere", "circle2d"], datasets_per_feature=n), 422)
    assert e["detail"] == f"a test run holds at most {settings.run_max_datasets} datasets, asked for {2 * n}"


def test_blind_seeds_depend_on_the_secret_and_the_run():
    from service.services.test_runs import seed_for

    assert seed_for("k", "run_1", "sphere", 1) == seed_for("k", "run_1", "sphere", 1)
    assert len({seed_for("k", "run_1", "sphere", 1), seed_for("k2", "run_1", "sphere", 1),
                seed_for("k", "run_2", "sphere", 1), seed_for("k", "run_1", "sphere", 2)}) == 4


def test_a_run_can_ask_for_a_criterion_per_feature(client, make_participant):
    _, key = make_participant()
    r = _order(client, key, features=["circle3d"], criteria={"circle3d": "projected"})
    assert r.status_code == 201, r.text
    assert [d["criterion"] for d in r.json()["datasets"]] == ["projected"]
    e = error_of(_order(client, key, criteria={"circle3d": "projected"}), 422)
    assert e["detail"] == "a criterion is given for 'circle3d', which is not among the run's features"
    e = error_of(_order(client, key, criteria={"sphere": "chebyshev"}), 422)
    assert e["detail"] == ("the criterion 'chebyshev' is not available for a sphere; available: orthogonal, "
                           "directional, squared_lengths, quadratic_coefficients, minimum_zone, minimum_circumscribed, "
                           "maximum_inscribed")


def test_a_run_of_the_exact_criteria_hands_out_blind_datasets_and_scores_them_by_their_criterion(
        client, make_participant):
    """A Kåsa sphere and a paraboloid height fit: blind datasets generated by the exact route, scored with the
    criterion's own objective."""
    from reference.fitting.fit import fit

    _, key = make_participant("algebraic fitter")
    r = _order(client, key, features=["sphere", "paraboloid"], datasets_per_feature=1, difficulty="average",
               criteria={"sphere": "squared_lengths"}, mpe={"length": "0.000001"})
    assert r.status_code == 201, r.text
    view = r.json()
    assert sorted(d["criterion"] for d in view["datasets"]) == ["height", "squared_lengths"]
    results = [{"dataset_id": d["id"],
                "parameters": fit(d["feature"], d["points"], criterion=d["criterion"], digits=20).parameters}
               for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "AlgFit", "version": "1"}, "results": results}).json()
    assert rep["verdict"] == "conformance", rep
    assert {e["criterion"] for e in rep["evaluations"]} == {"height", "squared_lengths"}
    assert all(float(e["objective_excess"]) < 1e-20 for e in rep["evaluations"])


def test_a_directional_run_hands_out_scanned_points_and_scores_a_directional_fit(client, make_participant):
    """A scanner maker orders spheres by the directional criterion, fits along the rays, gets a certificate."""
    from reference.fitting.fit import fit

    _, key = make_participant("scanner maker")
    r = _order(client, key, criteria={"sphere": "directional"}, datasets_per_feature=2, difficulty="average",
               mpe={"length": "0.000000001"})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [d["criterion"] for d in view["datasets"]] == ["directional", "directional"]
    results = []
    for d in view["datasets"]:
        # the points are in the scanner's frame: a directional fit needs no centring, and the rays start at 0
        ours = fit("sphere", d["points"], criterion="directional", digits=20)
        assert ours.status == "certified"
        results.append({"dataset_id": d["id"], "parameters": ours.parameters})
    # a software that fits the orthogonal criterion instead fails: the criteria have different minimisers
    wrong = fit("sphere", view["datasets"][1]["points"], criterion="orthogonal", digits=20).parameters
    results[1] = {"dataset_id": view["datasets"][1]["id"], "parameters": wrong}
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "ScanFit", "version": "1"}, "results": results}).json()
    verdicts = [e["verdict"] for e in rep["evaluations"]]
    assert verdicts[0] == "conformance" and verdicts[1] == "non-conformance" and rep["verdict"] == "non-conformance"
    assert {e["criterion"] for e in rep["evaluations"]} == {"directional"}
    html = client.get(f"/v1/test-runs/{view['id']}/certificate").text
    assert "directional" in html and "ScanFit 1" in html


def test_a_scanned_run_hands_out_polar_scans_of_sphere_targets(client, make_participant):
    """A run of simulated scans: polar rows, the directional criterion, references withheld until the results."""
    from reference.fitting.fit import fit

    _, key = make_participant("lidar maker")
    r = _order(client, key, data="scanned", criteria={"sphere": "directional"}, datasets_per_feature=2,
               difficulty="higher", mpe={"length": "0.000001"})
    assert r.status_code == 201, r.text
    view = r.json()
    assert [(d["criterion"], d["coordinates"]) for d in view["datasets"]] == [("directional", "polar")] * 2
    d0 = view["datasets"][0]
    assert error_of(client.get(f"/v1/datasets/{d0['id']}/reference"), 403)["error"] == "ReferenceWithheld"
    results = [{"dataset_id": d["id"],
                "parameters": fit("sphere", d["points"], criterion="directional", coordinates="polar",
                                  digits=20).parameters} for d in view["datasets"]]
    rep = client.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                      json={"software": {"name": "ScanFit", "version": "2"}, "results": results}).json()
    assert rep["data"] == "scanned" and rep["verdict"] == "conformance"
    assert all(e["measurement_noise"]["noise"] == "range noise" for e in rep["evaluations"])
    ref = client.get(f"/v1/datasets/{d0['id']}/reference").json()
    assert ref["coordinates"] == "polar" and len(ref["sensitivities"]["rows"]) == d0["n_points"]
    html = client.get(f"/v1/test-runs/{view['id']}/certificate").text
    assert "simulated scans of sphere targets" in html


def test_scanned_runs_are_for_spheres_and_within_the_point_limit(client, make_participant):
    from service.errors import LimitExceeded
    from service.services.blind import blind_dataset

    with pytest.raises(LimitExceeded, match=r"a lower scanned sphere needs about \d+ points even at the coarsest "
                                            r"resolution, and this service's test runs take at most 50 per dataset"):
        blind_dataset(feature="sphere", criterion="orthogonal", difficulty="lower", seed=1, dataset_id="x",
                      max_points=50, data="scanned")
    small = blind_dataset(feature="sphere", criterion="orthogonal", difficulty="higher", seed=1, dataset_id="x",
                          max_points=150, data="scanned")
    assert small["n_points"] <= 150 and small["coordinates"] == "polar"
    _, key = make_participant()
    e = error_of(_order(client, key, data="scanned", features=["sphere", "cylinder"]), 422)
    assert e["detail"] == "scanned data are simulated for sphere targets only, and the run asks for 'cylinder'"
    e = error_of(_order(client, key, data="nope"), 422)
    assert e["error"] == "ValidationFailed"


def test_blind_datasets_are_certified_in_the_fit_workers_not_under_the_servers_precision_lock(client, make_participant):
    """While another thread of the server process holds the library's precision lock, a run is still generated."""
    import threading

    from reference.numerics.arith import PRECISION_LOCK

    _, key = make_participant("locked-out")
    answer = []
    with PRECISION_LOCK:              # held by this thread: in-process certification would wait for it
        t = threading.Thread(target=lambda: answer.append(_order(client, key)), daemon=True)
        t.start()
        t.join(120)
    assert answer and answer[0].status_code == 201, answer and answer[0].text


@pytest.mark.parametrize("msg,error,status", [
    ({"status": "error", "source": "reference", "kind": "GenerationError", "message": "every design was refused"},
     "GenerationFailed", 503),
    ({"status": "error", "source": "service", "kind": "LimitExceeded", "message": "too many points"},
     "LimitExceeded", 422),
    ({"status": "error", "source": "reference", "kind": "DegenerateDataError", "message": "collinear"},
     "DegenerateDataError", None),
])
def test_a_workers_refusal_comes_back_as_the_services_error(msg, error, status):
    from service.services.fitting import run_blind

    class Pool:
        def run(self, request, timeout_s):
            assert request["task"] == "blind" and request["arguments"]["feature"] == "sphere"
            return msg

    with pytest.raises(Exception) as info:
        run_blind(pool=Pool(), timeout_s=5, feature="sphere")
    assert type(info.value).__name__ == error
    if status is not None:
        assert info.value.status_code == status
