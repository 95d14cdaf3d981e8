"""users.tokens_valid_after: a password change signs the account out everywhere

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-13

Tokens issued before this time (their ``iat``, whole seconds) are refused. Set when an administrator sets a
new password; null (every unexpired token valid) for accounts whose password has not changed since.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0007"
down_revision: str | Sequence[str] | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("users") as batch:
        batch.add_column(sa.Column("tokens_valid_after", sa.DateTime(timezone=True), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("users") as batch:
        batch.drop_column("tokens_valid_after")
