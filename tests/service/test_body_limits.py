"""Request size is checked per route, from Content-Length and while the body streams, before any parsing."""
from __future__ import annotations

import asyncio
import json

import pytest

from service.api import decimal_json
from service.config import Settings
from service.main import create_app

from .conftest import error_of


@pytest.fixture
def parsed(monkeypatch):
    """Every JSON body the routes parse (``DecimalRoute`` reads its body through ``decimal_json.loads``)."""
    seen = []
    real = decimal_json.loads

    def spy(body):
        seen.append(len(body))
        return real(body)

    monkeypatch.setattr(decimal_json, "loads", spy)
    return seen


def test_limits_are_sized_from_the_routes_maximums():
    s = Settings(fit_max_points=2000, max_batch=1000)
    limits = s.body_limits()
    # 2 000 points of three 100-character numbers fit; 2.5 M points (a 19 MB body) do not
    assert 2000 * 3 * 100 < limits[("POST", "/v1/fits")] < 1_000_000
    assert 1000 * 1024 < limits[("POST", "/v1/evaluations")] < 8_000_000
    assert Settings(fit_max_points=4000).body_limits()[("POST", "/v1/fits")] > limits[("POST", "/v1/fits")]
    assert Settings(fit_max_body_bytes=1234).body_limits()[("POST", "/v1/fits")] == 1234


def test_a_fit_within_its_limit_is_parsed(client, parsed):
    r = client.post("/v1/fits", json={"feature": "sphere", "points": [[1, 0, 0]]})
    assert r.status_code == 422 and parsed  # refused by validation (too few points): the body was read and parsed


def test_an_honest_header_above_the_fit_limit_is_refused_unparsed(client, settings, parsed):
    limit = settings.body_limits()[("POST", "/v1/fits")]
    points = [["1.000000000000000001", "2", "3"]] * (limit // 20)
    body = json.dumps({"feature": "sphere", "points": points}).encode()
    assert len(body) > limit
    e = error_of(client.post("/v1/fits", content=body, headers={"content-type": "application/json"}), 413)
    assert e["detail"] == f"the request body is larger than the {limit} bytes POST /v1/fits accepts"
    assert parsed == []


def test_the_limit_is_the_routes_own(client, settings, parsed):
    limits = settings.body_limits()
    small, large = sorted([("POST", "/v1/fits"), ("POST", "/v1/evaluations")], key=limits.get)
    points = [["1.000000000000000001", "2", "3"]] * ((limits[small] + limits[large]) // 2 // 38)
    body = json.dumps({"feature": "sphere", "dataset_id": "x", "points": points}).encode()
    assert limits[small] < len(body) < limits[large]
    error_of(client.post(small[1], content=body, headers={"content-type": "application/json"}), 413)
    assert parsed == []
    r = client.post(large[1], content=body, headers={"content-type": "application/json"})
    assert r.status_code != 413 and parsed == [len(body)]


def test_a_chunked_body_without_a_header_is_counted_as_it_arrives(client, settings, parsed):
    limit = settings.body_limits()[("POST", "/v1/fits")]
    sent = []

    def chunks():
        yield b'{"feature": "sphere", "points": ['
        for _ in range(limit // 1000 + 10):
            sent.append(1)
            yield b'["1", "2", "3"],' * 66
        yield b'[1, 2, 3]]}'

    e = error_of(client.post("/v1/fits", content=chunks(), headers={"content-type": "application/json"}), 413)
    assert "POST /v1/fits accepts" in e["detail"]
    assert parsed == []


def _asgi_post(app, path, declared, chunks):
    """Drive the app's ASGI callable directly: a POST whose Content-Length says ``declared``, body in ``chunks``."""
    received, sent = [], []
    queue = list(chunks)

    async def receive():
        if not queue:
            return {"type": "http.disconnect"}
        chunk = queue.pop(0)
        received.append(len(chunk))
        return {"type": "http.request", "body": chunk, "more_body": bool(queue)}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
             "path": path, "raw_path": path.encode(), "query_string": b"", "root_path": "",
             "headers": [(b"host", b"testserver"), (b"content-type", b"application/json"),
                         (b"content-length", str(declared).encode())],
             "client": ("127.0.0.1", 1), "server": ("testserver", 80)}
    asyncio.run(app(scope, receive, send))
    return received, sent


def test_a_lying_header_is_refused_once_the_body_passes_the_limit(settings, parsed):
    app = create_app(settings)
    limit = settings.body_limits()[("POST", "/v1/fits")]
    chunk = b" " * 65536
    n = 4 * (limit // len(chunk) + 1)
    received, sent = _asgi_post(app, "/v1/fits", 100, [b'{"feature": "sphere", "points": ['] + [chunk] * n)
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    assert start["status"] == 413 and json.loads(body)["error"] == "BodyTooLarge"
    # reading stopped at the first chunk past the limit: the rest of the body was never taken in, nor parsed
    assert sum(received) <= limit + len(chunk) and len(received) < n
    assert parsed == []
