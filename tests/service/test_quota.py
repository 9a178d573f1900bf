"""Limits per participant: test runs open at once and runs per hour, answered 429 with Retry-After."""
from __future__ import annotations

import threading

import pytest


from service.main import create_app

from .conftest import error_of

ORDER = {"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"}


@pytest.fixture
def limited(settings):
    from fastapi.testclient import TestClient

    app = create_app(settings.model_copy(update={"run_max_open": 2, "runs_per_hour": 3}))
    with TestClient(app) as c:
        yield c


def _participant(client, name):
    from sqlalchemy.orm import Session

    from service import crud

    with Session(client.app.state.engine) as s, s.begin():
        return crud.create_participant(session=s, name=name)[1]


def test_open_runs_and_runs_per_hour_are_limited_with_retry_after(limited):
    from reference.fitting.fit import fit

    key = _participant(limited, "busy")
    runs = [limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key}) for _ in range(2)]
    assert [r.status_code for r in runs] == [201, 201]
    r = limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key})
    e = error_of(r, 429)
    assert e == {"error": "TooManyRequests",
                 "detail": "a participant may have at most 2 test runs open at once: submit the results of one first"}
    assert int(r.headers["retry-after"]) == 60
    # another participant is not held up
    assert limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": _participant(limited, "idle")}).status_code == 201
    view = runs[0].json()
    d = view["datasets"][0]
    assert limited.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                        json={"software": {"name": "x"}, "results": [
                            {"dataset_id": d["id"], "parameters": fit("sphere", d["points"]).parameters}]}
                        ).status_code == 201
    assert limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key}).status_code == 201   # third this hour
    r = limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key})
    assert r.status_code == 429
    # both limits are reached now; the open one is checked first
    assert "open at once" in r.json()["detail"]
    view = runs[1].json()
    d = view["datasets"][0]
    assert limited.post(f"/v1/test-runs/{view['id']}/results", headers={"X-API-Key": key},
                        json={"software": {"name": "x"}, "results": [
                            {"dataset_id": d["id"], "parameters": fit("sphere", d["points"]).parameters}]}
                        ).status_code == 201
    r = limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key})
    e = error_of(r, 429)
    assert e["detail"].startswith("a participant may order at most 3 test runs per hour: the next one can be ordered in ")
    assert 3500 < int(r.headers["retry-after"]) <= 3600


def test_concurrent_orders_cannot_all_pass_the_count(limited):
    key = _participant(limited, "eager")
    answers = []
    lock = threading.Lock()

    def order():
        r = limited.post("/v1/test-runs", json=ORDER, headers={"X-API-Key": key})
        with lock:
            answers.append(r.status_code)

    threads = [threading.Thread(target=order) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert sorted(answers) == [201, 201, 429, 429, 429, 429]
    assert limited.get("/v1/health").status_code == 200
