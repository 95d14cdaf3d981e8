"""Property-based fuzzing of the whole REST API with schemathesis, from the app's own OpenAPI document.

Every operation of ``/api/v1/openapi.json`` is called with generated requests: ones that follow the schema
and ones that break it on purpose (wrong types, numbers out of range, NUL characters, over-long strings,
missing fields, unsupported methods…). Each operation is run as each of the three roles (admin, clinician,
therapist: bearer tokens of the demo accounts) against a real backend:

- uvicorn serving ``create_app`` on a free loopback port, with its real lifespan;
- on SQLite, and on PostgreSQL (the ``postgres`` variant: it refuses NUL in text and holds ids in 32 bits,
  where SQLite does not mind);
- with the device bus on: a real Zenoh router (``devices.protocol.router``) in its own process and no
  device or runtime on it. So the device, session-control and calibration routes answer what they answer on
  a clinic's server whose devices are switched off (404 unknown device, 409 no runtime or session not
  running), instead of the 503 of a server run without the bus, and nothing is excluded;
- the database seeded with the demo clinic (users 1..3, patients 1..2), a stopped session 1 with a summary
  and two events, and a finished calibration 1 of patient 1, so that small path ids hit real rows.

Every answer must be no server error (5xx) and must match the schema the OpenAPI document declares for its
status (``response_schema_conformance``). The run is derandomized with a fixed seed: the same requests every
run, so CI is reproducible. For a longer hunt: ``REHAB_FUZZ_EXAMPLES=100`` (and ``REHAB_FUZZ_SEED=<n>``).
WebSocket routes are not in the OpenAPI document and are not fuzzed here.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import response_schema_conformance
from sqlalchemy import Engine, select, update

from backend.app import create_app
from backend.auth.security import create_access_token
from backend.db import User, create_db_engine, create_session_factory
from backend.db.base import utcnow
from backend.db.migrate import upgrade_head
from backend.db.models import MvcCalibration, SessionEvent, TherapySession
from backend.seed import seed_demo
from tests.backend.conftest import BACKENDS, test_settings
from tests.backend.helpers import DEMO_PASSWORD, TEST_SECRET

ROOT = Path(__file__).resolve().parents[2]
OPENAPI_PATH = "/api/v1/openapi.json"
ROLES = ("admin", "clinician", "therapist")  # the demo accounts are named after their roles
EXAMPLES = int(os.environ.get("REHAB_FUZZ_EXAMPLES", "8"))  # per operation and role, on top of the coverage phase
SEED = int(os.environ.get("REHAB_FUZZ_SEED", "20240611"))

pytestmark = pytest.mark.bus  # a Zenoh router in its own process

# The document the app serves at /api/v1/openapi.json (the server fixture checks that it serves this one).
# Building an app does no I/O; only its routes matter here.
DOCUMENT = create_app(test_settings("sqlite://", ROOT / "var" / "unused"), lifespan_hooks=[]).openapi()
CONFIG = schemathesis.Config.from_dict({"seed": SEED, "generation": {"deterministic": True, "max-examples": EXAMPLES}})
schema = schemathesis.openapi.from_dict(DOCUMENT, config=CONFIG)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def zenoh_router(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A bus router with nothing on it: the backend connects; no device or runtime ever joins."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    log_path = tmp_path_factory.mktemp("router") / "router.log"
    with open(log_path, "wb") as log:
        process = subprocess.Popen([sys.executable, "-m", "devices.protocol.router", "--listen", endpoint],
                                   cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20
        while "listening on" not in log_path.read_text(errors="replace"):
            if process.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"the Zenoh router did not start:\n{log_path.read_text(errors='replace')}")
            time.sleep(0.05)
        yield endpoint
    finally:
        process.terminate()
        process.wait(timeout=10)


def _seed(engine: Engine) -> None:
    """The demo clinic, a stopped session 1 (summary, two events) and a finished calibration 1 of patient 1."""
    with create_session_factory(engine)() as db:
        assert seed_demo(db, DEMO_PASSWORD)
        therapist = db.scalars(select(User).where(User.username == "therapist")).one()
        now = utcnow()
        session = TherapySession(patient_id=1, device_id="pvsed-1", controller="tpi", params={"R_a": 5.0},
                                 status="stopped", created_by=therapist, started_at=now, stopped_at=now,
                                 summary={"duration_s": 1.0})
        db.add(session)
        db.flush()
        db.add_all([SessionEvent(session_id=session.id, seq=0, t=0.0, wall_time=now.timestamp(), kind="started"),
                    SessionEvent(session_id=session.id, seq=1, t=1.0, wall_time=now.timestamp(), kind="stopped"),
                    MvcCalibration(patient_id=1, device_id="pvsed-1", channels=["biceps", "triceps"], duration_s=5.0,
                                   status="done", mvc_mV=[0.8, 0.5], created_by_id=therapist.id, finished_at=now)])
        db.commit()


@dataclass
class Server:
    url: str
    engine: Engine  # the server's database, for the fixtures
    headers: dict[str, dict[str, str]]  # role → bearer headers of its demo account


@pytest.fixture(scope="module", params=BACKENDS)
def server(request: pytest.FixtureRequest, zenoh_router: str,
           tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The backend under uvicorn on a migrated, seeded database, connected to the (empty) bus."""
    data_dir = tmp_path_factory.mktemp(f"fuzz-{request.param}")
    if request.param == "postgres":
        url = request.getfixturevalue("postgres_server")()
    else:
        url = f"sqlite:///{(data_dir / 'rehab.db').as_posix()}"
    config = test_settings(url, data_dir, bus_enabled=True, viewer_enabled=False, zenoh_connect=zenoh_router)
    upgrade_head(config.sqlalchemy_url)
    engine = create_db_engine(config.sqlalchemy_url)
    _seed(engine)
    with create_session_factory(engine)() as db:
        ids = {u.username: u.id for u in db.scalars(select(User))}
    headers = {role: {"Authorization": f"Bearer {create_access_token(ids[role], TEST_SECRET, 60)}"} for role in ROLES}

    port = _free_port()
    uv = uvicorn.Server(uvicorn.Config(create_app(config), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=uv.run, name=f"fuzz-backend-{request.param}", daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30
        while not uv.started:
            if not thread.is_alive() or time.monotonic() > deadline:
                raise AssertionError("the backend did not start (its log is above)")
            time.sleep(0.05)
        base = f"http://127.0.0.1:{port}"
        assert httpx.get(base + OPENAPI_PATH).json() == DOCUMENT, "the served OpenAPI is not the one fuzzed"
        yield Server(base, engine, headers)
    finally:
        uv.should_exit = True
        thread.join(timeout=20)
        engine.dispose()


@pytest.fixture(params=ROLES)
def role(request: pytest.FixtureRequest, server: Server) -> str:
    """A role to call as. Its account is made active with its own role again first: an earlier operation's
    requests (the admin's ``PATCH /users/{id}``) may have disabled it, changed its role or set a new password
    (which signs out the tokens issued before it)."""
    with server.engine.begin() as conn:
        for name in ROLES:
            conn.execute(update(User).where(User.username == name).values(role=name, is_active=True,
                                                                           tokens_valid_after=None))
    return request.param


@schema.parametrize()
# `role` is function-scoped on purpose: it resets the accounts once per operation and role, not per example.
@settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_api(case: schemathesis.Case, server: Server, role: str) -> None:
    response = case.call(base_url=server.url, headers=server.headers[role])
    case.validate_response(response, checks=[not_a_server_error, response_schema_conformance],
                           headers=server.headers[role])
