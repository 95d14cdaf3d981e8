"""The whole platform as `make run` starts it (``python -m backend.launcher``), on free ports, for tests and
the fault-injection benchmark.

``start_stack`` runs the launcher with its own data folder, database URL, HTTP, Zenoh and viewer ports,
waits until the backend answers and the devices and their runtimes are online, and returns a ``Stack``
with an authenticated HTTP client helper. ``stop`` sends SIGTERM like Ctrl-C would.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

DEMO_PASSWORD = "demo-password-for-tests"
ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class Stack:
    url: str
    data_dir: Path
    process: subprocess.Popen
    log_path: Path
    devices: tuple[str, ...]
    zenoh_endpoint: str = ""

    @contextmanager
    def client(self, username: str = "therapist") -> Iterator[httpx.Client]:
        """An HTTP client signed in as ``username`` (demo clinic)."""
        with httpx.Client(base_url=self.url, timeout=10.0) as client:
            response = client.post("/api/v1/auth/login", data={"username": username, "password": DEMO_PASSWORD})
            response.raise_for_status()
            client.headers["Authorization"] = f"Bearer {response.json()['access_token']}"
            yield client

    def pid(self, child: str) -> int:
        return int((self.data_dir / "run" / f"{child}.pid").read_text())

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_devices_ready(self, timeout: float = 30.0) -> dict:
        with self.client() as client:
            deadline = time.monotonic() + timeout
            devices = []
            while time.monotonic() < deadline:
                devices = client.get("/api/v1/devices").json()
                ready = {d["device_id"]: d for d in devices if d["online"] and d["runtime_online"]}
                if set(self.devices) <= set(ready) and all(ready[d]["info"] for d in self.devices):
                    return ready
                time.sleep(0.2)
        raise AssertionError(f"devices not ready after {timeout} s: {devices}\n{self.log()}")

    def stop(self, timeout: float = 15.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
                raise AssertionError(f"the launcher did not stop within {timeout} s\n{self.log()}")
        return self.process.returncode


def start_session(client: httpx.Client, device_id: str, controller: str, attempts: int = 3,
                  **fields) -> httpx.Response:
    """POST a session of ``controller`` on ``device_id`` for the demo clinic's first patient (``fields``: more
    of the request, e.g. ``supervision``) and return the last response. A device in a latched stop is reset
    first, and a start refused because the device latched one after that look (its watchdog, once the
    previous session's commands stopped: "reset it") is reset and tried again, as a therapist would."""
    patient = client.get("/api/v1/patients").json()["items"][0]["id"]
    for attempt in range(attempts):
        if attempt:
            time.sleep(0.5)
        if client.get(f"/api/v1/devices/{device_id}").json().get("status") in ("protective_stop", "estop"):
            client.post(f"/api/v1/devices/{device_id}/reset")  # refused: the start below says why
        response = client.post("/api/v1/sessions", json={"patient_id": patient, "device_id": device_id,
                                                         "controller": controller, "params": {}, **fields})
        if not (response.status_code == 409 and "reset it" in response.text):
            break
    return response


def start_stack(data_dir: Path, database_url: str = "", devices: tuple[str, ...] = ("pvsed-1",),
                timeout: float = 60.0) -> Stack:
    data_dir.mkdir(parents=True, exist_ok=True)
    http_port, zenoh_port = free_port(), free_port()
    env = {
        **os.environ,
        "REHAB_DATA_DIR": str(data_dir),
        "REHAB_DATABASE_URL": database_url,
        "REHAB_HTTP_PORT": str(http_port),
        "REHAB_ZENOH_LISTEN": f"tcp/127.0.0.1:{zenoh_port}",
        "REHAB_ZENOH_CONNECT": f"tcp/127.0.0.1:{zenoh_port}",
        "REHAB_VIEWER_PORT": str(free_port()),
        "REHAB_DEMO_PASSWORD": DEMO_PASSWORD,
        "REHAB_DEVICE_IDS": ",".join(devices),
        "REHAB_FRONTEND_DIST": str(ROOT / "frontend" / "dist"),
    }
    log_path = data_dir / "launcher.log"
    with open(log_path, "wb") as log:
        process = subprocess.Popen([sys.executable, "-m", "backend.launcher"], cwd=ROOT, env=env, stdout=log,
                                   stderr=subprocess.STDOUT)
    stack = Stack(f"http://127.0.0.1:{http_port}", data_dir, process, log_path, devices,
                  zenoh_endpoint=f"tcp/127.0.0.1:{zenoh_port}")
    deadline = time.monotonic() + timeout
    while "Rehab platform is up" not in stack.log():
        if process.poll() is not None or time.monotonic() > deadline:
            stack.stop()
            raise AssertionError(f"the launcher did not come up:\n{stack.log()}")
        time.sleep(0.2)
    return stack
