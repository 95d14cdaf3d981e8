"""Alembic environment: the schema is ``backend.db.Base.metadata``; the URL comes from the caller or Settings.

Where the database comes from, first match wins:
1. ``config.attributes["connection"]``: an open SQLAlchemy connection (tests, programmatic use);
2. ``-x url=...`` on the alembic command line;
3. ``config.attributes["url"]`` (``backend.db.migrate.upgrade_head`` sets it);
4. ``Settings().sqlalchemy_url`` (REHAB_DATABASE_URL, or the SQLite file in REHAB_DATA_DIR).
"""

from __future__ import annotations

from logging.config import fileConfig

from alembic import context
from typing import Any

from sqlalchemy import Connection, pool

from backend.db import Base, UTCDateTime, create_db_engine, normalize_url
from backend.settings import Settings

config = context.config

if config.config_file_name is not None and config.attributes.get("configure_logger", True):
    fileConfig(config.config_file_name, disable_existing_loggers=False)

target_metadata = Base.metadata


def database_url() -> str:
    url = context.get_x_argument(as_dictionary=True).get("url") or config.attributes.get("url")
    return normalize_url(url or Settings().sqlalchemy_url)


def run_migrations_offline() -> None:
    """``alembic upgrade head --sql``: print the SQL instead of running it."""
    url = database_url()
    context.configure(
        url=url,
        target_metadata=target_metadata,
        literal_binds=True,
        dialect_opts={"paramstyle": "named"},
        render_as_batch=url.startswith("sqlite"),
    )
    with context.begin_transaction():
        context.run_migrations()


def render_item(type_: str, obj: Any, autogen_context: Any) -> str | bool:
    """Autogenerate writes ``sa.DateTime(timezone=True)`` for UTCDateTime (migrations import no app code)."""
    if type_ == "type" and isinstance(obj, UTCDateTime):
        return "sa.DateTime(timezone=True)"
    return False


def _run(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=connection.dialect.name == "sqlite",  # SQLite alters tables by copying them
        compare_type=True,
        render_item=render_item,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    engine = create_db_engine(database_url(), poolclass=pool.NullPool)
    try:
        with engine.connect() as connection:
            _run(connection)
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
