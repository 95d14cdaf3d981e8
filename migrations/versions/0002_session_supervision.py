"""sessions.supervision: who watches the patient (local: a therapist at the device; remote: the dashboard only)

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | Sequence[str] | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("sessions") as batch:
        batch.add_column(sa.Column("supervision", sa.String(length=8), nullable=False, server_default="remote"))


def downgrade() -> None:
    with op.batch_alter_table("sessions") as batch:
        batch.drop_column("supervision")
