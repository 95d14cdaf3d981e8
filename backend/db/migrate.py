"""Run the Alembic migrations from Python (the launcher, the app's start-up hook and the tests use this)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.script import ScriptDirectory

from backend.db.engine import normalize_url

# The repository root holds alembic.ini and migrations/ (backend/db/migrate.py → ../../).
REPO_ROOT = Path(__file__).resolve().parents[2]
ALEMBIC_INI = REPO_ROOT / "alembic.ini"


def alembic_config(url: str | None = None) -> Config:
    """The project's Alembic config, independent of the working directory; ``url`` selects the database."""
    if not ALEMBIC_INI.is_file():
        raise FileNotFoundError(f"{ALEMBIC_INI} is missing: the migrations ship with the source tree")
    config = Config(str(ALEMBIC_INI))
    config.attributes["configure_logger"] = False  # leave the caller's (uvicorn's, pytest's) logging alone
    if url is not None:
        config.attributes["url"] = normalize_url(url)
    return config


def upgrade_head(url: str) -> None:
    """``alembic upgrade head`` on the database at ``url`` (an up-to-date database is left as it is)."""
    command.upgrade(alembic_config(url), "head")


def heads() -> list[str]:
    """The head revisions of the migration scripts (there must be exactly one)."""
    return list(ScriptDirectory.from_config(alembic_config()).get_heads())
