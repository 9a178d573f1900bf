"""Initial schema: datasets, participants, test runs, append-only evaluations.

Revision ID: 0001
Revises:
"""
import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "participants",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("name", sa.String(200), nullable=False, unique=True),
        sa.Column("key_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_table(
        "test_runs",
        sa.Column("id", sa.String(40), primary_key=True),
        sa.Column("participant_id", sa.Integer(), sa.ForeignKey("participants.id"), nullable=False),
        sa.Column("status", sa.String(20), nullable=False),
        sa.Column("order", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("completed_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("software", sa.Text(), nullable=True),
        sa.Column("report", sa.Text(), nullable=True),
    )
    op.create_index("ix_test_runs_participant_id", "test_runs", ["participant_id"])
    op.create_table(
        "datasets",
        sa.Column("id", sa.String(120), primary_key=True),
        sa.Column("suite", sa.String(60), nullable=False),
        sa.Column("feature", sa.String(30), nullable=False),
        sa.Column("criterion", sa.String(30), nullable=False),
        sa.Column("difficulty", sa.String(30), nullable=True),
        sa.Column("units", sa.String(20), nullable=False),
        sa.Column("n_points", sa.Integer(), nullable=False),
        sa.Column("points_sha256", sa.String(64), nullable=False),
        sa.Column("blind", sa.Boolean(), nullable=False),
        sa.Column("test_run_id", sa.String(40), sa.ForeignKey("test_runs.id"), nullable=True),
        sa.Column("document", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    )
    op.create_index("ix_datasets_suite", "datasets", ["suite"])
    op.create_index("ix_datasets_feature", "datasets", ["feature"])
    op.create_index("ix_datasets_blind", "datasets", ["blind"])
    op.create_index("ix_datasets_test_run_id", "datasets", ["test_run_id"])
    op.create_table(
        "evaluations",
        sa.Column("id", sa.String(40), primary_key=True),
        sa.Column("dataset_id", sa.String(120), sa.ForeignKey("datasets.id"), nullable=False),
        sa.Column("participant_id", sa.Integer(), sa.ForeignKey("participants.id"), nullable=True),
        sa.Column("test_run_id", sa.String(40), sa.ForeignKey("test_runs.id"), nullable=True),
        sa.Column("verdict", sa.String(30), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("document", sa.Text(), nullable=False),
    )
    op.create_index("ix_evaluations_dataset_id", "evaluations", ["dataset_id"])
    op.create_index("ix_evaluations_participant_created", "evaluations", ["participant_id", "created_at"])
    # Reports are immutable once written: the database itself refuses to change them.
    dialect = op.get_bind().dialect.name
    if dialect == "sqlite":
        op.execute(
            "CREATE TRIGGER evaluations_immutable BEFORE UPDATE ON evaluations "
            "BEGIN SELECT RAISE(ABORT, 'evaluations are immutable'); END"
        )
    elif dialect == "postgresql":
        op.execute(
            "CREATE FUNCTION fitref_evaluations_immutable() RETURNS trigger AS $$ "
            "BEGIN RAISE EXCEPTION 'evaluations are immutable'; END; $$ LANGUAGE plpgsql"
        )
        op.execute(
            "CREATE TRIGGER evaluations_immutable BEFORE UPDATE ON evaluations "
            "FOR EACH ROW EXECUTE FUNCTION fitref_evaluations_immutable()"
        )


def downgrade() -> None:
    dialect = op.get_bind().dialect.name
    if dialect == "sqlite":
        op.execute("DROP TRIGGER IF EXISTS evaluations_immutable")
    elif dialect == "postgresql":
        op.execute("DROP TRIGGER IF EXISTS evaluations_immutable ON evaluations")
        op.execute("DROP FUNCTION IF EXISTS fitref_evaluations_immutable()")
    for t in ("evaluations", "datasets", "test_runs", "participants"):
        op.drop_table(t)
