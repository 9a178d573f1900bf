"""The blind workflow in the web pages: sign in, order, download, submit, report, certificate, history."""
import json

import pytest

from reference.fitting.fit import fit


@pytest.fixture
def signed_in(client, make_participant):
    client.headers.update({"origin": "http://testserver"})   # what a browser sends with the pages' forms
    _, key = make_participant("Lab One")
    r = client.post("/sign-in", data={"api_key": key}, follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/me"
    cookie = r.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie
    return key


def test_every_form_of_the_run_pages_refuses_another_sites_origin(client, make_participant):
    _, key = make_participant("Lab Two")
    for path, data in (("/sign-in", {"api_key": key}), ("/sign-out", {}), ("/test-runs", {"features": ["sphere"]}),
                       ("/test-runs/run_x/results", {"software": "x", "results": "[]"})):
        for headers in ({"origin": "https://elsewhere.example"}, {}):
            r = client.post(path, data=data, headers={**headers, "accept": "text/html"}, follow_redirects=False)
            assert r.status_code == 403 and "own page (the request" in r.text, (path, headers, r.status_code)


def test_sign_in_refuses_an_unknown_key(client):
    client.headers.update({"origin": "http://testserver"})
    r = client.post("/sign-in", data={"api_key": "fr_nope"})
    assert r.status_code == 401 and "the API key is not known to this service" in r.text
    assert client.get("/me", follow_redirects=False).headers["location"] == "/sign-in"
    r = client.post("/test-runs", data={"features": ["sphere"]}, headers={"Accept": "text/html"})
    assert r.status_code == 401 and "sign in with your participant" in r.text and "/sign-in" in r.text


def test_order_download_submit_and_read_the_report(client, signed_in):
    assert "Lab One" in client.get("/me").text
    bad = client.post("/test-runs", data={"per_feature": "1"})
    assert bad.status_code == 422 and "tick at least one feature" in bad.text
    r = client.post("/test-runs", data={"features": ["sphere"], "per_feature": "1", "difficulty": "lower",
                                        "mpe_length": "0.01"}, follow_redirects=False)
    assert r.status_code == 303, r.text
    url = r.headers["location"]
    run_id = url.rsplit("/", 1)[-1]
    page = client.get(url).text
    view = client.get(f"/v1/test-runs/{run_id}", headers={"X-API-Key": signed_in}).json()
    (d,) = view["datasets"]
    assert d["id"] in page and f"/v1/datasets/{d['id']}/points?format=csv" in page and 'id="submit-results"' in page
    csv = client.get(f"/v1/datasets/{d['id']}/points?format=csv").text
    rows = [line.split(",") for line in csv.splitlines()]
    assert rows == d["points"]
    # refused with a sentence, and the run stays open
    r = client.post(f"{url}/results", data={"software": "MyFit", "results": "[{"})
    assert r.status_code == 422 and "the results are not valid JSON" in r.text and 'id="submit-results"' in r.text
    results = [{"dataset_id": d["id"], "parameters": fit("sphere", rows).parameters}]
    r = client.post(f"{url}/results", data={"software": "MyFit", "software_version": "2.1",
                                            "results": json.dumps(results)}, follow_redirects=False)
    assert r.status_code == 303, r.text
    page = client.get(url).text
    assert 'id="verdict" class="verdict conformance"' in page and "MyFit 2.1" in page
    assert f"/v1/test-runs/{run_id}/certificate" in page
    again = client.post(f"{url}/results", data={"software": "MyFit", "results": json.dumps(results)})
    assert again.status_code == 409 and "already submitted" in again.text
    me = client.get("/me").text
    assert run_id in me and "completed" in me and d["id"] in me   # the run and its evaluation in the history
    # a completed run's report is public, like GET /v1/test-runs/{id}/report
    client.post("/sign-out")
    assert client.get(url).status_code == 200


def test_an_open_run_is_its_participants_alone(client, signed_in, make_participant):
    r = client.post("/test-runs", data={"features": ["circle2d"], "per_feature": "1", "difficulty": "lower"},
                    follow_redirects=False)
    url = r.headers["location"]
    _, other = make_participant("Lab Two")
    client.post("/sign-in", data={"api_key": other})
    r = client.get(url, headers={"Accept": "text/html"})
    assert r.status_code == 403 and "belongs to another participant" in r.text
    client.post("/sign-out")
    assert client.get(url, headers={"Accept": "text/html"}).status_code == 401
