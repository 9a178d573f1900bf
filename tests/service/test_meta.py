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


def test_features_list_the_paraboloid_and_the_exact_criteria(client):
    body = {f["name"]: f for f in client.get("/v1/features").json()["data"]}
    p = body["paraboloid"]
    assert p["criteria"] == ["height"] and p["measures"] == ["separation"] and p["min_points"] == 6
    assert p["parameters"] == [{"name": "coefficients", "length": 6, "kind": "coefficients",
                                "description": p["parameters"][0]["description"]}]
    assert body["sphere"]["criteria"][:4] == ["orthogonal", "directional", "squared_lengths", "quadratic_coefficients"]
    assert body["line2d"]["criteria"][:2] == ["orthogonal", "height"]


def test_features_list_the_accepted_forms(client, suite_docs):
    body = {f["name"]: f for f in client.get("/v1/features").json()["data"]}
    for name, f in body.items():
        assert f["forms"][0]["names"] == [p["name"] for p in f["parameters"]], name
        assert f["forms"][0]["description"] == "The canonical parameters."
    assert ["center", "diameter"] in [x["names"] for x in body["sphere"]["forms"]]
    cone = [x["names"] for x in body["cone"]["forms"]]
    assert ["point", "direction", "distance", "apex_angle_deg"] in cone and ["apex", "direction", "apex_angle_deg"] in cone
    assert body["cone"]["conventions"] == ["fitref", "tracim"] and body["plane"]["conventions"] == ["fitref"]
    # a listed alternative form is scored as the same geometry
    doc = next(d for d in suite_docs if d["feature"] == "sphere")
    ref = doc["reference"]["parameters"]
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 200  # doubling exactly, whatever the reference's digits
        as_diameter = {"center": ref["center"], "diameter": str(2 * Decimal(ref["radius"]))}
    a = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": ref}).json()
    b = client.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": as_diameter}).json()
    assert a["measures"]["separation"] == b["measures"]["separation"]
    assert b["measures"]["radius_difference"]["value"] == a["measures"]["radius_difference"]["value"]


def test_openapi_has_examples_path_descriptions_and_media_types():
    from service.api import examples
    from service.main import app
    from service.schemas import EvaluationCreate, FitCreate, TestRunCreate, TestRunResultsCreate

    doc = app.openapi()
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            body = op.get("requestBody")
            if body:
                assert body["content"]["application/json"].get("examples"), f"{method} {path} has no example"
            for prm in op.get("parameters", []):
                if prm["in"] == "path":
                    assert prm.get("description"), f"{path}: path parameter {prm['name']} has no description"
    cert = doc["paths"]["/v1/test-runs/{run_id}/certificate"]["get"]["responses"]["200"]["content"]
    assert set(cert) == {"application/json", "text/html", "application/pdf"}
    assert cert["application/pdf"]["schema"]["format"] == "binary" and cert["text/html"]["schema"]["type"] == "string"
    assert cert["application/json"]["schema"]["$ref"].endswith("/SignedCertificatePublic")
    # every example is a request the service takes
    from reference.compare.submission import parse_submission

    for ex in examples.EVALUATION_EXAMPLES.values():
        for item in ex["value"] if isinstance(ex["value"], list) else [ex["value"]]:
            body = EvaluationCreate.model_validate(item)
            parse_submission(body.dataset_id.split("-")[0], {"parameters": item["parameters"],
                                                             "convention": body.convention})
    for ex in examples.TEST_RUN_EXAMPLES.values():
        TestRunCreate.model_validate(ex["value"])
    for ex in examples.RESULTS_EXAMPLES.values():
        TestRunResultsCreate.model_validate(ex["value"])
    for ex in examples.FIT_EXAMPLES.values():
        FitCreate.model_validate(ex["value"])


def test_fit_examples_are_fitted(client):
    from service.api.examples import FIT_EXAMPLES

    for name, ex in FIT_EXAMPLES.items():
        r = client.post("/v1/fits", json=ex["value"])
        assert r.status_code == 200, (name, r.text)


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

    from pathlib import Path

    # PYTHONPATH: the checkout under test, not whatever copy the environment's editable install points at
    root = Path(__file__).resolve().parents[2]
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "FITREF_DATA_DIR": str(tmp_path / "data"),
           "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-c", "import service; from service.main import app; app.openapi(); "
                          "print(service.__file__)"], cwd=tmp_path, env=env, check=True, capture_output=True, text=True)
    assert Path(out.stdout.strip()).resolve() == root / "service" / "__init__.py"
    assert list(tmp_path.iterdir()) == []
