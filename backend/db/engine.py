"""Engine and session factories from a database URL (SQLite file / memory, or PostgreSQL through psycopg 3)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import StaticPool


def normalize_url(url: str) -> str:
    """``postgresql://`` and ``postgres://`` URLs use the psycopg 3 driver; anything else is left as it is."""
    for prefix in ("postgresql://", "postgres://"):
        if url.startswith(prefix):
            return "postgresql+psycopg://" + url.removeprefix(prefix)
    return url


def _is_memory(database: str | None) -> bool:
    return not database or database == ":memory:" or database.startswith("file::memory:")


def _sqlite_pragmas(dbapi_connection: Any, _record: Any, *, wal: bool) -> None:
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA foreign_keys=ON")
        if wal:
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA synchronous=NORMAL")  # durable with WAL, much faster than FULL
        cursor.execute("PRAGMA busy_timeout=5000")
    finally:
        cursor.close()


def create_db_engine(url: str, **kwargs: Any) -> Engine:
    """An engine for ``url``.

    SQLite: foreign keys on, WAL journal (file databases), usable from FastAPI's thread pool
    (``check_same_thread=False``), the file's folder created if missing; ``sqlite://`` (memory) shares one
    connection. PostgreSQL: ``postgresql://`` means psycopg 3, connections are pinged before use, and the
    pool keeps up to 40 (another 10 on demand for the recorder and the bus): FastAPI runs sync routes on 40
    threads, and a connection opened and closed per request under load costs more than the request.
    Keyword arguments go to :func:`sqlalchemy.create_engine` and win over these defaults.
    """
    sa_url = make_url(normalize_url(url))
    if sa_url.get_backend_name() == "sqlite":
        memory = _is_memory(sa_url.database)
        if not memory:
            Path(sa_url.database or "").expanduser().parent.mkdir(parents=True, exist_ok=True)
        connect_args = {"check_same_thread": False, **kwargs.pop("connect_args", {})}
        options: dict[str, Any] = {"connect_args": connect_args}
        if memory:
            options["poolclass"] = StaticPool
        options.update(kwargs)
        engine = create_engine(sa_url, **options)
        event.listen(engine, "connect", lambda conn, rec: _sqlite_pragmas(conn, rec, wal=not memory))
        return engine
    options: dict[str, Any] = {"pool_pre_ping": True, **kwargs}
    if "poolclass" not in kwargs:  # a caller's NullPool (e.g.) takes no size
        options = {"pool_size": 40, "max_overflow": 10, **options}
    return create_engine(sa_url, **options)


def create_session_factory(engine: Engine, **info: Any) -> sessionmaker[Session]:
    """Sessions that keep loaded attributes after commit (so a route can return what it just saved).

    ``info`` is copied into every session's ``Session.info`` (the app puts its ``settings`` there).
    """
    return sessionmaker(bind=engine, expire_on_commit=False, info=dict(info))
