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
