"""Property-based requests generated from the OpenAPI document: no request makes the service fail (5xx)."""
from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given
from hypothesis import settings as hsettings
from schemathesis.checks import not_a_server_error

from service.config import Settings
from service.main import create_app

from .factories import dataset_document, write_suite

OPERATIONS = sorted(op["operationId"] for path in create_app().openapi()["paths"].values() for op in path.values())


@pytest.fixture(scope="module")
def fuzz_schema(tmp_path_factory):
    from fastapi.testclient import TestClient

    root = tmp_path_factory.mktemp("fuzz")
    write_suite(root / "suite", [dataset_document("sphere", "sphere-test-001", 24, "lower")])
    app = create_app(Settings(data_dir=root / "data", datasets_dir=root / "suite", secret_key="k", fit_timeout_s=2,
                              fit_max_points=50, max_body_bytes=200_000, max_batch=5, run_max_datasets=1,
                              run_max_points=12))
    with TestClient(app):   # runs the lifespan: database, suite, fit workers
        from sqlalchemy.orm import Session

        from service import crud

        with Session(app.state.engine) as s, s.begin():
            _, key = crud.create_participant(session=s, name="fuzzer")
        schema = schemathesis.openapi.from_asgi("/openapi.json", app)
        schema.key = key
        yield schema


@pytest.mark.parametrize("operation_id", OPERATIONS)
def test_no_server_errors(fuzz_schema, operation_id):
    op = fuzz_schema.find_operation_by_id(operation_id)

    @given(case=op.as_strategy())
    @hsettings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), database=None)
    def check(case):
        response = case.call(headers={"X-API-Key": fuzz_schema.key})
        case.validate_response(response, checks=[not_a_server_error])

    check()
