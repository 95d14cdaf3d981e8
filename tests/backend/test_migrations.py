from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.command import downgrade, upgrade
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect, text

from backend.db import Base, create_db_engine
from backend.db.migrate import ALEMBIC_INI, alembic_config, heads, upgrade_head
from tests.backend.conftest import BACKENDS

TABLES = {"users", "patients", "mvc_calibrations", "presets", "preset_versions", "sessions", "session_events",
          "telemetry_chunks", "telemetry_envelopes", "audit_log", "revoked_tokens", "devices"}


def test_exactly_one_head() -> None:
    script = ScriptDirectory.from_config(alembic_config())
    assert len(script.get_heads()) == 1, f"migrations have several heads: {script.get_heads()}; merge them"
    assert heads() == script.get_heads()


def test_revisions_are_a_straight_line_from_0001() -> None:
    script = ScriptDirectory.from_config(alembic_config())
    bases = script.get_bases()
    assert bases == ["0001"]


@pytest.mark.parametrize("kind", BACKENDS)
def test_upgrade_head_from_empty_and_back(kind: str, new_database, tmp_path: Path, monkeypatch) -> None:
    url = new_database(kind)
    monkeypatch.chdir(tmp_path)  # the config is found relative to the package, not the working directory
    upgrade_head(url)
    engine = create_db_engine(url)
    try:
        with engine.connect() as conn:
            assert TABLES <= set(inspect(conn).get_table_names())
            version = conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one()
            assert version == heads()[0]
            diffs = compare_metadata(MigrationContext.configure(conn), Base.metadata)
            assert diffs == [], f"the models and the migrations differ: {diffs}"
        upgrade_head(url)  # already at head: nothing to do, no error
        downgrade(alembic_config(url), "base")
        with engine.connect() as conn:
            assert set(inspect(conn).get_table_names()) - {"alembic_version"} == set()
        upgrade_head(url)
        with engine.connect() as conn:
            assert TABLES <= set(inspect(conn).get_table_names())
    finally:
        engine.dispose()


def test_sqlite_has_foreign_keys_and_wal(tmp_path: Path) -> None:
    engine = create_db_engine(f"sqlite:///{tmp_path / 'sub' / 'x.db'}")  # creates the folder
    try:
        with engine.connect() as conn:
            assert conn.execute(text("PRAGMA foreign_keys")).scalar_one() == 1
            assert conn.execute(text("PRAGMA journal_mode")).scalar_one() == "wal"
    finally:
        engine.dispose()


def test_naming_convention_names_constraints(db_url: str) -> None:
    engine = create_db_engine(db_url)
    try:
        with engine.connect() as conn:
            insp = inspect(conn)
            uniques = {u["name"] for u in insp.get_unique_constraints("session_events")}
            assert "uq_session_events_session_id_seq" in uniques
            indexes = {i["name"] for i in insp.get_indexes("telemetry_chunks")}
            assert "ix_telemetry_chunks_session_id_t0" in indexes
            fks = {f["name"] for f in insp.get_foreign_keys("sessions")}
            assert {"fk_sessions_patient_id_patients", "fk_sessions_created_by_id_users",
                    "fk_sessions_preset_version_id_preset_versions"} <= fks
            assert "uq_presets_patient_id_name" in {u["name"] for u in insp.get_unique_constraints("presets")}
            assert "uq_preset_versions_preset_id_version" in {u["name"] for u in
                                                              insp.get_unique_constraints("preset_versions")}
    finally:
        engine.dispose()


def test_env_uses_a_connection_handed_in(new_database) -> None:
    url = new_database("sqlite")
    engine = create_db_engine(url)
    try:
        with engine.begin() as conn:
            config = alembic_config()
            config.attributes["connection"] = conn
            upgrade(config, "head")
        with engine.connect() as conn:
            assert TABLES <= set(inspect(conn).get_table_names())
    finally:
        engine.dispose()


def test_alembic_command_line_with_x_url(new_database, tmp_path: Path) -> None:
    url = new_database("sqlite")
    alembic = Path(sys.executable).with_name("alembic")
    result = subprocess.run(
        [str(alembic), "-c", str(ALEMBIC_INI), "-x", f"url={url}", "upgrade", "head"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    engine = create_db_engine(url)
    try:
        with engine.connect() as conn:
            assert conn.execute(text("SELECT version_num FROM alembic_version")).scalar_one() == heads()[0]
    finally:
        engine.dispose()
