"""Records nobody can rewrite: append-only evaluations, completed runs and blind datasets, a hash chain, signing keys.

The database itself refuses, on SQLite and on PostgreSQL, every UPDATE and DELETE of an evaluation, of a ledger
entry, of a completed test run and of a blind dataset, and every INSERT that would replace one (SQLite's INSERT OR
REPLACE deletes the old row without firing delete triggers, so an insert over an existing id is refused before it
happens; PostgreSQL's ON CONFLICT DO UPDATE is an UPDATE).  PostgreSQL also refuses TRUNCATE of them.

The ledger chains every evaluation and every certificate (``service.ledger``); evaluations and completed runs
stored before this revision are chained here, in the order they were stored.

Revision ID: 0004
Revises: 0003
"""
import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None

# (table, condition on the stored row under which it may no longer change, or None: never)
PROTECTED = (
    ("evaluations", None),
    ("ledger", None),
    ("signing_keys", None),
    ("test_runs", "status = 'completed'"),
    ("datasets", "blind"),
)


def _sqlite_triggers():
    for table, cond in PROTECTED:
        old = f" WHEN OLD.{cond}" if cond else ""
        msg = {"test_runs": "completed test_runs are immutable", "datasets": "blind datasets are immutable"}.get(
            table, f"{table} are immutable: the table is append-only")
        yield (f"CREATE TRIGGER {table}_no_update BEFORE UPDATE ON {table}{old} "
               f"BEGIN SELECT RAISE(ABORT, '{msg}'); END")
        yield (f"CREATE TRIGGER {table}_no_delete BEFORE DELETE ON {table}{old} "
               f"BEGIN SELECT RAISE(ABORT, '{msg}'); END")
        key = "id" if table != "ledger" else "seq"
        if table == "signing_keys":
            key = "key_id"
        exists = f"SELECT 1 FROM {table} WHERE {key} = NEW.{key}" + (f" AND {cond}" if cond else "")
        yield (f"CREATE TRIGGER {table}_no_replace BEFORE INSERT ON {table} WHEN EXISTS ({exists}) "
               f"BEGIN SELECT RAISE(ABORT, '{msg}'); END")


def _postgresql_triggers():
    yield ("CREATE OR REPLACE FUNCTION fitref_append_only() RETURNS trigger AS $$ "
           "BEGIN RAISE EXCEPTION '% are immutable: the table is append-only', TG_TABLE_NAME; END; $$ LANGUAGE plpgsql")
    for table, cond in PROTECTED:
        when = f" WHEN (OLD.{cond})" if cond else ""
        yield (f"CREATE TRIGGER {table}_append_only BEFORE UPDATE OR DELETE ON {table} FOR EACH ROW{when} "
               f"EXECUTE FUNCTION fitref_append_only()")
        yield (f"CREATE TRIGGER {table}_no_truncate BEFORE TRUNCATE ON {table} FOR EACH STATEMENT "
               f"EXECUTE FUNCTION fitref_append_only()")


def upgrade() -> None:
    op.create_table(
        "ledger",
        sa.Column("seq", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("kind", sa.String(20), nullable=False),
        sa.Column("record_id", sa.String(40), nullable=False),
        sa.Column("record_sha256", sa.String(64), nullable=False),
        sa.Column("prev_sha256", sa.String(64), nullable=False),
        sa.Column("entry_sha256", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_index("ix_ledger_record", "ledger", ["kind", "record_id"], unique=True)
    op.create_table(
        "signing_keys",
        sa.Column("key_id", sa.String(32), primary_key=True),
        sa.Column("algorithm", sa.String(20), nullable=False),
        sa.Column("public_key", sa.String(200), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    # plain ADD COLUMNs and an index: no table copy (SQLite's would drop test_runs under its foreign keys)
    op.add_column("test_runs", sa.Column("serial", sa.String(40), nullable=True))
    op.add_column("test_runs", sa.Column("certificate", sa.Text(), nullable=True))
    op.create_index("ix_test_runs_serial", "test_runs", ["serial"], unique=True)

    from datetime import datetime, timezone

    from service.ledger import GENESIS, entry_hash, record_hash

    bind = op.get_bind()
    records = [("evaluation", i, t, c) for i, t, c in bind.execute(sa.text(
        "SELECT id, document, created_at FROM evaluations"))]
    records += [("report", i, t, c) for i, t, c in bind.execute(sa.text(
        "SELECT id, report, completed_at FROM test_runs WHERE status = 'completed' AND report IS NOT NULL"))]
    records.sort(key=lambda r: (str(r[3]), r[0] != "evaluation", r[1]))
    table = sa.table("ledger", sa.column("kind"), sa.column("record_id"), sa.column("record_sha256"),
                     sa.column("prev_sha256"), sa.column("entry_sha256"), sa.column("created_at"))
    prev, rows, now = GENESIS, [], datetime.now(timezone.utc)
    for kind, rid, text, _ in records:
        rsha = record_hash(text)
        h = entry_hash(prev, kind, rid, rsha)
        rows.append({"kind": kind, "record_id": rid, "record_sha256": rsha, "prev_sha256": prev, "entry_sha256": h,
                     "created_at": now})
        prev = h
    if rows:
        op.bulk_insert(table, rows)

    dialect = bind.dialect.name
    if dialect == "sqlite":
        op.execute("DROP TRIGGER IF EXISTS evaluations_immutable")
        for stmt in _sqlite_triggers():
            op.execute(stmt)
    elif dialect == "postgresql":
        op.execute("DROP TRIGGER IF EXISTS evaluations_immutable ON evaluations")
        for stmt in _postgresql_triggers():
            op.execute(stmt)


def downgrade() -> None:
    dialect = op.get_bind().dialect.name
    for table, _ in PROTECTED:
        if dialect == "sqlite":
            for suffix in ("no_update", "no_delete", "no_replace"):
                op.execute(f"DROP TRIGGER IF EXISTS {table}_{suffix}")
        elif dialect == "postgresql":
            op.execute(f"DROP TRIGGER IF EXISTS {table}_append_only ON {table}")
            op.execute(f"DROP TRIGGER IF EXISTS {table}_no_truncate ON {table}")
    if dialect == "sqlite":
        op.execute("CREATE TRIGGER evaluations_immutable BEFORE UPDATE ON evaluations "
                   "BEGIN SELECT RAISE(ABORT, 'evaluations are immutable'); END")
    elif dialect == "postgresql":
        op.execute("CREATE TRIGGER evaluations_immutable BEFORE UPDATE ON evaluations "
                   "FOR EACH ROW EXECUTE FUNCTION fitref_evaluations_immutable()")
        op.execute("DROP FUNCTION IF EXISTS fitref_append_only()")
    op.drop_index("ix_test_runs_serial", "test_runs")
    with op.batch_alter_table("test_runs") as batch:
        batch.drop_column("certificate")
        batch.drop_column("serial")
    op.drop_table("signing_keys")
    op.drop_table("ledger")
