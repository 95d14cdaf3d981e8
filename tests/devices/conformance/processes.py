"""Real processes on a real bus for the conformance tests: a bus router (the embedded default's
topology), device processes (``python -m devices.sim`` or the broken device) as its clients, and the suite
(``python -m devices.conformance``) as another client. ``Bus.close`` kills every child it started.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"router exited early ({proc.returncode})")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise AssertionError(f"router not listening on {port} after {timeout:g} s")


@dataclass(frozen=True)
class SuiteRun:
    returncode: int
    stdout: str
    stderr: str
    report: dict  # the --json report ({} when none was written)

    def check(self, name: str) -> dict:
        return next(c for c in self.report["checks"] if c["name"] == name)

    def explain(self) -> str:
        return f"exit {self.returncode}\n{self.stdout}\n{self.stderr[-2000:]}"


@dataclass(frozen=True)
class SuiteProcess:
    proc: subprocess.Popen
    report_path: Path


class Bus:
    """A router on a free port; starts device processes and suite runs against it."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.children: list[subprocess.Popen] = []
        self.router = self._spawn("router", [sys.executable, "-m", "devices.protocol.router",
                                             "--listen", self.endpoint])
        _wait_listening(self.port, self.router)

    def _spawn(self, name: str, cmd: list[str]) -> subprocess.Popen:
        with (self.tmp / f"{name}.log").open("w") as log:  # the child keeps its own descriptor
            proc = subprocess.Popen(cmd, cwd=REPO, env=ENV, stdout=subprocess.DEVNULL, stderr=log)
        self.children.append(proc)
        return proc

    def start_sim(self, kind: str, device_id: str, *extra: str) -> subprocess.Popen:
        return self._spawn(device_id, [sys.executable, "-m", "devices.sim", kind, "--id", device_id,
                                       "--connect", self.endpoint, "--mode", "client", "--seed", "1", *extra])

    def start_broken(self, flaw: str, device_id: str) -> subprocess.Popen:
        return self._spawn(device_id, [sys.executable, "-m", "tests.devices.conformance.broken_device", flaw,
                                       "--id", device_id, "--connect", self.endpoint, "--mode", "client"])

    def suite(self, device_id: str, *extra: str, wait_s: float = 30.0) -> SuiteProcess:
        """Start ``python -m devices.conformance`` as a client of the router (finish it with :meth:`result`)."""
        report = self.tmp / f"{device_id}.json"
        report.unlink(missing_ok=True)
        proc = subprocess.Popen([sys.executable, "-m", "devices.conformance", device_id, "--connect", self.endpoint,
                                 "--mode", "client", "--json", str(report), "--wait-s", str(wait_s), *extra],
                                cwd=REPO, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.children.append(proc)
        return SuiteProcess(proc, report)

    @staticmethod
    def result(run: SuiteProcess, timeout: float = 60.0) -> SuiteRun:
        stdout, stderr = run.proc.communicate(timeout=timeout)
        report = json.loads(run.report_path.read_text()) if run.report_path.exists() else {}
        return SuiteRun(run.proc.returncode, stdout, stderr, report)

    def run(self, device_id: str, *extra: str, **kwargs) -> SuiteRun:
        return self.result(self.suite(device_id, *extra, **kwargs))

    def stop(self, proc: subprocess.Popen) -> None:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)

    def close(self) -> None:
        for proc in reversed(self.children):
            self.stop(proc)
