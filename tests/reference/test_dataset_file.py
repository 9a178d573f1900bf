import json

import pytest

from reference.datasets.dataset_file import dump_document, load_dataset, points_sha256, read_document, write_document
from reference.errors import InputError, NotFoundError


def _doc():
    pts = [["1.00000", "2.5", "-3"], ["0", "0", "1.25"]]
    return {"id": "t-1", "feature": "sphere", "criterion": "orthogonal", "points": pts,
            "reference": {"parameters": {"center": ["0", "0", "0"], "radius": "1"}}, "points_sha256": points_sha256(pts)}


def test_points_sha256_hashes_the_points_as_written():
    import hashlib

    assert points_sha256([["1.00000", "2.5"]]) == hashlib.sha256(b"1.00000,2.5\n").hexdigest()


def test_write_then_read_round_trips_and_is_valid_json(tmp_path):
    p = tmp_path / "t.json"
    write_document(_doc(), p)
    assert json.loads(p.read_text()) == _doc()
    assert read_document(p) == _doc()
    assert dump_document(_doc()) == p.read_text()


def test_tampered_points_are_rejected(tmp_path):
    doc = _doc()
    doc["points"][0][0] = "1.00001"
    p = tmp_path / "t.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="do not match their points_sha256"):
        read_document(p)


def test_unknown_id_and_missing_file(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"datasets": []}))
    with pytest.raises(NotFoundError, match="no dataset with id 'nope'"):
        load_dataset("nope", root=tmp_path)
    with pytest.raises(NotFoundError, match="no dataset file at"):
        load_dataset(str(tmp_path / "missing.json"))


def test_lookup_by_id(tmp_path):
    write_document(_doc(), tmp_path / "t.json")
    (tmp_path / "manifest.json").write_text(json.dumps({"datasets": [{"id": "t-1", "file": "t.json"}]}))
    assert load_dataset("t-1", root=tmp_path)["id"] == "t-1"
