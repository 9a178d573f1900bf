from decimal import Decimal

import pytest
from sqlalchemy import text
from sqlalchemy.exc import DBAPIError

from .conftest import error_of
from .factories import exact_parameters


def _shifted(doc, dx="0.0004"):
    p = exact_parameters(doc)
    p["center"] = [str(Decimal(p["center"][0]) + Decimal(dx))] + p["center"][1:]
    return p


def test_evaluation_is_scored_stored_and_returned_identically(client, suite_docs):
    doc = suite_docs[0]
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": _shifted(doc),
                                              "mpe": {"length": "0.01"}, "software": {"name": "MyFit", "version": "2.1"}})
    assert r.status_code == 201, r.text
    e = r.json()
    assert e["id"].startswith("ev_") and r.headers["location"] == f"/v1/evaluations/{e['id']}"
    sep = e["measures"]["separation"]
    # a centre moved by 0.0004 along x: the separation is that, within its guaranteed bound
    assert abs(Decimal(sep["value"]) - Decimal("0.0004")) <= Decimal(sep["bound"])
    assert sep["verdict"] == "conformance" and e["verdict"] == "conformance"
    assert e["points_sha256"] == doc["points_sha256"] and e["software"] == {"name": "MyFit", "version": "2.1"}
    g = client.get(f"/v1/evaluations/{e['id']}")
    assert g.status_code == 200 and g.json() == e


def test_report_is_the_offline_comparison_document(client, suite_docs):
    from reference.compare import compare_dataset

    doc = suite_docs[0]
    params = _shifted(doc)
    e = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": params}).json()
    offline = compare_dataset(doc, {"feature": "sphere", "parameters": params}).to_dict(doc["id"])
    assert {k: e[k] for k in offline} == offline


def test_json_numbers_keep_every_digit(client, suite_docs):
    doc = suite_docs[0]
    p = exact_parameters(doc)
    body = ('{"dataset_id": "%s", "parameters": {"center": [%s, %s, %s], "radius": %s}}'
            % (doc["id"], *p["center"], p["radius"])).encode()
    e = client.post("/v1/evaluations", content=body, headers={"content-type": "application/json"}).json()
    assert e["submission"]["parameters"] == p          # 36-digit numbers, not floats
    assert Decimal(e["measures"]["separation"]["bound"]) < Decimal("1e-30")


def test_batch_is_scored_and_stored_whole(client, suite_docs):
    items = [{"dataset_id": d["id"], "parameters": exact_parameters(d)} for d in suite_docs]
    r = client.post("/v1/evaluations", json=items)
    assert r.status_code == 201
    out = r.json()
    assert [e["dataset_id"] for e in out] == [d["id"] for d in suite_docs]
    for e in out:
        assert client.get(f"/v1/evaluations/{e['id']}").json() == e


def test_batch_with_one_bad_item_stores_nothing(client, suite_docs):
    good = {"dataset_id": suite_docs[0]["id"], "parameters": exact_parameters(suite_docs[0])}
    bad = {"dataset_id": suite_docs[1]["id"], "parameters": {"center": ["1", "2"], "radius": "1"}}
    body = error_of(client.post("/v1/evaluations", json=[good, bad]), 422)
    assert body["detail"].startswith("item 2 of the batch: ")
    with client.app.state.engine.connect() as c:
        assert c.execute(text("select count(*) from evaluations")).scalar() == 0


@pytest.mark.parametrize("params, sentence", [
    ({"center": ["1", "2"], "radius": "1"}, "'center' of a sphere in the result needs 3 coordinates, got 2"),
    ({"center": ["1", "2", "3"], "radius": "-1"}, "'radius' of a sphere in the result must not be negative, got -1"),
])
def test_bad_parameters_get_one_sentence(client, suite_docs, params, sentence):
    r = client.post("/v1/evaluations", json={"dataset_id": suite_docs[0]["id"], "parameters": params})
    assert error_of(r, 422)["detail"] == sentence


def test_unknown_dataset_is_404_not_422(client):
    r = client.post("/v1/evaluations", json={"dataset_id": "nope", "parameters": {"radius": 1}})
    assert error_of(r, 404) == {"error": "DatasetNotFound", "detail": "there is no dataset with id 'nope'"}
    assert error_of(client.get("/v1/evaluations/ev_nope"), 404)["error"] == "EvaluationNotFound"


def test_malformed_json_nan_and_infinity_are_400(client, suite_docs):
    h = {"content-type": "application/json"}
    assert error_of(client.post("/v1/evaluations", content=b'{"dataset_id": ', headers=h), 400)["error"] == "MalformedJSON"
    for const in (b"NaN", b"Infinity", b"-Infinity"):
        body = b'{"dataset_id": "%s", "parameters": {"center": [1, 2, 3], "radius": %s}}' % (suite_docs[0]["id"].encode(), const)
        e = error_of(client.post("/v1/evaluations", content=body, headers=h), 400)
        assert e["detail"] == f"the request body is not valid JSON ({const.decode()} is not a number JSON allows)"


def test_nan_as_a_string_is_rejected_by_the_comparison(client, suite_docs):
    r = client.post("/v1/evaluations", json={"dataset_id": suite_docs[0]["id"],
                                              "parameters": {"center": ["1", "2", "3"], "radius": "nan"}})
    assert "finite" in error_of(r, 422)["detail"]


def test_missing_field_is_a_validation_sentence(client):
    e = error_of(client.post("/v1/evaluations", json={"parameters": {}}), 422)
    assert e == {"error": "ValidationFailed", "detail": "body field 'dataset_id' is invalid: Field required"}


def test_oversized_body_is_413(client, settings):
    limit = settings.body_limits()[("POST", "/v1/evaluations")]
    big = b'{"dataset_id": "x", "parameters": {"radius": "' + b"1" * limit + b'"}}'
    e = error_of(client.post("/v1/evaluations", content=big, headers={"content-type": "application/json"}), 413)
    assert e["detail"] == f"the request body is larger than the {limit} bytes POST /v1/evaluations accepts"


def test_too_large_a_batch_is_refused(client, settings, suite_docs):
    item = {"dataset_id": suite_docs[0]["id"], "parameters": exact_parameters(suite_docs[0])}
    e = error_of(client.post("/v1/evaluations", json=[item] * (settings.max_batch + 1)), 422)
    assert e["detail"] == f"a batch holds at most {settings.max_batch} results, got {settings.max_batch + 1}"
    assert error_of(client.post("/v1/evaluations", json=[]), 422)["detail"] == "the batch is empty; send at least one result"


def test_stored_reports_cannot_be_changed(client, suite_docs):
    e = client.post("/v1/evaluations", json={"dataset_id": suite_docs[0]["id"],
                                              "parameters": exact_parameters(suite_docs[0])}).json()
    with pytest.raises(DBAPIError, match="evaluations are immutable"):
        with client.app.state.engine.begin() as c:
            c.execute(text("update evaluations set verdict = 'conformance' where id = :i"), {"i": e["id"]})
    assert client.get(f"/v1/evaluations/{e['id']}").json() == e


def test_participant_history_lists_own_evaluations(client, make_participant, suite_docs):
    _, key = make_participant("alice")
    _, other = make_participant("bob")
    item = {"dataset_id": suite_docs[0]["id"], "parameters": exact_parameters(suite_docs[0])}
    mine = [client.post("/v1/evaluations", json=item, headers={"X-API-Key": key}).json()["id"] for _ in range(3)]
    client.post("/v1/evaluations", json=item, headers={"X-API-Key": other})
    client.post("/v1/evaluations", json=item)
    h = client.get("/v1/participants/me/evaluations", headers={"X-API-Key": key}).json()
    assert h["count"] == 3 and sorted(e["id"] for e in h["data"]) == sorted(mine)
    page = client.get("/v1/participants/me/evaluations?limit=2&offset=2", headers={"X-API-Key": key}).json()
    assert len(page["data"]) == 1


def test_a_json_number_is_the_double_it_denotes_and_a_string_its_written_digits(client, suite_docs):
    """Issue 11: float64 results written by json.dumps are scored at half an ulp, not at their shortest repr."""
    import json

    doc = suite_docs[0]
    p = exact_parameters(doc)
    floats = {"center": [float(x) for x in p["center"]], "radius": float(p["radius"])}
    mpe = {"length": "1e-9"}
    body = json.dumps({"dataset_id": doc["id"], "parameters": floats, "mpe": mpe}).encode()
    e = client.post("/v1/evaluations", content=body, headers={"content-type": "application/json"}).json()
    assert e["verdict"] == "conformance"
    assert Decimal(e["measures"]["radius_difference"]["bound_quantization"]) < Decimal("1e-13")
    # stored as the JSON numbers they were: the same doubles when read again
    assert e["submission"]["parameters"] == floats and "numbers" not in e["submission"]
    strings = {"center": [repr(x) for x in floats["center"]], "radius": repr(floats["radius"])}
    s = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": strings, "mpe": mpe}).json()
    # half a unit in the 17th digit of a radius of about 5: ≥ 5e-17·5; the double's half ulp is 4.4e-16 wide
    written = Decimal(5).scaleb(Decimal(strings["radius"]).as_tuple().exponent - 1)
    assert Decimal(s["measures"]["radius_difference"]["bound_quantization"]) >= written
    b = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": strings, "mpe": mpe,
                                             "numbers": "binary64"}).json()
    assert b["measures"] == e["measures"] and b["submission"]["numbers"] == "binary64"
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": strings, "numbers": "float"})
    assert r.status_code == 422


def test_the_web_form_takes_the_numbers_rule(client, suite_docs):
    import json
    import re

    doc = suite_docs[0]
    p = exact_parameters(doc)
    # the centre as short strings (3 decimals): ±5e-4 at their written digits, ±half an ulp as doubles
    short = {"center": [f"{float(x):.3f}" for x in p["center"]], "radius": p["radius"]}
    bound = {}
    for numbers in ("", "binary64", "decimal"):
        r = client.post("/submit", data={"dataset_id": doc["id"], "parameters": json.dumps(short), "mpe_length": "1",
                                         "numbers": numbers}, follow_redirects=False,
                        headers={"origin": "http://testserver"})   # the form's own page sends it
        assert r.status_code == 303
        e = client.get("/v1" + r.headers["location"]).json()
        bound[numbers] = Decimal(e["measures"]["separation"]["bound_quantization"])
        assert re.search(r'id="verdict" class="verdict conformance"', client.get(r.headers["location"]).text)
    assert bound[""] == bound["decimal"] >= Decimal("5e-4") and bound["binary64"] < Decimal("1e-13")


def test_an_undecided_measure_says_why_next_to_it(client, suite_docs):
    """Issue 11: the dominant source per measure in the JSON, and the sentence beside the verdict on the page."""
    import re

    doc = suite_docs[0]
    p = exact_parameters(doc)
    short = {"center": [f"{float(x):.2f}" for x in p["center"]], "radius": p["radius"]}   # ±0.005 per coordinate
    r = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": short, "mpe": {"length": "0.001"}})
    e = r.json()
    sep = e["measures"]["separation"]
    assert sep["verdict"] == "undecided" and sep["dominant_source"] == "quantization of parameters.center"
    assert "write it with more digits, or send it as JSON numbers" in sep["why_undecided"]
    rad = e["measures"]["radius_difference"]
    assert rad["verdict"] == "conformance" and rad["why_undecided"] is None
    page = client.get(f"/evaluations/{e['id']}").text
    why = re.search(r'<small class="why" id="why-separation">(.*?)</small>', page).group(1)
    assert "U comes mostly from the quantization of parameters.center" in why
    assert 'id="why-radius_difference"' not in page
