"""Large scorings as jobs on the queue (issue 16): past ``scoring_queue_size`` (data points × results) an evaluation
request is scored by a queue job like a reference fit: the same report, the same bound (503), stopped when the
client hangs up, drained by ``fitref worker`` too."""
from __future__ import annotations

import asyncio
import json
import os
import signal

from fastapi.testclient import TestClient
from sqlalchemy import text

from service.config import Settings
from service.main import create_app
from service.services.fitting import fit_request

from .conftest import error_of
from .factories import exact_parameters, post_then_hang_up, sphere_points
from .test_jobs import _wait_for


def _float64(params: dict) -> dict:
    """The reference rounded to binary64 (what a float64 fitter sends)."""
    return {k: [float(x) for x in v] if isinstance(v, list) else float(v) for k, v in params.items()}


def _count(client_or_app) -> int:
    app = getattr(client_or_app, "app", client_or_app)
    with app.state.engine.connect() as c:
        return c.execute(text("select count(*) from evaluations")).scalar()


def _unstamped(e: dict) -> dict:
    return {k: v for k, v in e.items() if k not in ("id", "created_at")}


def test_a_large_scoring_is_a_queue_job_with_the_same_report(settings, suite_docs):
    doc = suite_docs[0]                                   # 24 points
    body = {"dataset_id": doc["id"], "parameters": _float64(exact_parameters(doc))}
    with TestClient(create_app(settings)) as c:           # the default size: scored by the scoring pool
        small = c.post("/v1/evaluations", json=body)
        assert small.status_code == 201, small.text
        assert list(c.app.state.jobs.pool._all) == []
    queued = settings.model_copy(update={"scoring_queue_size": 23})
    with TestClient(create_app(queued)) as c:
        r = c.post("/v1/evaluations", json=body)
        assert r.status_code == 201, r.text
        assert len(c.app.state.jobs.pool._all) == 1       # computed by the queue's fit worker ...
        pool = c.app.state.scoring_pool
        assert pool is None or not pool._all              # ... and not by the scoring pool
        e = r.json()
        assert _unstamped(e) == _unstamped(small.json())
        assert r.headers["location"] == f"/v1/evaluations/{e['id']}"
        assert c.get(f"/v1/evaluations/{e['id']}").json() == e
        assert c.app.state.jobs.huey.result_count() == 0 and c.app.state.jobs.huey.pending_count() == 0


def test_the_size_is_points_times_results(settings, suite_docs):
    # 24 + 30 points: at 54 the batch is scored in the server, above 53 it is a job
    items = [{"dataset_id": d["id"], "parameters": exact_parameters(d)} for d in suite_docs[:2]]
    for size, queued in ((54, False), (53, True)):
        with TestClient(create_app(settings.model_copy(update={"scoring_queue_size": size}))) as c:
            r = c.post("/v1/evaluations", json=items)
            assert r.status_code == 201, r.text
            assert [x["dataset_id"] for x in r.json()] == [d["id"] for d in suite_docs[:2]]
            assert bool(c.app.state.jobs.pool._all) == queued


def test_a_bad_item_of_a_queued_batch_gets_the_same_sentence_and_nothing_is_stored(settings, suite_docs):
    good = {"dataset_id": suite_docs[0]["id"], "parameters": exact_parameters(suite_docs[0])}
    bad = {"dataset_id": suite_docs[1]["id"], "parameters": {"center": ["1", "2", "3"], "radius": "-1"}}
    answers = []
    for size in (10**6, 1):
        with TestClient(create_app(settings.model_copy(update={"scoring_queue_size": size}))) as c:
            r = c.post("/v1/evaluations", json=[good, bad])
            answers.append((r.status_code, r.json()))
            assert _count(c) == 0
            assert bool(c.app.state.jobs.pool._all) == (size == 1)
    assert answers[0] == answers[1]
    assert answers[0][1]["detail"].startswith("item 2 of the batch: ")


def test_a_full_queue_refuses_a_large_scoring_with_503(settings, suite_docs):
    s = settings.model_copy(update={"scoring_queue_size": 1, "queue_max": 1, "queue_in_process": False})
    doc = suite_docs[0]
    with TestClient(create_app(s)) as c:
        jobs = c.app.state.jobs
        jobs.submit(fit_request(feature="sphere", points=sphere_points(20), criterion="orthogonal", digits=15,
                                sigma=None), 60)
        r = c.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": exact_parameters(doc)})
        e = error_of(r, 503)
        assert e["error"] == "QueueFull"
        assert r.headers["retry-after"] == str(jobs.retry_after())
        assert e["detail"] == (f"the service's job queue holds its most (1 jobs waiting); "
                               f"try again in {jobs.retry_after()} s")
        assert jobs.huey.pending_count() == 1 and _count(c) == 0
        jobs.start_draining(1)
        _wait_for(lambda: jobs.huey.pending_count() == 0, "draining the queue")
        r = c.post("/v1/evaluations", json={"dataset_id": doc["id"], "parameters": exact_parameters(doc)})
        assert r.status_code == 201, r.text


def test_an_abandoned_running_scoring_is_stopped_and_nothing_is_stored(tmp_path, suite_dir, suite_docs):
    s = Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=True, fit_timeout_s=60,
                 scoring_queue_size=1, scoring_timeout_s=3600)
    app = create_app(s)
    doc = suite_docs[0]

    def body(shift: int) -> bytes:
        p = _float64(exact_parameters(doc))
        p["radius"] += shift * 1e-9            # distinct submissions
        return json.dumps({"dataset_id": doc["id"], "parameters": p}).encode()

    async def scenario():
        async with app.router.lifespan_context(app):
            jobs = app.state.jobs
            # one scoring first, so that the pool has an idle worker; freeze it, so that the next job, given to it,
            # is still computing when its client hangs up however fast the machine is
            first, sent0 = post_then_hang_up(app, "/v1/evaluations", body(0), asyncio.Event())
            await first
            assert next(m for m in sent0 if m["type"] == "http.response.start")["status"] == 201
            (worker,) = list(jobs.pool._all)
            os.kill(worker.proc.pid, signal.SIGSTOP)
            hang_up = asyncio.Event()
            call, sent = post_then_hang_up(app, "/v1/evaluations", body(1), hang_up)
            task = asyncio.ensure_future(call)
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.pending_count() == 0 and not jobs.pool._idle.qsize(),
                                    "the job's start")
            assert worker.alive()
            hang_up.set()
            await task
            await asyncio.to_thread(_wait_for, lambda: not worker.alive(), "the stop of the scoring's worker", 30)
            assert worker.proc.returncode == -signal.SIGKILL
            # the drain thread drops the stopped job's revocation once the pool reports the stop
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.result_count() == 0 and jobs.huey.pending_count() == 0,
                                    "the removal of the abandoned job's records", 30)
            assert _count(app) == 1                 # only the first evaluation
            again, sent2 = post_then_hang_up(app, "/v1/evaluations", body(2), asyncio.Event())
            await again
            assert next(m for m in sent2 if m["type"] == "http.response.start")["status"] == 201
            return sent

    sent = asyncio.run(scenario())
    assert not any(m.get("status") == 201 for m in sent)
