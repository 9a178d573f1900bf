"""A real browser (Debian's chromium, driven by Playwright) submits a result through the form."""
from __future__ import annotations

import json
import os
import shutil

import pytest

from ..resources import unavailable
from .factories import exact_parameters
from .test_persistence import Server

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--disable-quic"]

pytestmark = pytest.mark.browser


@pytest.fixture
def server(tmp_path, suite_dir):
    if not shutil.which(CHROMIUM):
        unavailable("Debian's chromium is not installed (apt-get install -y chromium)")
    env = {**os.environ, "FITREF_DATA_DIR": str(tmp_path / "data"), "FITREF_DATASETS_DIR": str(suite_dir),
           "FITREF_SECRET_KEY": "k"}
    env.pop("FITREF_DATABASE_URL", None)
    srv = Server(env).start()
    yield srv
    srv.stop()


def test_submit_through_the_form_and_read_the_verdict(server, suite_docs, tmp_path):
    from playwright.sync_api import sync_playwright

    doc = suite_docs[0]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = browser.new_page()
            page.goto(f"{server.url}/datasets/{doc['id']}")
            page.click("text=Submit a result for this dataset")
            assert page.input_value("#dataset_id") == doc["id"]
            page.fill("#parameters", json.dumps(exact_parameters(doc)))
            page.fill("#mpe_length", "0.001")
            page.fill("#software", "MyFit 2.1")
            page.click("#submit")
            page.wait_for_url("**/evaluations/ev_*")
            assert page.text_content("#verdict") == "conformance"
            assert page.locator("#measures tr").count() == 1 + len(["separation", "radius_difference"])
            page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
        finally:
            browser.close()


# --- every page, at a desktop's and a phone's width, with nothing fetched from another host -------------------

WIDTHS = {"desktop": 1280, "phone": 390}


def _post(url, body, key=None):
    import urllib.request

    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json", **({"X-API-Key": key} if key else {})})
    with urllib.request.urlopen(req, timeout=300) as r:
        return json.load(r)


@pytest.fixture
def site_server(tmp_path):
    """A server over the committed suite (its NIST datasets and pictures are part of what is looked at)."""
    if not shutil.which(CHROMIUM):
        unavailable("Debian's chromium is not installed (apt-get install -y chromium)")
    env = {**os.environ, "FITREF_DATA_DIR": str(tmp_path / "data"), "FITREF_SECRET_KEY": "k"}
    for k in ("FITREF_DATABASE_URL", "FITREF_DATASETS_DIR"):
        env.pop(k, None)
    srv = Server(env).start()
    yield srv
    srv.stop()


def _committed(pred):
    from reference.datasets.dataset_file import load_dataset, read_manifest

    return load_dataset(next(e["id"] for e in read_manifest()["datasets"] if pred(e)))


def _site(server):
    """(name, path) of every kind of page, with the records behind them made through the API."""
    import subprocess
    import sys

    from reference.fitting.fit import fit

    doc = _committed(lambda e: e["suite"] == "open" and e["feature"] == "sphere" and e["n_points"] < 100)
    cyl = _committed(lambda e: e["suite"] == "open" and e["feature"] == "cylinder")
    scanned = _committed(lambda e: e["suite"] == "scanned")
    nist = _committed(lambda e: e["suite"] == "nist")
    ev = _post(f"{server.url}/v1/evaluations", {"dataset_id": doc["id"], "parameters": exact_parameters(doc),
                                                "mpe": {"length": "0.001"}, "software": {"name": "MyFit", "version": "2.1"}})
    key = subprocess.run([sys.executable, "-m", "service.cli", "participants", "add", "lab"], env=server.env,
                         check=True, capture_output=True, text=True).stdout.strip()
    run = _post(f"{server.url}/v1/test-runs", {"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower",
                                                "mpe": {"length": "0.01"}}, key)
    results = [{"dataset_id": d["id"], "parameters": fit("sphere", d["points"]).parameters} for d in run["datasets"]]
    _post(f"{server.url}/v1/test-runs/{run['id']}/results", {"software": {"name": "MyFit", "version": "2.1"},
                                                              "results": results}, key)
    _post(f"{server.url}/v1/evaluations", {"dataset_id": cyl["id"], "parameters": exact_parameters(cyl),
                                           "mpe": {"length": "1e-40", "angle": "1e-40"}}, key)
    still_open = _post(f"{server.url}/v1/test-runs", {"features": ["circle2d"], "datasets_per_feature": 2,
                                                       "difficulty": "lower"}, key)
    pages = [("home", "/"), ("catalogue", "/datasets"), ("catalogue-filtered", "/datasets?feature=sphere"),
             ("dataset", f"/datasets/{doc['id']}"), ("submit", f"/submit?dataset_id={doc['id']}"),
             ("report", f"/evaluations/{ev['id']}"), ("certificate", f"/v1/test-runs/{run['id']}/certificate"),
             ("not-found", "/datasets/nosuch"), ("docs", "/docs"), ("conventions", "/conventions"),
             ("dataset-nist", f"/datasets/{nist['id']}"), ("dataset-cylinder", f"/datasets/{cyl['id']}"),
             ("dataset-scanned", f"/datasets/{scanned['id']}"), ("me", "/me"),
             ("test-run-open", f"/test-runs/{still_open['id']}"), ("test-run-report", f"/test-runs/{run['id']}")]
    return pages, {"dataset-nist": 1 + len(nist["nist"]["agreement"])}, key


def test_every_page_loads_from_this_server_alone(site_server, tmp_path):
    """No request leaves 127.0.0.1 (Swagger UI's assets included), no asset is missing, and each page is
    photographed at 1280 and 390 px (into $FITREF_SCREENSHOTS when set, to be looked at)."""
    from playwright.sync_api import sync_playwright

    shots = os.environ.get("FITREF_SCREENSHOTS") or str(tmp_path / "shots")
    os.makedirs(shots, exist_ok=True)
    server = site_server
    pages, nist_rows, key = _site(server)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            for width_name, width in WIDTHS.items():
                ctx = browser.new_context(viewport={"width": width, "height": 900})
                foreign, failed = [], []
                ctx.on("request", lambda r: None if r.url.split("blob:", 1)[-1].startswith(server.url + "/")
                       or r.url.startswith("data:") else foreign.append(r.url))
                ctx.on("requestfailed", lambda r: failed.append(f"{r.url} ({r.failure})"))
                ctx.on("response", lambda r: failed.append(f"{r.url} ({r.status})")
                       if r.status >= 400 and not r.url.endswith("/datasets/nosuch") else None)
                page = ctx.new_page()  # sign in first: the run pages and the history are the participant's
                page.goto(f"{server.url}/sign-in", wait_until="networkidle")
                page.screenshot(path=os.path.join(shots, f"sign-in-{width}.png"), full_page=True)
                page.fill("#api_key", key)
                page.click("#sign-in")
                page.wait_for_url("**/me")
                page.close()
                for name, path in pages:
                    page = ctx.new_page()
                    resp = page.goto(server.url + path, wait_until="networkidle")
                    assert resp is not None and resp.status == (404 if name == "not-found" else 200), (path, resp and resp.status)
                    if name == "docs":
                        page.wait_for_selector(".opblock", timeout=20000)  # Swagger UI rendered the operations
                    if name in nist_rows:  # NIST's values, line by line, beside fitref's
                        assert page.locator("#nist tr").count() == nist_rows[name]
                    page.screenshot(path=os.path.join(shots, f"{name}-{width}.png"), full_page=True)
                    if width_name == "phone" and name != "docs":
                        # nothing wider than the screen: a table scrolls inside its own box, not the page
                        overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
                        assert overflow <= 1, f"{path} is {overflow} px wider than a {width} px screen"
                    page.close()
                ctx.close()
                assert foreign == [], f"requests to other hosts: {foreign}"
                assert failed == [], f"requests that failed: {failed}"
        finally:
            browser.close()
