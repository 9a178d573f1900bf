import re

from .factories import exact_parameters

SAME_ORIGIN = {"origin": "http://testserver"}   # what a browser sends with the form (service.security.same_origin)


def test_pages_render(client, suite_docs):
    assert "Certified reference fits" in client.get("/").text
    cat = client.get("/datasets", params={"feature": "sphere"}).text
    assert "sphere-test-001" in cat and "circle2d-test-001" not in cat
    page = client.get("/datasets/sphere-test-001").text
    assert suite_docs[0]["points_sha256"] in page and suite_docs[0]["reference"]["parameters"]["radius"] in page
    assert 'value="sphere-test-001"' in client.get("/submit", params={"dataset_id": "sphere-test-001"}).text


def test_pictures_are_svg(client):
    for url in ("/datasets/sphere-test-001/picture.svg", "/datasets/circle2d-test-001/picture.svg"):
        r = client.get(url)
        assert r.headers["content-type"] == "image/svg+xml" and b"<svg" in r.content[:500]


def test_form_submission_redirects_to_the_report(client, suite_docs):
    import json

    doc = suite_docs[0]
    r = client.post("/submit", data={"dataset_id": doc["id"], "parameters": json.dumps(exact_parameters(doc)),
                                     "mpe_length": "0.001", "software": "MyFit 2.1"}, follow_redirects=False,
                    headers=SAME_ORIGIN)
    assert r.status_code == 303
    url = r.headers["location"]
    report = client.get(url).text
    assert re.search(r'id="verdict" class="verdict conformance">conformance<', report)
    assert "MyFit 2.1" in report
    chart = client.get(url + "/chart.svg")
    assert chart.headers["content-type"] == "image/svg+xml"


def test_form_errors_are_shown_on_the_form(client):
    r = client.post("/submit", data={"dataset_id": "nope", "parameters": '{"radius": 1}'}, headers=SAME_ORIGIN)
    assert r.status_code == 404 and "there is no dataset with id &#39;nope&#39;" in r.text
    r = client.post("/submit", data={"dataset_id": "sphere-test-001", "parameters": "{radius"}, headers=SAME_ORIGIN)
    assert r.status_code == 422 and "the parameters are not valid JSON" in r.text


def test_html_clients_get_an_error_page(client):
    r = client.get("/datasets/nope", headers={"accept": "text/html"})
    assert r.status_code == 404 and "<html" in r.text and "there is no dataset with id" in r.text
