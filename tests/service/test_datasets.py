import hashlib

from .conftest import error_of


def test_catalogue_lists_filters_and_pages(client, suite_docs):
    all_ = client.get("/v1/datasets").json()
    assert all_["count"] == len(suite_docs) and [d["id"] for d in all_["data"]] == sorted(d["id"] for d in suite_docs)
    spheres = client.get("/v1/datasets", params={"feature": "sphere"}).json()
    assert spheres["count"] == 2 and {d["feature"] for d in spheres["data"]} == {"sphere"}
    assert client.get("/v1/datasets", params={"feature": "sphere", "difficulty": "average"}).json()["count"] == 1
    page = client.get("/v1/datasets", params={"limit": 1, "offset": 1}).json()
    assert page["count"] == 3 and len(page["data"]) == 1 and page["data"][0]["id"] == all_["data"][1]["id"]


def test_limit_above_1000_is_refused(client):
    e = error_of(client.get("/v1/datasets", params={"limit": 1001}), 422)
    assert e["detail"] == "query field 'limit' is invalid: Input should be less than or equal to 1000"


def test_document_points_and_reference(client, suite_docs):
    doc = suite_docs[0]
    assert client.get(f"/v1/datasets/{doc['id']}").json() == doc
    pts = client.get(f"/v1/datasets/{doc['id']}/points").json()
    assert pts["points"] == doc["points"] and pts["dim"] == 3
    ref = client.get(f"/v1/datasets/{doc['id']}/reference").json()
    assert ref["parameters"] == doc["reference"]["parameters"] and ref["bounds"] == doc["reference"]["bounds"]


def test_csv_download_hashes_to_points_sha256(client, suite_docs):
    doc = suite_docs[2]
    r = client.get(f"/v1/datasets/{doc['id']}/points", params={"format": "csv"})
    assert r.headers["content-type"].startswith("text/csv")
    assert hashlib.sha256(r.content).hexdigest() == doc["points_sha256"]


def test_nist_ds_download(client, suite_docs):
    doc = suite_docs[0]
    lines = client.get(f"/v1/datasets/{doc['id']}/points", params={"format": "ds"}).text.split("\n")
    assert lines[0] == str(len(doc["points"])) and lines[-1] == ""
    assert [line.split("\t") for line in lines[1:-1]] == doc["points"]
    two = client.get(f"/v1/datasets/{suite_docs[2]['id']}/points", params={"format": "ds"}).text.split("\n")
    assert two[1].split("\t") == suite_docs[2]["points"][0] + ["0"]


def test_unknown_dataset_and_format(client):
    assert error_of(client.get("/v1/datasets/nope"), 404) == {"error": "DatasetNotFound",
                                                              "detail": "there is no dataset with id 'nope'"}
    assert error_of(client.get("/v1/datasets/nope/reference"), 404)["error"] == "DatasetNotFound"
    e = error_of(client.get("/v1/datasets/sphere-test-001/points", params={"format": "xls"}), 422)
    assert e["detail"].startswith("query field 'format' is invalid")


def test_open_suite_reload_is_idempotent_and_follows_changes(app, client, suite_dir, suite_docs, tmp_path):
    import json
    import shutil

    from service.db import load_open_suite

    from .factories import dataset_document, write_suite

    engine = app.state.engine
    assert load_open_suite(engine, suite_dir) == 0   # unchanged hashes: nothing reloaded
    # a copy of the suite, then changed as a regeneration would change it: one dataset gets new points
    # (same id, new hash in the manifest) and one dataset is added
    copy = shutil.copytree(suite_dir, tmp_path / "suite")
    assert load_open_suite(engine, copy) == 0
    changed = dataset_document("sphere", "sphere-test-002", 26, "average")
    added = dataset_document("circle2d", "circle2d-test-002", 12, "upper")
    assert changed["points_sha256"] != suite_docs[1]["points_sha256"]
    write_suite(copy, [suite_docs[0], changed, suite_docs[2], added])
    assert json.loads((copy / "manifest.json").read_text())["datasets"][1]["points_sha256"] == changed["points_sha256"]
    assert load_open_suite(engine, copy) == 2        # exactly the changed and the added dataset
    assert client.get("/v1/datasets/sphere-test-002").json() == changed
    assert client.get("/v1/datasets/sphere-test-002/points").json()["points"] == changed["points"]
    assert client.get("/v1/datasets/circle2d-test-002").json() == added
    catalogue = client.get("/v1/datasets").json()
    assert catalogue["count"] == 4
    assert next(d for d in catalogue["data"] if d["id"] == "sphere-test-002")["n_points"] == 26
    assert client.get(f"/v1/datasets/{suite_docs[0]['id']}").json() == suite_docs[0]   # the others untouched
    assert load_open_suite(engine, copy) == 0        # and the changed suite reloads to nothing again
