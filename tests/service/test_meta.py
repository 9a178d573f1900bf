import json

from reference.geometry import FEATURES, get_feature

from service.openapi import OPENAPI_PATH


def test_health(client):
    assert client.get("/v1/health").json()["status"] == "ok"


def test_features_describe_every_registered_feature(client):
    body = client.get("/v1/features").json()
    assert [f["name"] for f in body["data"]] == list(FEATURES)
    for f in body["data"]:
        feat = get_feature(f["name"], f["criteria"][0])
        assert {p["name"]: p["length"] for p in f["parameters"]} == feat.canonical_shape
        assert f["dim"] == feat.dim and f["min_points"] == feat.min_points and f["measures"]


def test_published_openapi_document_is_current():
    from service.main import app

    assert OPENAPI_PATH.exists(), "run: python -m service.openapi"
    assert json.loads(OPENAPI_PATH.read_text()) == app.openapi(), "openapi/openapi.json is stale: python -m service.openapi"


EXPECTED_OPERATIONS = {
    "get_health", "list_features", "list_datasets", "get_dataset", "get_dataset_points", "get_dataset_reference",
    "create_evaluations", "get_evaluation", "get_current_participant", "list_my_evaluations", "create_test_run",
    "get_test_run", "submit_test_run_results", "get_test_run_report", "get_test_run_certificate", "create_fit", "list_keys",
}


def test_operation_ids_are_stable_and_errors_documented():
    from service.main import app

    ops = [op for path in app.openapi()["paths"].values() for op in path.values()]
    assert {op["operationId"] for op in ops} == EXPECTED_OPERATIONS
    for op in ops:
        if op.get("parameters") or op.get("requestBody"):
            assert "422" in op["responses"], op["operationId"]
        for code, resp in op["responses"].items():
            if code.startswith("4"):
                assert resp["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/ErrorPublic"}


def test_every_schema_field_is_described():
    from service.main import app

    for name, schema in app.openapi()["components"]["schemas"].items():
        if name in ("HTTPValidationError", "ValidationError") or "properties" not in schema:
            continue
        for field, spec in schema["properties"].items():
            assert spec.get("description"), f"{name}.{field} has no description"


def test_app_import_has_no_side_effects(tmp_path):
    import subprocess
    import sys

    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "FITREF_DATA_DIR": str(tmp_path / "data")}
    subprocess.run([sys.executable, "-c", "from service.main import app; app.openapi()"], cwd=tmp_path, env=env,
                   check=True)
    assert list(tmp_path.iterdir()) == []
