"""Fingerprints of blind datasets, so that POST /v1/fits can refuse an open run's points and near copies of them.

Revision ID: 0003
Revises: 0002
"""
import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "blind_fingerprints",
        sa.Column("id", sa.Integer(), primary_key=True, autoincrement=True),
        sa.Column("dataset_id", sa.String(120), sa.ForeignKey("datasets.id"), nullable=False),
        sa.Column("test_run_id", sa.String(40), sa.ForeignKey("test_runs.id"), nullable=False),
        sa.Column("signature", sa.String(16), nullable=False),
    )
    op.create_index("ix_blind_fingerprints_dataset_id", "blind_fingerprints", ["dataset_id"])
    op.create_index("ix_blind_fingerprints_test_run_id", "blind_fingerprints", ["test_run_id"])
    op.create_index("ix_blind_fingerprints_signature", "blind_fingerprints", ["signature"])
    # the blind datasets of runs ordered before this revision and still open get theirs now
    import json

    from service.services.fingerprint import signatures

    bind = op.get_bind()
    rows = bind.execute(sa.text(
        "SELECT d.id, d.test_run_id, d.coordinates, d.document FROM datasets d JOIN test_runs r ON r.id = d.test_run_id "
        "WHERE d.blind AND r.status = 'open'")).all()
    table = sa.table("blind_fingerprints", sa.column("dataset_id"), sa.column("test_run_id"), sa.column("signature"))
    for dataset_id, run_id, coordinates, document in rows:
        sigs = signatures(json.loads(document)["points"], coordinates)
        if sigs:
            op.bulk_insert(table, [{"dataset_id": dataset_id, "test_run_id": run_id, "signature": s} for s in sorted(sigs)])


def downgrade() -> None:
    op.drop_table("blind_fingerprints")
