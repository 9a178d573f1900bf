"""Alembic environment: the engine is handed in by ``service.db.migrate``."""
from alembic import context

from service.db import not_the_queues
from service.models import Base

config = context.config
target_metadata = Base.metadata


def run_migrations_online() -> None:
    engine = config.attributes["engine"]
    with engine.begin() as connection:
        context.configure(connection=connection, target_metadata=target_metadata, render_as_batch=True,
                          include_name=not_the_queues)
        with context.begin_transaction():
            context.run_migrations()


if context.is_offline_mode():
    raise SystemExit("offline migrations are not supported; run them through service.db.migrate")
run_migrations_online()
