"""The platform's one settings object: every ``REHAB_*`` environment variable is read here.

The backend, the control runtime, the device nodes and the launcher all build ``Settings()``; nothing else
reads the environment for configuration.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_SECRET = "change-me-development-only-not-a-secret"  # ≥ 32 bytes for HS256


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="REHAB_", extra="ignore")

    environment: Literal["development", "test", "production"] = "development"
    data_dir: Path = Path("var")  # database file, spools, logs
    database_url: str = ""  # default: sqlite file in data_dir
    http_host: str = "127.0.0.1"
    http_port: int = 8000
    secret_key: str = DEFAULT_SECRET  # signs access tokens
    access_token_minutes: int = 30  # short-lived; the dashboard renews its token while it is open
    login_max_failures: int = 5  # consecutive failed sign-ins that lock an account …
    login_lockout_minutes: float = 15.0  # … for this long (an admin can unlock it sooner)
    login_address_limit: str = "20 per 5 minutes"  # failed sign-ins from one client address (any usernames)
    demo_password: str = ""  # demo clinic password; generated and printed when empty
    demo_clinic: bool = True  # seed the demo clinic at start-up when the database has no users
    auto_migrate: bool = True  # run `alembic upgrade head` at backend start-up
    cors_origins: list[str] = []

    zenoh_listen: str = "tcp/127.0.0.1:7447"  # where the launcher's bus router listens (embedded default)
    zenoh_connect: str = "tcp/127.0.0.1:7447"  # where the backend, runtimes and device nodes connect
    # Every process is a Zenoh client of one router (Zenoh peers with scouting off do not forward for each
    # other): the launcher's `devices.protocol.router` in the embedded default, a Zenoh router in a deployment.
    zenoh_mode: Literal["peer", "client"] = "client"

    bus_enabled: bool = True  # the backend's Zenoh session, recorder and live hub (off in pure API tests)
    viewer_enabled: bool = True
    viewer_port: int = 8081  # viser listens on 127.0.0.1 only; the backend proxies it
    runtime_timeout_s: float = 3.0  # how long the backend waits for a runtime's answer
    device_ids: str = "pvsed-1,end-effector-1,cable-arm-1"  # devices the launcher simulates, each "ID" (kind from its prefix) or "ID=KIND"
    sim_patient: str = "moderate"  # the simulators' virtual patient profile: healthy, mild, moderate, severe, flaccid
    frontend_dist: Path = Path("frontend/dist")

    @model_validator(mode="after")
    def _refuse_default_secret(self) -> "Settings":
        if self.environment != "development":
            if self.secret_key == DEFAULT_SECRET:
                raise ValueError(f"REHAB_SECRET_KEY is left at its development default, which is refused in "
                                 f"{self.environment}; set a long random secret (e.g. `openssl rand -hex 32`)")
            if len(self.secret_key.encode()) < 32:
                raise ValueError("REHAB_SECRET_KEY is shorter than 32 bytes; set a long random secret "
                                 "(e.g. `openssl rand -hex 32`)")
        return self

    @property
    def sqlalchemy_url(self) -> str:
        """The database URL for SQLAlchemy (psycopg 3 driver for PostgreSQL)."""
        url = self.database_url or f"sqlite:///{(self.data_dir / 'rehab.db').as_posix()}"
        if url.startswith("postgresql://"):
            url = "postgresql+psycopg://" + url.removeprefix("postgresql://")
        return url

    @property
    def spool_dir(self) -> Path:
        return self.data_dir / "spool"

    @property
    def log_dir(self) -> Path:
        return self.data_dir / "logs"


@lru_cache
def get_settings() -> Settings:
    return Settings()
