"""``fitref serve`` and ``fitref participants``: the service's commands, registered on the main Typer app."""
from __future__ import annotations

import os

import typer

__all__ = ["register"]

participants_app = typer.Typer(add_completion=False, no_args_is_help=True, help="Participants and their API keys.")


def serve(
    host: str = typer.Option("127.0.0.1", help="Address to listen on."),
    port: int = typer.Option(8000, help="Port to listen on."),
    workers: int = typer.Option(1, min=1, max=64, help="Worker processes (use PostgreSQL via FITREF_DATABASE_URL for several)."),
) -> None:
    """Start the HTTP service (uvicorn) with the open suite loaded; SQLite in the data directory by default."""
    import uvicorn

    from .config import Settings
    from .db import init_database, register_signing_key, secret_fingerprint, secret_key

    settings = Settings()
    engine = init_database(settings)  # migrate and load the suite once, before any worker starts
    try:
        # the secrets too, before any worker starts (each is created race-free should several serve start at once)
        secret = secret_fingerprint(secret_key(settings))
        key_id = register_signing_key(engine, settings).key_id
    finally:
        engine.dispose()
    typer.echo(f"fitref: blind data seeded from secret {secret} (a hash of it); certificates signed with key {key_id}",
               err=True)
    if workers > 1 and settings.url.startswith("sqlite"):
        typer.echo("note: several workers share one SQLite file; PostgreSQL (FITREF_DATABASE_URL) suits them better", err=True)
    typer.echo(f"fitref: database {settings.url.split('@')[-1]}; serving on http://{host}:{port}/", err=True)
    os.environ["FITREF_AUTO_MIGRATE"] = "false"
    uvicorn.run("service.main:create_app", factory=True, host=host, port=port, workers=workers, log_level="info")


@participants_app.command("add")
def participants_add(name: str = typer.Argument(..., help="The participant's name (unique).")) -> None:
    """Register a participant and print its API key, once (only its hash is kept)."""
    from sqlalchemy.orm import Session

    from . import crud
    from .config import Settings
    from .db import init_database
    from .errors import ServiceError

    engine = init_database(Settings())
    try:
        with Session(engine) as s, s.begin():
            p, key = crud.create_participant(session=s, name=name)
            pid = p.id
    except ServiceError as exc:
        typer.echo(f"error: {exc.message}", err=True)
        raise typer.Exit(2)
    finally:
        engine.dispose()
    typer.echo(f"participant {pid}: {name}", err=True)
    typer.echo("API key (shown this once; send it as the X-API-Key header):", err=True)
    typer.echo(key)


@participants_app.command("list")
def participants_list() -> None:
    """List the registered participants (never their keys)."""
    from sqlalchemy.orm import Session

    from . import crud
    from .config import Settings
    from .db import init_database

    engine = init_database(Settings())
    with Session(engine) as s:
        for p in crud.list_participants(session=s):
            typer.echo(f"{p.id}\t{p.name}\t{p.created_at.isoformat()}")
    engine.dispose()


def register(app: typer.Typer) -> None:
    """Add the service commands to the ``fitref`` app."""
    app.command("serve")(serve)
    app.add_typer(participants_app, name="participants")
