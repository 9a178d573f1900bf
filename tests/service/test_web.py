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


def test_conventions_page_renders_the_repository_doc(client):
    from pathlib import Path

    html = client.get("/conventions").text
    for anchor in ("features-and-their-canonical-parameters", "accepted-alternative-forms", "nist-conventions",
                   "tracim-conventions", "comparison-measures", "what-a-submitted-number-means-quantization",
                   "uncertainty-and-the-verdict", "objective-excess"):
        assert f'id="{anchor}"' in html, anchor
    assert "(E_T − E_R)/E_R" in html and "<table>" in html
    # every page links it; the certificate does too (tests/service/test_test_runs.py makes one)
    assert 'href="/conventions"' in client.get("/").text
    root = Path(__file__).resolve().parents[2]
    for doc in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        text = doc.read_text()
        for outside in ("../shared", "shared/", "DESIGN.md", "CONVENTIONS.md"):
            assert outside not in text, f"{doc.name} names {outside!r}, which users do not have"


def test_unknown_filter_values_are_refused_not_empty(client):
    from .conftest import error_of

    e = error_of(client.get("/v1/datasets?feature=cilinder"), 422)
    assert e["detail"].startswith("unknown feature 'cilinder'; known features: circle2d")
    assert "known criteria" in error_of(client.get("/v1/datasets?criterion=gauss"), 422)["detail"]
    assert "known difficulties: lower, average, higher" in error_of(client.get("/v1/datasets?difficulty=easy"), 422)["detail"]
    assert "known suites" in error_of(client.get("/v1/datasets?suite=opn"), 422)["detail"]
    assert client.get("/v1/datasets?feature=cylinder").json()["count"] == 0   # known, just none loaded here
    page = client.get("/datasets?feature=cilinder", headers={"Accept": "text/html"})
    assert page.status_code == 422 and "unknown feature" in page.text
    polar = client.get("/datasets?coordinates=polar")
    assert polar.status_code == 200 and "0 datasets" in polar.text
    assert client.get("/datasets?coordinates=cartesian").text.count('href="/datasets/') >= 3


def test_dataset_page_shows_uncertainties_and_statistics(client, suite_docs):
    doc = suite_docs[0]
    html = client.get(f"/datasets/{doc['id']}").text
    cov = doc["reference"]["covariance"]
    i = cov["parameters"].index("radius")
    assert f"{float(cov['matrix'][i][i]) ** 0.5:.2g}" in html
    assert doc["reference"]["rms_residual"] in html and doc["reference"]["condition"] in html
    assert 'id="nist"' not in html


def test_submit_form_hint_follows_the_dataset_and_report_explains_its_dashes(client, suite_docs):
    import html as html_lib

    circle = next(d for d in suite_docs if d["feature"] == "circle2d")
    page = html_lib.unescape(client.get(f"/submit?dataset_id={circle['id']}").text)
    assert '"center": ["1.23456", "2.34567"], "radius": "10.00001"' in page and "a circle2d" in page
    assert '"center": ["1.23456", "2.34567", "3.45678"]' in html_lib.unescape(client.get("/submit").text)
    doc = next(d for d in suite_docs if d["feature"] == "sphere")
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": doc["reference"]["parameters"]})
    report = client.get(f"/evaluations/{r.json()['id']}").text
    assert "no MPE was given for lengths" in report
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": doc["reference"]["parameters"],
                                             "mpe": {"length": "0.01"}})
    assert 'id="no-mpe"' not in client.get(f"/evaluations/{r.json()['id']}").text


def test_residual_plot_distances_reproduce_the_references_rms():
    """The residuals drawn on dataset pages: their rms is the reference's rms_residual, for every feature."""
    import math

    from reference.datasets.dataset_file import load_dataset, read_manifest
    from service.web.pictures import signed_distances

    seen = set()
    for e in read_manifest()["datasets"]:
        if e["suite"] not in ("open", "stress") or e["criterion"] != "orthogonal" or (e["feature"], e["suite"]) in seen:
            continue
        seen.add((e["feature"], e["suite"]))
        d = load_dataset(e["id"])
        ref = d["reference"]
        res = signed_distances(d["feature"], ref["parameters"], d["points"], ref.get("frame_origin"))
        rms = math.sqrt(sum(x * x for x in res) / len(res))
        assert math.isclose(rms, float(ref["rms_residual"]), rel_tol=1e-6), e["id"]
    assert len({f for f, _ in seen}) == 14      # the 9 features of 2D and 3D, ellipse, ellipsoid, hyperplane, hypersphere, flat


def test_residual_plot_is_an_svg_on_the_dataset_page(client, suite_docs):
    doc = suite_docs[0]
    r = client.get(f"/datasets/{doc['id']}/residuals.svg")
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert 'id="residuals"' in client.get(f"/datasets/{doc['id']}").text


def test_catalogue_shows_each_datasets_size():
    from reference.datasets.dataset_file import load_dataset
    from service.web.pages import size_text

    cyl = load_dataset("cylinder-average-001")   # radius 3.84 mm, a 200° sector (its design)
    text = size_text(cyl)
    assert text.startswith("r 3.84 · 200° · ") and text.endswith(" across")
    assert size_text({"points": [["0", "0"], ["3", "4"]]}) == "5 across"
    scan = load_dataset("sphere-directional-scan-average-001")  # polar rows measured where they are in space
    assert size_text(scan).startswith("r 111 · ")


def test_catalogue_page_has_the_size_column(client, suite_docs):
    from service.web.pages import size_text

    page = client.get("/datasets").text
    assert "size (mm)" in page and size_text(suite_docs[0]) in page


def test_the_submit_form_hints_a_paraboloids_six_coefficients():
    import json

    from service.web.pages import example_parameters

    hint = json.loads(example_parameters("paraboloid"))
    assert list(hint) == ["coefficients"] and len(hint["coefficients"]) == 6
    assert len(json.loads(example_parameters("line2d"))["direction"]) == 2
