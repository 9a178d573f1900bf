"""Hardening (issue 12): control characters in addresses, security headers, the form's Origin check, the database
file's mode, names that would misrepresent themselves on a certificate."""
from __future__ import annotations

import json
import stat
from pathlib import Path

import pytest

from .conftest import error_of
from .factories import exact_parameters

NUL_PATHS = ["/v1/datasets/%00", "/v1/datasets/%00/points", "/v1/datasets/%00/points?format=csv",
             "/v1/datasets/%00/reference", "/v1/evaluations/%00", "/v1/test-runs/%00", "/v1/test-runs/%00/report",
             "/v1/test-runs/%00/certificate", "/v1/test-runs/%00/certificate?format=json", "/datasets/%00",
             "/datasets/%00/picture.svg", "/evaluations/%00", "/evaluations/%00/chart.svg", "/v1/datasets/a%01b",
             "/v1/datasets/sphere-test-001%00"]
NUL_QUERIES = ["/v1/datasets?feature=%00", "/v1/datasets?criterion=sph%00ere", "/v1/datasets?difficulty=%00",
               "/v1/datasets?suite=%00", "/datasets?feature=%00", "/submit?dataset_id=%00", "/v1/datasets?%00=x"]


def test_control_characters_in_ids_are_not_found_on_every_database(client, make_participant):
    _, key = make_participant()
    for url in NUL_PATHS:
        e = error_of(client.get(url, headers={"X-API-Key": key}), 404)
        assert e["detail"] == "there is nothing at this address: its path holds a control character", url
    for url in NUL_QUERIES:
        e = error_of(client.get(url), 422)
        assert "holds a control character" in e["detail"], url
    e = error_of(client.post("/v1/test-runs/%00/results", json={"software": {"name": "x"}, "results": []},
                             headers={"X-API-Key": key}), 404)
    # ids in a JSON body reach the database lookups: a NUL there is not found either
    e = error_of(client.post("/v1/evaluations", json={"dataset_id": "\u0000", "parameters": {"radius": 1}}), 404)
    assert e["detail"] == "there is no dataset with id '\\x00'"


def test_every_response_carries_the_security_headers(client, settings):
    urls = ["/", "/v1/health", "/v1/datasets/nope", "/datasets", "/datasets/sphere-test-001/picture.svg", "/docs",
            "/v1/datasets/%00", "/openapi.json"]
    responses = [client.get(u) for u in urls]
    responses.append(client.post("/v1/evaluations", content=b"x" * (settings.max_body_bytes + 1),
                                 headers={"content-type": "application/json"}))
    assert responses[-1].status_code == 413
    for u, r in zip(urls + ["413"], responses):
        h = r.headers
        assert h["x-content-type-options"] == "nosniff" and h["x-frame-options"] == "DENY", u
        assert h["referrer-policy"] == "same-origin", u
        csp = h["content-security-policy"]
        assert "frame-ancestors 'none'" in csp and "base-uri 'none'" in csp, u
        if u != "/docs":
            assert "default-src 'none'" in csp and "script-src" not in csp, u


def test_the_form_takes_posts_from_its_own_pages_only(client, suite_docs):
    doc = suite_docs[0]
    form = {"dataset_id": doc["id"], "parameters": json.dumps(exact_parameters(doc))}
    for headers in ({}, {"origin": "https://evil.example"}, {"origin": "null"},
                    {"referer": "https://evil.example/page"}):
        r = client.post("/submit", data=form, headers=headers, follow_redirects=False)
        assert r.status_code == 403, headers
        assert "the form must be sent from this service&#39;s own page" in r.text
    for headers in ({"origin": "http://testserver"}, {"referer": "http://testserver/submit"}):
        assert client.post("/submit", data=form, headers=headers, follow_redirects=False).status_code == 303


def test_the_sqlite_file_is_private(client, settings):
    if not settings.url.startswith("sqlite"):
        pytest.skip("SQLite only")
    assert client.get("/v1/health").status_code == 200
    db = Path(settings.url[len("sqlite:///"):])
    client.post("/v1/evaluations", json={"dataset_id": "sphere-test-001", "parameters": {"radius": 1,
                                                                                          "center": [0, 0, 0]}})
    for p in (db, db.with_name(db.name + "-wal"), db.with_name(db.name + "-shm")):
        assert stat.S_IMODE(p.stat().st_mode) == 0o600, p


@pytest.mark.parametrize("name", ["fit\u202eexe.fdp", "fit\u0000", "two\nlines", "iso\u2067late", "a\u200fb"])
def test_names_with_control_or_bidi_characters_are_refused(client, suite_docs, name):
    from sqlalchemy.orm import Session

    from service import crud
    from service.errors import SubmissionRejected

    doc = suite_docs[0]
    body = {"dataset_id": doc["id"], "parameters": exact_parameters(doc), "software": {"name": name, "version": "1"}}
    e = error_of(client.post("/v1/evaluations", json=body), 422)
    assert "the software's name holds a control or bidirectional-formatting character (U+" in e["detail"]
    body["software"] = {"name": "ok", "version": name}
    assert "the software's version holds" in error_of(client.post("/v1/evaluations", json=body), 422)["detail"]
    with Session(client.app.state.engine) as s:
        with pytest.raises(SubmissionRejected, match=r"a participant's name holds a control or bidirectional-"
                                                     r"formatting character \(U\+[0-9A-F]{4}\)"):
            crud.create_participant(session=s, name=f"lab {name}")
