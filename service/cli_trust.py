"""``fitref verify``, ``fitref audit`` and ``fitref keys``: checking certificates and records, rotating the key.

Exit status of ``verify`` and ``audit``: 0 when the signature (the chain) holds, 1 when it does not, 2 on bad
input (one sentence on stderr).
"""
from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Annotated, Optional

import typer

__all__ = ["register"]

keys_app = typer.Typer(add_completion=False, no_args_is_help=True, help="The service's certificate signing keys.")


def _bad(message: str) -> None:
    typer.echo(f"fitref: {message}", err=True)
    raise typer.Exit(2)


def _raw_from_pem(data: bytes) -> str:
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

    key = serialization.load_pem_public_key(data)
    if not isinstance(key, Ed25519PublicKey):
        raise ValueError("not an Ed25519 public key")
    return base64.b64encode(key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)).decode()


def _keys_from_listing(doc) -> dict[str, str]:
    """key id → base64 raw key from a GET /v1/keys answer."""
    if not isinstance(doc, dict) or not isinstance(doc.get("data"), list):
        raise ValueError("not a key listing")
    return {k["key_id"]: k["public_key"] for k in doc["data"] if isinstance(k, dict) and "key_id" in k}


def _keys_from_file(path: str) -> dict[str | None, str]:
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        _bad(f"cannot read the key file {path} ({exc.strerror or exc})")
    try:
        text = data.decode("utf-8").strip()
        if text.startswith("-----BEGIN PUBLIC KEY-----"):
            return {None: _raw_from_pem(data)}
        if text.startswith("{"):
            doc = json.loads(text)
            if "public_key" in doc and "key_id" in doc:
                return {doc["key_id"]: doc["public_key"]}
            return _keys_from_listing(doc)
        raw = base64.b64decode(text, validate=True)
        if len(raw) != 32:
            raise ValueError("not 32 bytes")
        return {None: text}
    except (ValueError, UnicodeDecodeError, KeyError, TypeError):
        _bad(f"{path} holds no Ed25519 public key (PEM, base64 of the 32 raw bytes, or the JSON of GET /v1/keys)")


def _keys_from_server(url: str) -> dict[str, str]:
    import urllib.error
    import urllib.request

    address = url.rstrip("/") + "/v1/keys"
    try:
        with urllib.request.urlopen(urllib.request.Request(address, headers={"accept": "application/json"}),
                                    timeout=20) as resp:
            return _keys_from_listing(json.loads(resp.read().decode("utf-8")))
    except (urllib.error.URLError, OSError, ValueError) as exc:
        _bad(f"cannot read the public keys from {address} ({getattr(exc, 'reason', exc)})")


def verify(
    certificate_file: Annotated[str, typer.Argument(help="A signed certificate: GET /v1/test-runs/{id}/certificate?format=json.",
                                                    show_default=False)],
    key: Annotated[Optional[str], typer.Option("--key", help="A public key file (PEM, base64, or GET /v1/keys JSON): offline.")] = None,
    server: Annotated[Optional[str], typer.Option("--server", help="The service's address, to fetch its public keys.")] = None,
) -> None:
    """Check the Ed25519 signature of a certificate over its RFC 8785 canonical form.

    Exit status 0 when the signature holds, 1 when it does not (any changed content), 2 on bad input.
    """
    from .signing import verify_document

    if (key is None) == (server is None):
        _bad("give the public key as --key FILE, or the service as --server URL (one of them)")
    try:
        doc = json.loads(Path(certificate_file).read_text(encoding="utf-8"))
    except OSError as exc:
        _bad(f"cannot read {certificate_file} ({exc.strerror or exc})")
    except (ValueError, UnicodeDecodeError) as exc:
        _bad(f"{certificate_file} is not JSON ({exc})")
    sig = doc.get("signature") if isinstance(doc, dict) else None
    if not (isinstance(doc, dict) and isinstance(doc.get("certificate"), dict) and isinstance(sig, dict)
            and isinstance(sig.get("key_id"), str) and isinstance(sig.get("value"), str)):
        _bad(f"{certificate_file} is not a signed fitref certificate (it needs 'certificate' and 'signature' members)")
    keys = _keys_from_file(key) if key is not None else _keys_from_server(server)
    kid = sig["key_id"]
    public = keys.get(kid) or keys.get(None)
    serial = doc["certificate"].get("serial", "?")
    if public is None:
        typer.echo(f"fitref: certificate {serial} names signing key {kid}, which is not among the keys given", err=True)
        raise typer.Exit(1)
    if not verify_document(doc, public):
        typer.echo(f"fitref: the signature of certificate {serial} does NOT hold for key {kid}: its content is not "
                   "what the service signed", err=True)
        raise typer.Exit(1)
    c = doc["certificate"]
    typer.echo(f"certificate {serial} (test run {c.get('test_run_id')}, {c.get('participant')}, "
               f"{(c.get('software') or {}).get('name')}): the signature holds (Ed25519, key {kid})")


def audit(
    database_url: Annotated[Optional[str], typer.Option(help="The database (default: the service's, FITREF_DATABASE_URL).")] = None,
) -> None:
    """Walk the chain of evaluations and certificates; exit 1 at the first break, naming it.

    Checks each link, each entry's hash, each record's stored text against its hash, each certificate's signature
    and its report, and that every evaluation and completed run is in the chain.
    """
    from sqlalchemy import inspect
    from sqlalchemy.exc import SQLAlchemyError

    from .config import Settings
    from .db import make_engine
    from .ledger import audit as walk

    settings = Settings(**({"database_url": database_url} if database_url else {}))
    if settings.url.startswith("sqlite:///") and not Path(settings.url[len("sqlite:///"):]).exists():
        _bad(f"there is no database at {settings.url}")
    engine = make_engine(settings)
    try:
        if not inspect(engine).has_table("ledger"):
            _bad("the database has no record chain yet (run `fitref serve` once to migrate it)")
        with engine.connect() as conn:
            result = walk(conn)
    except SQLAlchemyError as exc:
        _bad(f"cannot read the database ({type(exc.orig if hasattr(exc, 'orig') else exc).__name__})")
    finally:
        engine.dispose()
    if not result.ok:
        typer.echo(f"fitref audit: {result.problem}", err=True)
        raise typer.Exit(1)
    typer.echo(f"fitref audit: {result.records} records chained, every link and signature holds; head {result.head}")


@keys_app.command("rotate")
def keys_rotate() -> None:
    """Sign new certificates with a fresh Ed25519 key; the old public key stays listed for old certificates."""
    from .config import Settings
    from .db import init_database, record_signing_key
    from .signing import rotate_signing_key

    settings = Settings()
    engine = init_database(settings)
    try:
        key = rotate_signing_key(settings.data_dir)
        with engine.begin() as conn:
            record_signing_key(conn, key)
    finally:
        engine.dispose()
    typer.echo(f"new signing key {key.key_id}")


@keys_app.command("list")
def keys_list() -> None:
    """The public keys of this data directory (id, base64 raw key), the current one marked."""
    from .config import Settings
    from .signing import published_keys, signing_key

    settings = Settings()
    current = signing_key(settings.data_dir).key_id
    for kid, pub in published_keys(settings.data_dir).items():
        typer.echo(f"{kid}\t{pub}{chr(9) + 'current' if kid == current else ''}")


db_app = typer.Typer(add_completion=False, no_args_is_help=True, help="Database roles (PostgreSQL).")

APPEND_ONLY_TABLES = ("evaluations", "ledger", "signing_keys")


@db_app.command("grant-service-role")
def db_grant_service_role(
    role: Annotated[str, typer.Argument(help="An existing PostgreSQL role the service will connect as.", show_default=False)],
    database_url: Annotated[Optional[str], typer.Option(help="The database, as its owner (default FITREF_DATABASE_URL).")] = None,
) -> None:
    """Give ROLE what the service needs and no more: it may never UPDATE, DELETE or TRUNCATE evaluations or the ledger.

    Run it as the schema's owner after migrating; then serve as ROLE with FITREF_AUTO_MIGRATE=false.  Completing a
    run needs UPDATE on test_runs (the triggers still refuse it on completed runs); the job queue's tables
    (fitref_queue_*) UPDATE and DELETE.
    """
    import re

    from sqlalchemy import text

    from .config import Settings
    from .db import make_engine

    settings = Settings(**({"database_url": database_url} if database_url else {}))
    if not settings.url.startswith("postgresql"):
        _bad("roles are PostgreSQL's; on SQLite the triggers and the file's 0600 mode guard the records")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,62}", role):
        _bad(f"{role!r} is not a plain PostgreSQL role name (letters, digits, underscores)")
    from .services.jobs import QUEUE_TABLES, create_queue_tables

    engine = make_engine(settings)
    try:
        create_queue_tables(settings)
        with engine.begin() as c:
            schema = c.execute(text("SELECT current_schema()")).scalar()
            q = f'"{schema}"'
            for stmt in (f"GRANT USAGE ON SCHEMA {q} TO {role}",
                         f"GRANT SELECT, INSERT ON ALL TABLES IN SCHEMA {q} TO {role}",
                         f"GRANT USAGE, SELECT ON ALL SEQUENCES IN SCHEMA {q} TO {role}",
                         f"REVOKE UPDATE, DELETE, TRUNCATE ON {', '.join(APPEND_ONLY_TABLES)} FROM {role}",
                         f"GRANT UPDATE ON test_runs, datasets TO {role}",
                         f"GRANT DELETE ON test_runs, blind_fingerprints TO {role}",
                         # the job queue takes its jobs, results and revocations out again
                         f"GRANT UPDATE, DELETE ON {', '.join(QUEUE_TABLES)} TO {role}"):
                c.execute(text(stmt))
    except Exception as exc:  # noqa: BLE001 - a database refusal, said in one sentence
        _bad(f"the database refused the grants ({str(getattr(exc, 'orig', exc)).splitlines()[0]})")
    finally:
        engine.dispose()
    typer.echo(f"role {role} may read and append, and never UPDATE, DELETE or TRUNCATE {', '.join(APPEND_ONLY_TABLES)}")


def register(app: typer.Typer) -> None:
    """Add the trust commands to the ``fitref`` app."""
    app.command("verify")(verify)
    app.command("audit")(audit)
    app.add_typer(keys_app, name="keys")
    app.add_typer(db_app, name="db")
