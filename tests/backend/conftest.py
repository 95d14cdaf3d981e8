"""Backend test fixtures, on SQLite and PostgreSQL.

Reusable by every backend test module (they are found automatically under tests/backend/):

- ``db_url``: parametrized over ``sqlite`` (a temp file) and ``postgres`` (marked ``postgres``); a database
  migrated to head (through ``upgrade_head``, so migrations are exercised) and emptied before each test.
- ``db_session``: a SQLAlchemy session on ``db_url``.
- ``demo_clinic``: seeds the demo clinic (users admin / clinician / therapist, password ``DEMO_PASSWORD``;
  patients P-0001, P-0002) and returns their ids.
- ``app_client``: a started ``TestClient`` of ``create_app`` on ``db_url`` with the demo clinic seeded.
- ``make_client(**settings)``: a started ``TestClient`` with other settings (its lifespan hooks run).
- ``auth_headers(client, username)``: bearer headers for a user (also in ``tests.backend.helpers``).
- ``new_database(kind)``: a brand-new empty database URL ("sqlite" or "postgres").

PostgreSQL: ``REHAB_TEST_POSTGRES_URL`` (default ``postgresql://postgres@127.0.0.1:5432/test``) names a server
and a database to connect to; each test session creates its own uniquely named databases there and drops
them at the end. A server that does not answer FAILS the postgres tests; set ``REHAB_SKIP_POSTGRES=1`` to
skip them instead.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import psycopg
import pytest
from fastapi.testclient import TestClient
from psycopg import sql
from pwdlib import PasswordHash
from pwdlib.hashers.argon2 import Argon2Hasher
from sqlalchemy import Engine, inspect, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session

from backend.app import create_app
from backend.auth import security
from backend.db import Patient, User, create_db_engine, create_session_factory
from backend.db.migrate import upgrade_head
from backend.seed import seed_demo
from backend.settings import Settings
from tests.backend.helpers import DEMO_PASSWORD, TEST_SECRET, auth_headers as _auth_headers

POSTGRES_URL = os.environ.get("REHAB_TEST_POSTGRES_URL", "postgresql://postgres@127.0.0.1:5432/test")
SKIP_POSTGRES = os.environ.get("REHAB_SKIP_POSTGRES") == "1"
SKIP_REASON = "REHAB_SKIP_POSTGRES=1: the PostgreSQL variants are skipped"

# Parametrize a test over both databases with ``@pytest.mark.parametrize("kind", BACKENDS)``.
BACKENDS = ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]


@pytest.fixture(scope="session", autouse=True)
def _fast_password_hashing() -> Iterator[None]:
    """Argon2id with tiny parameters: the recommended ones cost ~0.15 s a hash, too slow for hundreds of tests.

    Same code path (pwdlib, Argon2); test_auth checks the production parameters separately.
    """
    saved = security.password_hash
    security.password_hash = PasswordHash((Argon2Hasher(time_cost=1, memory_cost=1024, parallelism=1),))
    security._DUMMY_HASH = None
    yield
    security.password_hash = saved
    security._DUMMY_HASH = None


# --- databases ------------------------------------------------------------------------------------------


def _libpq(url: str) -> str:
    return url.replace("postgresql+psycopg://", "postgresql://", 1)


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[Callable[[], str]]:
    """A factory of fresh, uniquely named PostgreSQL databases (SQLAlchemy URLs), dropped at session end."""
    if SKIP_POSTGRES:
        pytest.skip(SKIP_REASON)
    try:
        admin = psycopg.connect(_libpq(POSTGRES_URL), autocommit=True, connect_timeout=5)
    except psycopg.OperationalError as exc:
        pytest.fail(
            f"PostgreSQL at {POSTGRES_URL} does not answer ({exc}).\n"
            "Start it, point REHAB_TEST_POSTGRES_URL at a server, or set REHAB_SKIP_POSTGRES=1 to skip.",
            pytrace=False,
        )
    created: list[str] = []

    def create() -> str:
        name = f"rehab_test_{os.getpid()}_{uuid.uuid4().hex[:10]}"
        admin.execute(sql.SQL("CREATE DATABASE {}").format(sql.Identifier(name)))
        created.append(name)
        url = make_url(_libpq(POSTGRES_URL)).set(drivername="postgresql+psycopg", database=name)
        return url.render_as_string(hide_password=False)

    try:
        yield create
    finally:
        for name in created:
            admin.execute(sql.SQL("DROP DATABASE IF EXISTS {} WITH (FORCE)").format(sql.Identifier(name)))
        admin.close()


@pytest.fixture
def new_database(request: pytest.FixtureRequest, tmp_path: Path) -> Callable[[str], str]:
    """``new_database("sqlite" | "postgres")``: the URL of a brand-new, empty database."""

    def make(kind: str) -> str:
        if kind == "sqlite":
            return f"sqlite:///{(tmp_path / f'{uuid.uuid4().hex[:8]}.db').as_posix()}"
        if kind == "postgres":
            return request.getfixturevalue("postgres_server")()
        raise ValueError(kind)

    return make


@dataclass
class _Migrated:
    urls: dict[str, str] = field(default_factory=dict)
    engines: dict[str, Engine] = field(default_factory=dict)


@pytest.fixture(scope="session")
def _migrated() -> Iterator[_Migrated]:
    state = _Migrated()
    yield state
    for engine in state.engines.values():
        engine.dispose()


def _empty_all_tables(engine: Engine) -> None:
    with engine.begin() as conn:
        names = [n for n in inspect(conn).get_table_names() if n != "alembic_version"]
        if not names:
            return
        # the audit log's append-only triggers (migration 0005) are held off for this one transaction only
        if conn.dialect.name == "postgresql":
            quoted = ", ".join(f'"{n}"' for n in names)
            conn.execute(text("SET LOCAL session_replication_role = replica"))
            conn.execute(text(f"TRUNCATE {quoted} RESTART IDENTITY CASCADE"))
        else:
            triggers = conn.execute(text("SELECT name, sql FROM sqlite_master WHERE type = 'trigger'")).all()
            for name, _ddl in triggers:
                conn.execute(text(f'DROP TRIGGER "{name}"'))
            conn.execute(text("PRAGMA foreign_keys=OFF"))
            for name in names:
                conn.execute(text(f'DELETE FROM "{name}"'))
            if "sqlite_sequence" in inspect(conn).get_table_names():
                conn.execute(text("DELETE FROM sqlite_sequence"))
            conn.execute(text("PRAGMA foreign_keys=ON"))
            for _name, ddl in triggers:
                conn.execute(text(ddl))


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, _migrated: _Migrated, tmp_path_factory: pytest.TempPathFactory) -> str:
    """A database at the head migration with every table empty (ids start at 1), on SQLite or PostgreSQL."""
    kind: str = request.param
    if kind == "postgres" and SKIP_POSTGRES:
        pytest.skip(SKIP_REASON)
    if kind not in _migrated.urls:
        if kind == "sqlite":
            url = f"sqlite:///{(tmp_path_factory.mktemp('db') / 'rehab.db').as_posix()}"
        else:
            url = request.getfixturevalue("postgres_server")()
        upgrade_head(url)
        _migrated.urls[kind] = url
        _migrated.engines[kind] = create_db_engine(url)
    _empty_all_tables(_migrated.engines[kind])
    return _migrated.urls[kind]


@pytest.fixture
def db_session(db_url: str) -> Iterator[Session]:
    engine = create_db_engine(db_url)
    try:
        with create_session_factory(engine)() as session:
            yield session
    finally:
        engine.dispose()


@dataclass(frozen=True)
class DemoClinic:
    password: str
    users: dict[str, int]  # username → id
    patients: dict[str, int]  # code → id


@pytest.fixture
def demo_clinic(db_url: str) -> DemoClinic:
    engine = create_db_engine(db_url)
    try:
        with create_session_factory(engine)() as db:
            assert seed_demo(db, DEMO_PASSWORD)
            users = {u.username: u.id for u in db.scalars(select(User))}
            patients = {p.code: p.id for p in db.scalars(select(Patient))}
    finally:
        engine.dispose()
    return DemoClinic(password=DEMO_PASSWORD, users=users, patients=patients)


# --- the app --------------------------------------------------------------------------------------------


def test_settings(db_url: str, data_dir: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "database_url": db_url,
        "data_dir": data_dir,
        "environment": "test",
        "secret_key": TEST_SECRET,
        "demo_password": DEMO_PASSWORD,
        "auto_migrate": False,
        "demo_clinic": False,
        "frontend_dist": data_dir / "no-frontend-dist",
        "cors_origins": [],
        "bus_enabled": False,  # API tests run without Zenoh; tests/backend/sessions start the bus themselves
    }
    values.update(overrides)
    return Settings(**values)


test_settings.__test__ = False  # type: ignore[attr-defined]  # not a test, despite the name


@pytest.fixture
def make_client(db_url: str, tmp_path: Path) -> Iterator[Callable[..., TestClient]]:
    """``make_client(**settings_overrides, lifespan_hooks=None, raise_server_exceptions=True)`` → started client."""
    clients: list[TestClient] = []

    def make(*, lifespan_hooks: Any = None, raise_server_exceptions: bool = True, **overrides: Any) -> TestClient:
        overrides.setdefault("database_url", db_url)
        settings = test_settings(overrides.pop("database_url"), tmp_path / "data", **overrides)
        app = create_app(settings, lifespan_hooks=lifespan_hooks)
        client = TestClient(app, raise_server_exceptions=raise_server_exceptions)
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in reversed(clients):
        client.__exit__(None, None, None)


@pytest.fixture
def app_client(make_client: Callable[..., TestClient], demo_clinic: DemoClinic) -> TestClient:
    """The backend on ``db_url`` with the demo clinic; sign in with ``auth_headers(app_client, "admin")``."""
    return make_client()


@pytest.fixture
def auth_headers() -> Callable[..., dict[str, str]]:
    return _auth_headers
