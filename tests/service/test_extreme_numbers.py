"""Extreme numbers are bad input, not a crash (issue 11): 422 / exit 2 with one short sentence, never a 500.

Huge and tiny exponents, 100 000-digit strings and integers, coordinates spanning hundreds of orders of
magnitude: on POST /v1/evaluations, a test run's results, the web form, POST /v1/fits and ``fitref fit``.
"""
from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from service.cli import app as cli_app

from .conftest import error_of
from .factories import exact_parameters, sphere_points

runner = CliRunner()

LONG = "1" * 100_000
# (raw JSON text of the radius, the sentence's start)
EXTREME_RADII = [
    ('"1e999999999"', "'radius' in the result is too large (1E+999999999): fitref reads magnitudes below 1e100"),
    ("1e999999999", "'radius' in the result is too large (1E+999999999): fitref reads magnitudes below 1e100"),
    ('"1e-999999999"', "'radius' in the result is too small (1E-999999999): fitref reads 0 and magnitudes from "
                       "1e-400; write 0 for a value this close to it"),
    ("1e-999999999", "'radius' in the result is too small"),
    (f'"{LONG}"', "'radius' in the result has 100000 significant digits; fitref reads at most 1000"),
    (LONG, "'radius' in the result has 100000 significant digits; fitref reads at most 1000"),
    (f'"0.{LONG}"', "'radius' in the result has 100000 significant digits; fitref reads at most 1000"),
    ('"1e308"', "'radius' in the result is too large (1E+308)"),
    (f'"x{LONG}"', "'radius' in the result must be a number, got 'x1111111111111111111…11111111' (100001 characters)"),
]


def _body(doc, radius_text, **extra):
    p = exact_parameters(doc)
    center = ", ".join(json.dumps(c) for c in p["center"])
    more = "".join(f', "{k}": {json.dumps(v)}' for k, v in extra.items())
    return f'{{"dataset_id": "{doc["id"]}", "parameters": {{"center": [{center}], "radius": {radius_text}}}{more}}}'


@pytest.mark.parametrize("radius, sentence", EXTREME_RADII)
def test_evaluations_refuse_extreme_numbers_with_one_short_sentence(client, suite_docs, radius, sentence):
    r = client.post("/v1/evaluations", content=_body(suite_docs[0], radius).encode(),
                    headers={"content-type": "application/json"})
    detail = error_of(r, 422)["detail"]
    assert detail.startswith(sentence) and len(r.content) < 1000


def test_a_tiny_or_large_but_readable_number_is_scored(client, suite_docs):
    doc = suite_docs[0]
    p = exact_parameters(doc)
    for value in ("1e-400", "-3e-320", "9.99e99", "1." + "1" * 999):
        body = {"dataset_id": doc["id"], "parameters": {"center": [value] + p["center"][1:], "radius": p["radius"]},
                "mpe": {"length": "0.001"}}
        r = client.post("/v1/evaluations", json=body)
        assert r.status_code == 201, r.text
        assert r.json()["verdict"] == "non-conformance"


def test_the_web_form_shows_the_sentence(client, suite_docs):
    doc = suite_docs[0]
    p = exact_parameters(doc)
    for radius, sentence in (('"1e999999999"', "is too large"), (LONG, "has 100000 significant digits")):
        text = f'{{"center": {json.dumps(p["center"])}, "radius": {radius}}}'
        r = client.post("/submit", data={"dataset_id": doc["id"], "parameters": text},
                        headers={"origin": "http://testserver"})   # the form's own page sends it
        error = re.search(r'<p class="error" id="error">(.*?)</p>', r.text).group(1)
        assert r.status_code == 422 and sentence in error and len(error) < 300   # the form keeps the text itself


def test_test_run_results_refuse_extreme_numbers(client, make_participant):
    _, key = make_participant("extreme")
    r = client.post("/v1/test-runs", json={"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"},
                    headers={"X-API-Key": key})
    assert r.status_code == 201, r.text
    view = r.json()
    d = view["datasets"][0]
    body = ('{"software": {"name": "X", "version": "1"}, "results": [{"dataset_id": "%s", '
            '"parameters": {"center": [0, 0, 0], "radius": "1e999999999"}}]}' % d["id"])
    r = client.post(f"/v1/test-runs/{view['id']}/results", content=body.encode(),
                    headers={"X-API-Key": key, "content-type": "application/json"})
    assert "is too large (1E+999999999)" in error_of(r, 422)["detail"]
    # a result's "numbers" rule is checked with the rest of its document
    body = ('{"software": {"name": "X", "version": "1"}, "results": [{"dataset_id": "%s", "numbers": "float", '
            '"parameters": {"center": [0, 0, 0], "radius": 1}}]}' % d["id"])
    r = client.post(f"/v1/test-runs/{view['id']}/results", content=body.encode(),
                    headers={"X-API-Key": key, "content-type": "application/json"})
    assert r.status_code == 422 and "numbers" in error_of(r, 422)["detail"]
    # and a valid one is taken: the run is scored (once)
    body = ('{"software": {"name": "X", "version": "1"}, "results": [{"dataset_id": "%s", "numbers": "binary64", '
            '"parameters": {"center": ["0", "0", "0"], "radius": "1"}}]}' % d["id"])
    r = client.post(f"/v1/test-runs/{view['id']}/results", content=body.encode(),
                    headers={"X-API-Key": key, "content-type": "application/json"})
    assert r.status_code == 201, r.text


def _points_text(rows):
    return "[" + ", ".join("[" + ", ".join(rows_i) + "]" for rows_i in rows) + "]"


BAD_POINTS = [
    ("1e300", "coordinate 1 of point 3 is too large (1E+300): fitref reads magnitudes below 1e100"),
    ('"1e300"', "coordinate 1 of point 3 is too large (1E+300): fitref reads magnitudes below 1e100"),
    (LONG, "coordinate 1 of point 3 has 100000 significant digits; fitref reads at most 1000"),
    ('"1e-5000"', "coordinate 1 of point 3 is too small (1E-5000)"),
]


@pytest.mark.parametrize("x, sentence", BAD_POINTS)
def test_fits_refuse_extreme_coordinates(fit_client, x, sentence):
    rows = [[json.dumps(c) for c in p] for p in sphere_points(n=12)]
    rows[2][0] = x
    body = '{"feature": "sphere", "points": %s}' % _points_text(rows)
    r = fit_client.post("/v1/fits", content=body.encode(), headers={"content-type": "application/json"})
    detail = error_of(r, 422)["detail"]
    assert detail.startswith(sentence) and len(r.content) < 1000


def test_fits_of_points_with_hundreds_of_digits_or_orders_of_magnitude_are_answered(fit_client):
    rows = [[json.dumps(c) for c in p] for p in sphere_points(n=12)]
    rows[2][0] = '"1.' + "3" * 250 + '"'          # a 251-digit coordinate: fitted, not a crash
    rows[4][1] = '"1e-300"'                         # beside ones 300 orders of magnitude larger
    r = fit_client.post("/v1/fits", content=('{"feature": "sphere", "points": %s}' % _points_text(rows)).encode(),
                        headers={"content-type": "application/json"})
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "certified"
    rows[6][2] = '"9e99"'                           # and one 1e99 away: one sentence, or an answer
    r = fit_client.post("/v1/fits", content=('{"feature": "sphere", "points": %s}' % _points_text(rows)).encode(),
                        headers={"content-type": "application/json"})
    assert r.status_code in (200, 422), r.text
    if r.status_code == 422:
        assert len(error_of(r, 422)["detail"]) < 300


def test_fitref_fit_refuses_extreme_coordinates_with_exit_2(tmp_path):
    rows = sphere_points(n=12)
    for x, sentence in (("1e300", "coordinate 1 of point 3 is too large (1E+300)"),
                        (LONG, "coordinate 1 of point 3 has 100000 significant digits")):
        rows[2][0] = x
        f = tmp_path / "points.txt"
        f.write_text("\n".join(" ".join(r) for r in rows))
        r = runner.invoke(cli_app, ["fit", "sphere", str(f), "--digits", "20"])
        assert r.exit_code == 2, r.output
        assert sentence in r.stderr and len(r.stderr) < 300 and r.stdout == ""
    rows[2][0] = "1." + "3" * 250
    f.write_text("\n".join(" ".join(r) for r in rows))
    r = runner.invoke(cli_app, ["fit", "sphere", str(f), "--digits", "20"])
    assert r.exit_code == 0 and r.stderr == "", r.stderr


def test_fitref_fit_prints_no_numpy_warnings_for_a_degenerate_start(tmp_path):
    """A torus on points of a sphere: float64 starts divide by zero; they are dropped, stderr stays clean."""
    rows = sphere_points(n=40)
    f = tmp_path / "points.txt"
    f.write_text("\n".join(" ".join(str(c) for c in p) for p in rows))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)   # a numpy warning would fail the command
        r = runner.invoke(cli_app, ["fit", "torus", str(f), "--digits", "15"])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    assert "RuntimeWarning" not in r.stderr and "Traceback" not in r.output
