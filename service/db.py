"""Engine, sessions and start-up: migrations (Alembic) and the open suite.

SQLite is opened in WAL mode with ``synchronous=FULL`` so that a committed
transaction survives a crash of the process (and of the machine); every
acknowledgement (201) is sent only after its transaction has committed.
"""
from __future__ import annotations

import hashlib
import json
import os
import secrets
from contextlib import contextmanager
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, event, select, text
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

from reference.datasets.dataset_file import read_document, read_manifest
from reference.errors import NotFoundError

from .config import Settings
from .models import Dataset, SigningKeyRecord, utcnow
from .signing import SigningKey, read_or_create, signing_key

__all__ = ["make_engine", "migrate", "init_database", "load_open_suite", "secret_key", "secret_fingerprint",
           "migration_lock", "register_signing_key", "record_signing_key", "MIGRATIONS_DIR"]

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"


def make_engine(settings: Settings) -> Engine:
    """An engine for the configured URL (the SQLite file's directory is created)."""
    url = settings.url
    if url.startswith("sqlite"):
        path = _sqlite_path(url)
        if path is not None:
            _create_private_file(path)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=FULL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20)


def _create_private_file(path: Path) -> None:
    """Create the SQLite file 0600 (it holds the blind references) in a 0700 directory, unless it exists.

    SQLite gives its -wal and -shm files the database file's mode.
    """
    if not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except FileExistsError:
        pass


def alembic_config(engine: Engine) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.attributes["engine"] = engine
    return cfg


def migrate(engine: Engine) -> None:
    """Bring the schema to the newest migration."""
    command.upgrade(alembic_config(engine), "head")


def load_open_suite(engine: Engine, datasets_dir: Path) -> int:
    """Insert or refresh the manifest's datasets; returns how many were (re)loaded.

    A dataset already stored with the same points hash is left alone, so a
    restart costs one manifest read.
    """
    try:
        manifest = read_manifest(datasets_dir)
    except NotFoundError:
        return 0
    entries = manifest.get("datasets", [])
    loaded = 0
    with Session(engine) as s, s.begin():
        have = dict(s.execute(select(Dataset.id, Dataset.points_sha256).where(Dataset.blind.is_(False))).all())
        for e in entries:
            if have.get(e["id"]) == e.get("points_sha256") and e.get("points_sha256"):
                continue
            doc = read_document(Path(datasets_dir) / e["file"])
            row = dataset_row(doc, blind=False)
            s.merge(row)
            loaded += 1
    return loaded


def dataset_row(doc: dict, *, blind: bool, test_run_id: str | None = None) -> Dataset:
    """A Dataset row for a validated dataset document."""
    return Dataset(
        id=doc["id"],
        suite=doc.get("suite") or ("blind" if blind else "open"),
        feature=doc["feature"],
        criterion=doc["criterion"],
        coordinates=doc.get("coordinates", "cartesian"),
        difficulty=doc.get("difficulty"),
        units=doc.get("units", "mm"),
        n_points=len(doc["points"]),
        points_sha256=doc["points_sha256"],
        blind=blind,
        test_run_id=test_run_id,
        document=json.dumps(doc, separators=(",", ":")),
    )


def secret_key(settings: Settings) -> str:
    """The secret that seeds blind datasets: the setting, else a key kept in data_dir (0600, created race-free)."""
    if settings.secret_key:
        return settings.secret_key
    path = Path(settings.data_dir) / "secret_key"
    return read_or_create(path, lambda: secrets.token_hex(32).encode()).decode().strip()


def secret_fingerprint(secret: str) -> str:
    """A short public name of the secret (SHA-256 prefix): processes that print the same one share the secret."""
    return hashlib.sha256(secret.encode()).hexdigest()[:12]


@contextmanager
def migration_lock(settings: Settings, engine: Engine):
    """One process at a time migrates and loads the suite (several ``fitref serve`` may start at once)."""
    if engine.dialect.name == "postgresql":
        with engine.connect() as conn:
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": _MIGRATION_LOCK})
            try:
                yield
            finally:
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": _MIGRATION_LOCK})
                conn.commit()
        return
    path = _sqlite_path(settings.url)
    if path is None:
        yield
        return
    import fcntl

    with open(path.with_name(path.name + ".migrate-lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


_MIGRATION_LOCK = 0x66697472_6d69  # an advisory lock key of its own


def _sqlite_path(url: str) -> Path | None:
    if url.startswith("sqlite:///") and ":memory:" not in url:
        return Path(url[len("sqlite:///"):])
    return None


def register_signing_key(engine: Engine, settings: Settings) -> SigningKey:
    """The data directory's signing key, created on first use and recorded in the database's list of keys."""
    from sqlalchemy.exc import IntegrityError

    key = signing_key(Path(settings.data_dir))
    try:
        with engine.begin() as conn:
            record_signing_key(conn, key)
    except IntegrityError:
        # SQLite: another process starting at the same moment recorded it between our look and our insert
        with engine.connect() as conn:
            if conn.execute(select(SigningKeyRecord.key_id).where(SigningKeyRecord.key_id == key.key_id)).scalar() is None:
                raise
    return key


def record_signing_key(connection, key: SigningKey) -> None:
    """Add ``key`` to the signing_keys table unless it is there (inside the caller's transaction).

    On PostgreSQL under the chain's lock, so that two transactions do not both insert it.
    """
    from . import ledger

    ledger.lock(connection)
    have = connection.execute(select(SigningKeyRecord.key_id).where(SigningKeyRecord.key_id == key.key_id)).scalar()
    if have is None:
        connection.execute(SigningKeyRecord.__table__.insert(), [
            {"key_id": key.key_id, "algorithm": "Ed25519", "public_key": key.public_b64, "created_at": utcnow()}])


def not_the_queues(name, type_, parent_names) -> bool:
    """Alembic's ``include_name``: the job queue's tables (huey's, ``fitref_queue_*``) are not the models'."""
    return not (type_ == "table" and name and name.startswith("fitref_queue_"))


def init_database(settings: Settings, engine: Engine | None = None) -> Engine:
    """Create the engine, migrate, and load the open suite (once, before serving)."""
    engine = engine or make_engine(settings)
    with migration_lock(settings, engine):
        migrate(engine)
        if settings.load_open_suite:
            load_open_suite(engine, Path(settings.datasets_dir))
        from .services.jobs import create_queue_tables

        create_queue_tables(settings)
    return engine


def session_factory(engine: Engine) -> sessionmaker:
    return sessionmaker(engine, expire_on_commit=False)
