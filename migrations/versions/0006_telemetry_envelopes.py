"""telemetry_envelopes: each telemetry chunk's min/max envelope, for zoomed-out plots

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-13

One row per chunk, written by the recorder with the chunk (``backend.recorder.chunks`` describes the bytes).
A table of its own rather than a column of ``telemetry_chunks``: on SQLite a column added after the chunk's
data blob can only be reached through the blob's overflow pages, so reading the envelopes would read all the
data. Nothing is backfilled: chunks recorded before this revision have no row, and their envelope is computed
from their data when read (``backend.sessions.telemetry``).
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | Sequence[str] | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "telemetry_envelopes",
        sa.Column("chunk_id", sa.Integer(), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(["chunk_id"], ["telemetry_chunks.id"],
                                name=op.f("fk_telemetry_envelopes_chunk_id_telemetry_chunks"), ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("chunk_id", name=op.f("pk_telemetry_envelopes")),
    )


def downgrade() -> None:
    op.drop_table("telemetry_envelopes")
