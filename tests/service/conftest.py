"""Fixtures: a fresh database per test (SQLite, and PostgreSQL when reachable), the app, participants."""
from __future__ import annotations

import os
import secrets

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.orm import Session

from service import crud
from service.config import Settings
from service.main import create_app

from ..resources import unavailable
from .factories import dataset_document, write_suite

PG_ADMIN_URL = os.environ.get("FITREF_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test")


def _pg_reachable() -> bool:
    try:
        eng = create_engine(PG_ADMIN_URL, connect_args={"connect_timeout": 2})
        with eng.connect() as c:
            c.execute(text("select 1"))
        eng.dispose()
        return True
    except Exception:
        return False


PG = _pg_reachable()


@pytest.fixture(scope="session")
def suite_docs():
    return [dataset_document("sphere", "sphere-test-001", 24, "lower"),
            dataset_document("sphere", "sphere-test-002", 30, "average"),
            dataset_document("circle2d", "circle2d-test-001", 16, "lower")]


@pytest.fixture(scope="session")
def suite_dir(tmp_path_factory, suite_docs):
    return write_suite(tmp_path_factory.mktemp("suite"), suite_docs)


@pytest.fixture(scope="session")
def pg_schema():
    """One fresh PostgreSQL schema for this test run, dropped at the end."""
    if not PG:
        unavailable("PostgreSQL is not reachable at 127.0.0.1:5432")
    name = f"fitref_test_{os.getpid()}_{secrets.token_hex(3)}"
    eng = create_engine(PG_ADMIN_URL)
    with eng.begin() as c:
        c.execute(text(f'CREATE SCHEMA "{name}"'))
    yield f"{PG_ADMIN_URL}?options=-csearch_path%3D{name}", name, eng
    with eng.begin() as c:
        c.execute(text(f'DROP SCHEMA "{name}" CASCADE'))
    eng.dispose()


def _truncate(url):
    eng = create_engine(url)
    with eng.begin() as c:
        tables = [r[0] for r in c.execute(text("select tablename from pg_tables where schemaname = current_schema()"))]
        tables = [t for t in tables if t != "alembic_version"]
        if tables:
            # the append-only triggers refuse TRUNCATE; a replica session (superuser) fires no triggers
            c.execute(text("SET LOCAL session_replication_role = replica"))
            c.execute(text("TRUNCATE " + ", ".join(f'"{t}"' for t in tables) + " RESTART IDENTITY CASCADE"))
    eng.dispose()


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgresql)])
def settings(request, tmp_path, suite_dir):
    """Settings for a fresh, empty database of each backend."""
    kw = dict(data_dir=tmp_path / "data", datasets_dir=suite_dir, secret_key="test-secret", fit_timeout_s=60,
              max_body_bytes=2_000_000, max_batch=50, run_max_points=60, run_max_datasets=4)
    if request.param == "postgresql":
        url, _, _ = request.getfixturevalue("pg_schema")
        _truncate_if_migrated(url)
        kw["database_url"] = url
    return Settings(**kw)


def _truncate_if_migrated(url):
    eng = create_engine(url)
    with eng.connect() as c:
        has = c.execute(text("select count(*) from pg_tables where schemaname = current_schema() "
                             "and tablename = 'alembic_version'")).scalar()
    eng.dispose()
    if has:
        _truncate(url)


@pytest.fixture
def app(settings):
    return create_app(settings)


@pytest.fixture
def client(app):
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        yield c


@pytest.fixture
def make_participant(client):
    """Factory: a participant's (id, API key)."""

    def make(name=None):
        with Session(client.app.state.engine) as s, s.begin():
            p, key = crud.create_participant(session=s, name=name or f"maker-{secrets.token_hex(4)}")
            return p.id, key

    return make


def error_of(resp, status):
    """Assert the one error shape and status; return the sentence."""
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"error", "detail"}, body
    assert isinstance(body["detail"], str) and body["detail"]
    return body


@pytest.fixture
def fit_client(tmp_path, suite_dir):
    """A service for POST /v1/fits: 300 points at most, 60 s per fit, no open suite loaded."""
    from fastapi.testclient import TestClient

    s = Settings(data_dir=tmp_path, datasets_dir=suite_dir, load_open_suite=False, fit_max_points=300,
                 fit_timeout_s=60)
    with TestClient(create_app(s)) as c:
        yield c
