"""``make run``: the whole platform on its embedded default, supervised.

Prepares the data folder (SQLite database migrated to head, demo clinic seeded, password printed), then
starts and supervises the bus router (listening on ``REHAB_ZENOH_LISTEN``), the backend, and one device
simulator and one control runtime per device in ``REHAB_DEVICE_IDS``, all Zenoh clients of the router
over loopback (``REHAB_ZENOH_CONNECT``).
A child that dies is restarted with a back-off; Ctrl-C or SIGTERM stops every child and exits.
Each child's output goes to ``<data_dir>/logs/<name>.log``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

from backend.settings import Settings
from devices.node import realtime
from devices.sim.kinds import kind_for_device

STOP_GRACE_S = 5.0
MAX_BACKOFF_S = 10.0


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    process: subprocess.Popen | None = None
    restarts: int = 0
    next_start: float = 0.0
    started_at: float = field(default=0.0)

    pid_path: Path | None = None
    realtime: bool = False  # a control-loop process: real-time scheduling
    pinned: bool = True  # with realtime: kept on the last CPU (devices.node.realtime)

    def start(self, env: dict[str, str]) -> None:
        log = open(self.log_path, "ab")
        if self.realtime:  # the child applies it once started (devices.node.realtime), not during its imports
            env = {**env, realtime.ENV: "pinned" if self.pinned else "spread"}
        self.process = subprocess.Popen(self.argv, stdout=log, stderr=subprocess.STDOUT, env=env,
                                        start_new_session=True)  # Ctrl-C reaches us; we stop the children
        log.close()
        self.started_at = time.monotonic()
        if self.pid_path is not None:  # for operators (and fault tests) that need to signal one process
            self.pid_path.write_text(f"{self.process.pid}\n")

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()


PINNED_DEVICES_MAX = 1  # one device's loops (~30 % of a core) fit on one CPU; more spread over all of them


def children_for(settings: Settings) -> list[Child]:
    py = sys.executable
    logs = settings.log_dir
    devices = [kind_for_device(entry) for entry in (d.strip() for d in settings.device_ids.split(",")) if entry]
    pinned = len(devices) <= PINNED_DEVICES_MAX
    children = [Child("bus-router", [py, "-m", "devices.protocol.router", "--listen", settings.zenoh_listen],
                      logs / "bus-router.log", realtime=True, pinned=pinned),
                Child("backend", [py, "-m", "uvicorn", "--factory", "backend.app:create_app", "--host",
                                  settings.http_host, "--port", str(settings.http_port), "--log-level", "warning"],
                      logs / "backend.log")]
    for device_id, kind in devices:
        children.append(Child(f"sim-{device_id}", [py, "-m", "devices.sim", kind, "--id", device_id,
                                                   "--patient", settings.sim_patient], logs / f"sim-{device_id}.log",
                              realtime=True, pinned=pinned))
        children.append(Child(f"runtime-{device_id}", [py, "-m", "controllers.runtime", "--device", device_id],
                              logs / f"runtime-{device_id}.log", realtime=True, pinned=pinned))
    run_dir = settings.data_dir / "run"
    run_dir.mkdir(parents=True, exist_ok=True)
    for child in children:
        child.pid_path = run_dir / f"{child.name}.pid"
    return children


def prepare(settings: Settings) -> str:
    """Migrate, seed, and return the demo banner."""
    from backend.db import create_db_engine, create_session_factory
    from backend.db.migrate import upgrade_head
    from backend.seed import demo_banner, ensure_demo_password, seed_demo

    for folder in (settings.data_dir, settings.log_dir, settings.spool_dir):
        folder.mkdir(parents=True, exist_ok=True)
    upgrade_head(settings.sqlalchemy_url)
    password, _ = ensure_demo_password(settings)
    engine = create_db_engine(settings.sqlalchemy_url)
    try:
        with create_session_factory(engine)() as db:
            seed_demo(db, password)
    finally:
        engine.dispose()
    return demo_banner(settings, password)


def wait_healthy(url: str, process: subprocess.Popen, timeout: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        try:
            with urllib.request.urlopen(url, timeout=1.0) as response:
                if response.status == 200:
                    return True
        except OSError:
            time.sleep(0.2)
    return False


def main() -> int:
    settings = Settings()
    t0 = time.monotonic()
    banner = prepare(settings)
    env = {**os.environ, "REHAB_AUTO_MIGRATE": "false", "PYTHONUNBUFFERED": "1"}
    # the laws' matrices are tiny: threaded BLAS gains nothing, and its idle workers spin after start-up
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    children = children_for(settings)
    stopping = False

    def request_stop(*_args) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)

    router, backend, others = children[0], children[1], children[2:]
    router.start(env)
    backend.start(env)
    url = f"http://{settings.http_host}:{settings.http_port}"
    if not wait_healthy(f"{url}/api/v1/health", backend.process):
        print(f"The backend did not come up; see {backend.log_path}", file=sys.stderr)
        backend.stop()
        return 1
    for child in others:
        child.start(env)
    print(f"\nRehab platform is up in {time.monotonic() - t0:.1f} s: open {url}\n{banner}\n"
          f"Devices: {settings.device_ids}. Logs in {settings.log_dir}/. Stop with Ctrl-C.\n", flush=True)

    while not stopping:
        time.sleep(0.2)
        now = time.monotonic()
        for child in children:
            code = child.process.poll() if child.process else None
            if child.process is not None and code is not None:
                backoff = min(MAX_BACKOFF_S, 2.0 ** min(child.restarts, 4)) if now - child.started_at < 30 else 1.0
                print(f"{child.name} exited with code {code}; restarting in {backoff:.0f} s "
                      f"(see {child.log_path})", file=sys.stderr, flush=True)
                child.process, child.next_start = None, now + backoff
                child.restarts += 1
            if child.process is None and now >= child.next_start:
                child.start(env)

    print("Stopping…", flush=True)
    for child in reversed(children):
        child.stop()
    deadline = time.monotonic() + STOP_GRACE_S
    for child in children:
        if child.process is None:
            continue
        try:
            child.process.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            child.process.kill()
            print(f"{child.name} did not stop in {STOP_GRACE_S:.0f} s and was killed", file=sys.stderr)
    print("Stopped.", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
