"""The job queue behind POST /v1/fits and blind datasets: bounded (503), and abandoned jobs are cancelled."""
from __future__ import annotations

import asyncio
import json
import os
import signal
import time

import pytest
from fastapi.testclient import TestClient

from service.config import Settings
from service.main import create_app
from service.services.fitting import fit_request

from .conftest import error_of
from .factories import post_then_hang_up, sphere_points


def _settings(tmp_path, suite_dir, **kw):
    return Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=False, fit_timeout_s=60, **kw)


def _wait_for(predicate, what, limit_s=60.0):
    """Poll ``predicate`` until true; a bound on the wait, not an assertion about time."""
    end = time.monotonic() + limit_s
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"{what} did not happen within {limit_s} s")
        time.sleep(0.05)


def test_a_full_queue_is_answered_503_with_retry_after(settings):
    # each backend's queue (SQLite file, PostgreSQL tables); nothing drains, so jobs wait
    s = settings.model_copy(update={"queue_max": 2, "queue_in_process": False})
    with TestClient(create_app(s)) as c:
        jobs = c.app.state.jobs
        for _ in range(2):
            jobs.submit(fit_request(feature="sphere", points=sphere_points(20), criterion="orthogonal", digits=15,
                                    sigma=None), 60)
        r = c.post("/v1/fits", json={"feature": "sphere", "points": sphere_points(20)})
        e = error_of(r, 503)
        assert e["error"] == "QueueFull"
        assert r.headers["retry-after"] == str(jobs.retry_after()) and int(r.headers["retry-after"]) >= 1
        assert e["detail"] == (f"the service's job queue holds its most (2 jobs waiting); "
                               f"try again in {jobs.retry_after()} s")
        assert jobs.huey.pending_count() == 2          # the refused fit was not queued
        # once a worker drains the queue there is room again
        jobs.start_draining(1)
        _wait_for(lambda: jobs.huey.pending_count() == 0, "draining the queue")
        r = c.post("/v1/fits", json={"feature": "sphere", "points": sphere_points(20)})
        assert r.status_code == 200, r.text


def _fit_body(n=40):
    return json.dumps({"feature": "sphere", "points": sphere_points(n)}).encode()


def test_an_abandoned_running_fit_is_stopped_and_its_result_never_stored(tmp_path, suite_dir):
    # a time limit far beyond the waits below: only the cancellation can stop the frozen worker in time
    app = create_app(_settings(tmp_path, suite_dir, fit_concurrency=1).model_copy(update={"fit_timeout_s": 3600}))

    async def scenario():
        async with app.router.lifespan_context(app):
            jobs = app.state.jobs
            # one fit first, so that the pool has an idle worker; freeze it, so that the next fit, given to it,
            # is still computing when its client hangs up however fast the machine is
            first, _ = post_then_hang_up(app, "/v1/fits", _fit_body(), asyncio.Event())
            await first
            (worker,) = list(jobs.pool._all)
            os.kill(worker.proc.pid, signal.SIGSTOP)
            hang_up = asyncio.Event()
            call, sent = post_then_hang_up(app, "/v1/fits", _fit_body(41), hang_up)
            task = asyncio.ensure_future(call)
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.pending_count() == 0 and not jobs.pool._idle.qsize(),
                                    "the job's start")
            assert worker.alive()
            hang_up.set()
            await task
            await asyncio.to_thread(_wait_for, lambda: not worker.alive(), "the stop of the fit's worker", 30)
            assert worker.proc.returncode == -signal.SIGKILL
            # the drain thread drops the stopped job's revocation once the pool reports the stop
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.result_count() == 0 and jobs.huey.pending_count() == 0,
                                    "the removal of the abandoned job's records", 30)
            # the fit pool is free again: the next fit is computed (by a new worker) and answered
            again, sent2 = post_then_hang_up(app, "/v1/fits", _fit_body(42), asyncio.Event())
            await again
            start = next(m for m in sent2 if m["type"] == "http.response.start")
            assert start["status"] == 200
            assert jobs.huey.result_count() == 0       # read results are not kept either
            return sent

    sent = asyncio.run(scenario())
    assert not any(m.get("status") == 200 for m in sent)


def test_an_abandoned_waiting_fit_is_never_run(tmp_path, suite_dir):
    app = create_app(_settings(tmp_path, suite_dir, queue_in_process=False))

    async def scenario():
        async with app.router.lifespan_context(app):
            jobs = app.state.jobs
            hang_up = asyncio.Event()
            call, _ = post_then_hang_up(app, "/v1/fits", _fit_body(), hang_up)
            task = asyncio.ensure_future(call)
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.pending_count() == 1, "the job's queueing")
            hang_up.set()
            await task
            assert jobs.huey.result_count() == 1       # the revocation, kept in the queue's store until the job is seen
            jobs.start_draining(1)
            # the drain takes the job, sees the revocation (and drops it) without running the fit
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.pending_count() == 0 and jobs.huey.result_count() == 0,
                                    "the revoked job's removal")
            assert list(jobs.pool._all) == []          # no fit worker was ever started for it

    asyncio.run(scenario())


def test_fitref_worker_drains_the_queue_from_another_process(tmp_path, suite_dir):
    import subprocess
    import sys
    from pathlib import Path

    from service.db import init_database
    from service.services.jobs import Jobs

    s = _settings(tmp_path, suite_dir, queue_in_process=False)
    init_database(s).dispose()
    env = {**os.environ, "FITREF_DATA_DIR": str(tmp_path), "FITREF_DATASETS_DIR": str(suite_dir),
           "FITREF_LOAD_OPEN_SUITE": "false"}
    env.pop("FITREF_DATABASE_URL", None)
    worker = subprocess.Popen([sys.executable, "-m", "service.cli", "worker", "--fits", "1"], env=env,
                              cwd=Path(__file__).resolve().parents[2], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    jobs = Jobs(s)           # this process only submits: it starts no drain of its own
    try:
        answer = jobs.run(fit_request(feature="sphere", points=sphere_points(30), criterion="orthogonal", digits=15,
                                      sigma=None), 60)
        assert answer["status"] == "ok" and answer["result"]["feature"] == "sphere"
        assert list(jobs.pool._all) == []       # computed by the worker process, not here
    finally:
        worker.send_signal(signal.SIGINT)
        _, err = worker.communicate(timeout=60)
        jobs.close()
    assert "draining the job queue" in err


def test_an_abandoned_blind_dataset_order_is_stopped_and_the_run_dropped(tmp_path, suite_dir):
    from sqlalchemy import text
    from sqlalchemy.orm import Session

    from service import crud

    app = create_app(_settings(tmp_path, suite_dir, fit_concurrency=1).model_copy(update={"fit_timeout_s": 3600}))
    order = json.dumps({"features": ["sphere"], "datasets_per_feature": 1, "difficulty": "lower"}).encode()

    def runs():
        with app.state.engine.connect() as c:
            return (c.execute(text("select count(*) from test_runs")).scalar(),
                    c.execute(text("select count(*) from datasets where blind")).scalar())

    async def scenario():
        async with app.router.lifespan_context(app):
            jobs = app.state.jobs
            with Session(app.state.engine) as s, s.begin():
                _, key = crud.create_participant(session=s, name="orderer")
            # one order first, so that the pool has an idle worker; freeze it, so that the next order's job, given
            # to it, is still computing when its client hangs up however fast the machine is
            first, sent0 = _order(app, order, key, asyncio.Event())
            await first
            assert next(m for m in sent0 if m["type"] == "http.response.start")["status"] == 201
            assert runs() == (1, 1)
            (worker,) = list(jobs.pool._all)
            os.kill(worker.proc.pid, signal.SIGSTOP)
            hang_up = asyncio.Event()
            call, sent = _order(app, order, key, hang_up)
            task = asyncio.ensure_future(call)
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.pending_count() == 0 and not jobs.pool._idle.qsize()
                                    and runs()[0] == 2, "the job's start")
            assert worker.alive()
            hang_up.set()
            await task
            await asyncio.to_thread(_wait_for, lambda: not worker.alive(), "the stop of the blind dataset's worker", 30)
            assert worker.proc.returncode == -signal.SIGKILL
            # the drain thread drops the stopped job's revocation once the pool reports the stop
            await asyncio.to_thread(_wait_for, lambda: jobs.huey.result_count() == 0 and jobs.huey.pending_count() == 0,
                                    "the removal of the abandoned job's records", 30)
            assert runs() == (1, 1)                  # the abandoned order's reservation is given back
            # the pool is free again: the next order is certified (by a new worker) and answered
            again, sent2 = _order(app, order, key, asyncio.Event())
            await again
            assert next(m for m in sent2 if m["type"] == "http.response.start")["status"] == 201
            assert runs() == (2, 2)
            return sent

    sent = asyncio.run(scenario())
    assert not any(m.get("status") == 201 for m in sent)


def _order(app, body: bytes, key: str, hang_up: asyncio.Event):
    """POST /v1/test-runs with the participant's key; hangs up once ``hang_up`` is set."""
    return post_then_hang_up(app, "/v1/test-runs", body, hang_up, headers=[(b"x-api-key", key.encode())])
