"""What the clinic backend's benchmarks share (``recorder_load``, ``review``, ``session_list``): fresh
databases, synthetic sessions in the controllers' recording columns, a real uvicorn serving the app,
CPU readings from ``/proc`` and percentiles.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ADMIN_URL_ENV = "REHAB_TEST_POSTGRES_URL"
DEFAULT_ADMIN_URL = "postgresql://postgres@127.0.0.1:5432/test"
PASSWORD = "bench-password-not-a-secret"  # the demo clinic's password on the benchmark servers


def progress(section: str, message: str) -> None:
    print(f"[{section}] {message}", file=sys.stderr, flush=True)


# --- databases ------------------------------------------------------------------------------------------

def postgres_database() -> str | None:
    """A fresh database on the local server (REHAB_TEST_POSTGRES_URL), or None when it does not answer."""
    import psycopg

    url = os.environ.get(ADMIN_URL_ENV, DEFAULT_ADMIN_URL)
    try:
        with psycopg.connect(url, autocommit=True, connect_timeout=3) as conn:
            name = f"rehab_bench_{uuid.uuid4().hex[:8]}"
            conn.execute(f'CREATE DATABASE "{name}"')
    except psycopg.OperationalError:
        return None
    return url.rsplit("/", 1)[0] + f"/{name}"


def drop_database(url: str) -> None:
    import psycopg

    admin = os.environ.get(ADMIN_URL_ENV, DEFAULT_ADMIN_URL)
    with psycopg.connect(admin, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{url.rsplit("/", 1)[1]}" WITH (FORCE)')


@contextmanager
def database(kind: str) -> Iterator[str | None]:
    """A fresh, migrated database URL of ``kind`` ("postgres" or "sqlite"), removed afterwards; None when
    PostgreSQL does not answer."""
    from backend.db.migrate import upgrade_head

    if kind == "sqlite":
        with tempfile.TemporaryDirectory(prefix="rehab-bench-db-") as tmp:
            url = f"sqlite:///{tmp}/bench.db"
            upgrade_head(url)
            yield url
        return
    url = postgres_database()
    if url is None:
        yield None
        return
    try:
        upgrade_head(url)
        yield url
    finally:
        drop_database(url)


# --- synthetic sessions -----------------------------------------------------------------------------------

def signals(names: list[str], t: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """Smooth signals with sensor noise for each column (``mode`` as codes held for seconds): what a
    session records, so that the chunks compress as real ones do (float32 noise barely compresses)."""
    rng = np.random.default_rng(seed)
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(names):
        if name == "mode":
            out[name] = ((t // 7.0 + seed) % 3).astype(np.float64)
            continue
        f = 0.1 + 0.05 * (i % 7)
        out[name] = (np.sin(2 * np.pi * f * t + i) + 0.3 * np.sin(2 * np.pi * 3.1 * f * t)
                     + 0.01 * rng.normal(size=t.size))
    return out


def seed_clinic(sessionmaker, patients: int = 1) -> tuple[int, list[int]]:
    """A clinician (created_by of the sessions) and ``patients`` patients; returns (user id, patient ids).
    Uses the demo clinic's clinician when the app seeded it."""
    from sqlalchemy import select

    from backend.db.models import Patient, User

    with sessionmaker() as db:
        user = db.scalar(select(User).where(User.username == "clinician"))
        if user is None:
            user = User(username=f"bench-{uuid.uuid4().hex[:6]}", full_name="Bench", role="clinician",
                        password_hash="x")
            db.add(user)
        rows = [Patient(code=f"B-{uuid.uuid4().hex[:8]}", full_name=f"Bench patient {k}", height_m=1.7,
                        mass_kg=70.0, forearm_length_m=0.45, affected_side=("left", "right")[k % 2],
                        rom_min_rad=0.17, rom_max_rad=2.27) for k in range(patients)]
        db.add_all(rows)
        db.commit()
        return user.id, [p.id for p in rows]


def new_sessions(sessionmaker, count: int, controller: str, device_id: str, status: str = "running",
                 patients: int = 1, **fields) -> list[int]:
    """``count`` sessions of ``controller`` (their ids), as the backend creates them."""
    from backend.db.base import utcnow
    from backend.db.models import TherapySession

    user_id, patient_ids = seed_clinic(sessionmaker, patients)
    with sessionmaker() as db:
        rows = [TherapySession(patient_id=patient_ids[k % len(patient_ids)], device_id=device_id,
                               controller=controller, params={}, status=status, created_by_id=user_id,
                               started_at=utcnow(), **fields) for k in range(count)]
        db.add_all(rows)
        db.commit()
        return [s.id for s in rows]


# --- a real server -----------------------------------------------------------------------------------------

def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class Server:
    url: str
    process: subprocess.Popen
    token: str
    log_path: Path
    database_url: str

    @property
    def headers(self) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.token}"}

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")[-3000:]


@contextmanager
def clinic_server(database_url: str, username: str = "clinician", timeout: float = 60.0) -> Iterator[Server]:
    """The backend as the launcher starts it (``uvicorn --factory backend.app:create_app``, one process)
    on ``database_url``, without the bus and the 3D viewer, the demo clinic seeded; signed in as
    ``username`` through ``/api/v1/auth/login``."""
    import httpx

    port = free_port()
    with tempfile.TemporaryDirectory(prefix="rehab-bench-server-") as tmp:
        env = {**os.environ, "REHAB_DATABASE_URL": database_url, "REHAB_DATA_DIR": tmp,
               "REHAB_BUS_ENABLED": "false", "REHAB_VIEWER_ENABLED": "false", "REHAB_DEMO_CLINIC": "true",
               "REHAB_DEMO_PASSWORD": PASSWORD, "REHAB_HTTP_PORT": str(port),
               "REHAB_FRONTEND_DIST": str(Path(tmp) / "no-dashboard")}
        log_path = Path(tmp) / "backend.log"
        with open(log_path, "wb") as log:
            process = subprocess.Popen(
                [sys.executable, "-m", "uvicorn", "--factory", "backend.app:create_app", "--host", "127.0.0.1",
                 "--port", str(port), "--log-level", "warning"], cwd=REPO, env=env, stdout=log,
                stderr=subprocess.STDOUT)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + timeout
            while True:
                if process.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"the backend did not come up:\n{log_path.read_text(errors='replace')}")
                try:
                    if httpx.get(f"{url}/api/v1/health", timeout=2.0).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                time.sleep(0.2)
            response = httpx.post(f"{url}/api/v1/auth/login", data={"username": username, "password": PASSWORD},
                                  timeout=10.0)
            response.raise_for_status()
            yield Server(url, process, response.json()["access_token"], log_path, database_url)
        finally:
            if process.poll() is None:
                process.terminate()
                try:
                    process.wait(15)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()


# --- measurements -----------------------------------------------------------------------------------------

def cpu_seconds(pid: int, tid: int | None = None) -> float | None:
    """user + sys CPU seconds of a process, or of one of its threads (Linux ``/proc``); None when unreadable."""
    path = f"/proc/{pid}/task/{tid}/stat" if tid is not None else f"/proc/{pid}/stat"
    try:
        with open(path, encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime


def cores(before: float | None, after: float | None, wall_s: float) -> float | None:
    """CPU seconds per wall second between two ``cpu_seconds`` readings."""
    if before is None or after is None or wall_s <= 0:
        return None
    return round((after - before) / wall_s, 3)


def machine_load() -> dict:
    """How busy the machine is (other work shares its cores): the 1-minute load average and the share of
    the last 10 s in which some task waited for a CPU (``/proc/pressure/cpu``; None where unavailable)."""
    pressure = None
    try:
        with open("/proc/pressure/cpu", encoding="ascii") as f:
            some = f.readline().split()
        pressure = float(dict(part.split("=") for part in some[1:])["avg10"]) / 100.0
    except (OSError, KeyError, ValueError, IndexError):
        pass
    return {"loadavg_1min": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(), "cpu_pressure_avg10": pressure}


def percentiles_ms(seconds: list[float] | np.ndarray) -> dict[str, float]:
    """p50 / p99 / max (and the count) of durations given in seconds, in milliseconds."""
    values = np.asarray(seconds, dtype=float) * 1e3
    if values.size == 0:
        return {"count": 0}
    return {"count": int(values.size), "p50_ms": round(float(np.percentile(values, 50)), 3),
            "p99_ms": round(float(np.percentile(values, 99)), 3), "max_ms": round(float(values.max()), 3)}
