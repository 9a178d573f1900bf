"""Nothing acknowledged is lost: a real server killed (SIGKILL) during a burst of submissions."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from service.models import Base

from .factories import exact_parameters


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``fitref serve`` in a subprocess on a loopback port."""

    def __init__(self, env):
        self.env = env
        self.port = _free_port()
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen([sys.executable, "-m", "service.cli", "serve", "--port", str(self.port)],
                                     env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(600):
            try:
                urllib.request.urlopen(f"{self.url}/v1/health", timeout=1)
                return self
            except (urllib.error.URLError, ConnectionError, OSError):
                if self.proc.poll() is not None:
                    raise RuntimeError("the server did not start")
                time.sleep(0.1)
        raise RuntimeError("the server did not answer")

    @property
    def url(self):
        return f"http://127.0.0.1:{self.port}"

    def kill(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _post(url, body):
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return r.status, json.loads(r.read())


@pytest.mark.slow
def test_acknowledged_evaluations_survive_a_kill(settings, suite_docs):
    env = {**os.environ, "FITREF_DATA_DIR": str(settings.data_dir), "FITREF_DATASETS_DIR": str(settings.datasets_dir),
           "FITREF_SECRET_KEY": "k"}
    if settings.database_url:
        env["FITREF_DATABASE_URL"] = settings.database_url
    srv = Server(env).start()
    acked, stop = [], threading.Event()
    item = {"dataset_id": suite_docs[0]["id"], "parameters": exact_parameters(suite_docs[0])}

    def client():
        while not stop.is_set():
            try:
                status, doc = _post(f"{srv.url}/v1/evaluations", item)
            except (urllib.error.URLError, ConnectionError, OSError):
                return  # the server is gone; an unanswered request was never acknowledged
            if status == 201:
                acked.append(doc)

    threads = [threading.Thread(target=client) for _ in range(4)]
    try:
        for t in threads:
            t.start()
        deadline = time.monotonic() + 60
        while len(acked) < 20 and time.monotonic() < deadline:
            time.sleep(0.02)
        srv.kill()                       # mid-burst: requests are in flight
        stop.set()
        for t in threads:
            t.join(15)
        assert len(acked) >= 20
        srv = Server(env).start()
        for doc in acked:
            with urllib.request.urlopen(f"{srv.url}/v1/evaluations/{doc['id']}", timeout=10) as r:
                assert json.loads(r.read()) == doc
    finally:
        stop.set()
        srv.stop()


def test_migrations_match_the_models(settings):
    from service.db import make_engine, migrate, not_the_queues

    engine = make_engine(settings)
    migrate(engine)
    with engine.connect() as c:
        diff = compare_metadata(MigrationContext.configure(c, opts={"include_name": not_the_queues}), Base.metadata)
    engine.dispose()
    assert diff == []
