"""A runtime and its simulated device as real processes on a real bus, for tests that talk to them only over
Zenoh: a bus router (``python -m devices.protocol.router``), a device (``python -m devices.sim``) and a
runtime (``python -m controllers.runtime``) as the router's clients, and this test process as another
client. The router and the device come from the conformance tests' :class:`~tests.devices.conformance.
processes.Bus`; this adds the runtime, a session opener, bounded queries and a graceful stop (SIGTERM, then
SIGKILL) so that the processes' exit lines (the device's command and drop counters) reach their logs.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from devices.protocol import keys
from devices.protocol.bus import open_session
from devices.protocol.codec import DecodeError, decode, encode
from devices.protocol.messages import (
    DeviceInfo,
    DeviceState,
    InfoRequest,
    RuntimeReply,
    RuntimeRequest,
    SessionEvent,
    TelemetryBatch,
)
from tests.devices.conformance.processes import Bus

QUERY_TIMEOUT_S = 2.0
# the first demo patient of backend/seed.py, as the backend sends it (backend.sessions.service.patient_profile)
PATIENT = {"code": "P-0001", "mass_kg": 63.0, "height_m": 1.66, "forearm_length_m": 0.43, "affected_side": "left",
           "rom_min_rad": 0.17, "rom_max_rad": 2.27}


def terminate(proc: subprocess.Popen, timeout: float = 5.0) -> int:
    """SIGTERM, then SIGKILL if the process has not exited within ``timeout``; returns its exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


class RigBus(Bus):
    """The conformance tests' router and device launcher, plus runtimes; closes its children gracefully."""

    def start_runtime(self, device_id: str) -> subprocess.Popen:
        spool = self.tmp / f"spool-{device_id}"
        return self._spawn(f"runtime-{device_id}", [sys.executable, "-m", "controllers.runtime", "--device", device_id,
                                                    "--connect", self.endpoint, "--mode", "client",
                                                    "--spool-dir", str(spool)])

    def close(self) -> None:
        for proc in reversed(self.children):
            terminate(proc)


@dataclass
class Watch:
    """What this process saw of one device and one session on the bus (filled by zenoh's threads)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    state: DeviceState | None = None
    statuses: set[str] = field(default_factory=set)  # every device status seen since the session started
    batches: list[int] = field(default_factory=list)  # telemetry batch seqs, in arrival order
    events: list[SessionEvent] = field(default_factory=list)
    undecodable: int = 0


class Rig:
    """One device process and its runtime on ``bus``, and a client session of this process."""

    def __init__(self, bus: RigBus, device_id: str, kind: str = "pvsed", *sim_args: str):
        self.bus, self.id = bus, device_id
        self.device = bus.start_sim(kind, device_id, *sim_args)
        self.runtime = bus.start_runtime(device_id)
        self.z = open_session("client", connect=bus.endpoint)
        self.watch = Watch()
        self.session_id = ""
        self._subscribers = [self.z.declare_subscriber(keys.device_state(device_id), self._on_state)]
        self.info: DeviceInfo | None = None

    # --- bus helpers ---------------------------------------------------------------------------------

    def query(self, key: str, payload: bytes, timeout: float = QUERY_TIMEOUT_S, decode_key: str | None = None):
        """The first ok reply to a get on ``key``, decoded as received on ``decode_key`` (default ``key``);
        None when nothing answered within ``timeout``. Raises DecodeError for an undecodable answer."""
        for reply in self.z.get(key, payload=payload, timeout=timeout):
            if reply.ok is not None:
                return decode(decode_key or key, reply.ok.payload.to_bytes())
        return None

    def runtime_query(self, payload: bytes, timeout: float = QUERY_TIMEOUT_S) -> RuntimeReply | None:
        reply = self.query(keys.runtime_control(self.id), payload, timeout)
        assert reply is None or isinstance(reply, RuntimeReply), reply
        return reply

    def status(self):
        reply = self.runtime_query(encode(RuntimeRequest(op="status")))
        assert reply is not None and reply.ok, f"the runtime did not answer status: {reply}\n{self.logs()}"
        return reply.status

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            state = decode(keys.device_state(self.id), sample.payload.to_bytes())
        except DecodeError:
            with self.watch.lock:
                self.watch.undecodable += 1
            return
        with self.watch.lock:
            self.watch.state = state
            self.watch.statuses.add(state.status)

    def _on_batch(self, sample: zenoh.Sample) -> None:
        try:
            batch = decode(keys.session_telemetry(self.session_id), sample.payload.to_bytes())
        except DecodeError:
            with self.watch.lock:
                self.watch.undecodable += 1
            return
        assert isinstance(batch, TelemetryBatch)
        with self.watch.lock:
            self.watch.batches.append(batch.seq)

    def _on_event(self, sample: zenoh.Sample) -> None:
        try:
            event = decode(keys.session_events(self.session_id), sample.payload.to_bytes())
        except DecodeError:
            with self.watch.lock:
                self.watch.undecodable += 1
            return
        with self.watch.lock:
            self.watch.events.append(event)

    # --- lifecycle -----------------------------------------------------------------------------------

    def wait_ready(self, timeout: float = 30.0) -> DeviceInfo:
        """Until the device answers its info query and the runtime reports the device online."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for name, proc in (("device", self.device), ("runtime", self.runtime)):
                if proc.poll() is not None:
                    raise AssertionError(f"the {name} exited early ({proc.returncode})\n{self.logs()}")
            if self.info is None:
                self.info = self.query(keys.device_info(self.id), encode(InfoRequest()), timeout=0.5)
            if self.info is not None:
                reply = self.runtime_query(encode(RuntimeRequest(op="status")), timeout=0.5)
                if reply is not None and reply.status.device_online and reply.status.device_status == "inactive":
                    return self.info
            time.sleep(0.1)
        raise AssertionError(f"device and runtime not ready after {timeout:g} s\n{self.logs()}")

    def start_session(self, session_id: str, controller: str = "tpi", params: dict | None = None) -> RuntimeReply:
        self.session_id = session_id
        self._subscribers += [self.z.declare_subscriber(keys.session_telemetry(session_id), self._on_batch),
                              self.z.declare_subscriber(keys.session_events(session_id), self._on_event)]
        reply = self.runtime_query(encode(RuntimeRequest(op="start", session_id=session_id, controller=controller,
                                                         params=params or {}, patient=PATIENT)), timeout=5.0)
        assert reply is not None and reply.ok and reply.status.state == "running", f"{reply}\n{self.logs()}"
        with self.watch.lock:
            self.watch.statuses.clear()
        return reply

    def wait_streaming(self, batches: int = 5, timeout: float = 5.0) -> int:
        """Until ``batches`` more telemetry batches arrived; returns the newest seq."""
        with self.watch.lock:
            start = len(self.watch.batches)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.watch.lock:
                if len(self.watch.batches) >= start + batches:
                    return self.watch.batches[-1]
            time.sleep(0.01)
        raise AssertionError(f"fewer than {batches} telemetry batches in {timeout:g} s\n{self.logs()}")

    def stop_device(self) -> str:
        """Stop the device process gracefully and return its log (its exit line carries the counters)."""
        code = terminate(self.device)
        assert code == 0, f"device exit code {code}\n{self.logs()}"
        return self.log("device")

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()
        self._subscribers = []
        terminate(self.runtime)
        terminate(self.device)
        self.z.close()

    def log(self, which: str) -> str:
        name = self.id if which == "device" else f"runtime-{self.id}"
        path: Path = self.bus.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def logs(self) -> str:
        return (f"--- device log ---\n{self.log('device')[-3000:]}\n"
                f"--- runtime log ---\n{self.log('runtime')[-3000:]}")
