"""Datasets say what their point rows are: cartesian coordinates or polar range readings.

Revision ID: 0002
Revises: 0001
"""
import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # every dataset stored before this revision holds cartesian rows
    with op.batch_alter_table("datasets") as batch:
        batch.add_column(sa.Column("coordinates", sa.String(20), nullable=False, server_default="cartesian"))


def downgrade() -> None:
    with op.batch_alter_table("datasets") as batch:
        batch.drop_column("coordinates")
