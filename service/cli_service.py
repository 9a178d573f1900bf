"""``fitref serve`` and ``fitref participants``: the service's commands, registered on the main Typer app."""
from __future__ import annotations

import os
from pathlib import Path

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


def worker(
    fits: int = typer.Option(None, min=1, max=64, help="Fits computed at once (default FITREF_FIT_CONCURRENCY)."),
) -> None:
    """Drain the service's job queue (reference fits, blind datasets) on this host until interrupted.

    The queue is in the database the settings name (FITREF_DATABASE_URL, else the SQLite data directory): run as many
    workers as you like, on any host that reaches it, and set FITREF_QUEUE_IN_PROCESS=false on the servers when the
    workers are to do all of the fitting.
    """
    from sqlalchemy.engine import make_url

    from .config import Settings
    from .services.jobs import Jobs

    settings = Settings()
    jobs = Jobs(settings, fit_workers=fits, create_tables=settings.auto_migrate)
    shown = make_url(settings.url).render_as_string(hide_password=True)
    typer.echo(f"fitref: draining the job queue of {shown} with {jobs.pool.size} fit worker(s); Ctrl-C stops", err=True)
    try:
        jobs.consumer(jobs.pool.size).run()
    finally:
        jobs.close()


CreateOpt = typer.Option(False, "--create", help="Make the database if it does not exist yet (else: refuse).")


def _participants_database(create: bool):
    """The engine of the database the settings name, said on stderr; refused if absent unless ``create``.

    Without the server's ``FITREF_DATA_DIR`` / ``FITREF_DATABASE_URL`` these commands would otherwise make a
    fresh database in the home directory, and a key added there is unknown to the server.
    """
    from sqlalchemy import inspect
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import SQLAlchemyError

    from .config import Settings
    from .db import init_database, make_engine

    settings = Settings()
    shown = make_url(settings.url).render_as_string(hide_password=True)
    if settings.url.startswith("sqlite:///") and ":memory:" not in settings.url:
        exists = Path(settings.url[len("sqlite:///"):]).is_file()
    else:
        try:
            probe = make_engine(settings)
            with probe.connect() as c:
                exists = inspect(c).has_table("participants")
            probe.dispose()
        except SQLAlchemyError as exc:
            typer.echo(f"fitref: cannot open the database {shown} ({type(exc.orig or exc).__name__})", err=True)
            raise typer.Exit(2)
    if not exists and not create:
        typer.echo(f"fitref: there is no fitref database at {shown}; set FITREF_DATA_DIR or FITREF_DATABASE_URL as the "
                   "server has them to use its database, or give --create to make a new one there", err=True)
        raise typer.Exit(2)
    typer.echo(f"fitref: database {shown}{'' if exists else ' (created)'}", err=True)
    return init_database(settings)


@participants_app.command("add")
def participants_add(name: str = typer.Argument(..., help="The participant's name (unique)."),
                     create: bool = CreateOpt) -> None:
    """Register a participant and print its API key, once (only its hash is kept)."""
    from sqlalchemy.orm import Session

    from . import crud
    from .errors import ServiceError

    engine = _participants_database(create)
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
def participants_list(create: bool = CreateOpt) -> None:
    """List the registered participants (never their keys)."""
    from sqlalchemy.orm import Session

    from . import crud

    engine = _participants_database(create)
    with Session(engine) as s:
        for p in crud.list_participants(session=s):
            typer.echo(f"{p.id}\t{p.name}\t{p.created_at.isoformat()}")
    engine.dispose()


def register(app: typer.Typer) -> None:
    """Add the service commands to the ``fitref`` app."""
    app.command("serve")(serve)
    app.command("worker")(worker)
    app.add_typer(participants_app, name="participants")
