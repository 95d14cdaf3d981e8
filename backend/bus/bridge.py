"""The backend's Zenoh session.

It is a client of the bus router (``REHAB_ZENOH_CONNECT``), holds the backend's liveliness token (runtimes
follow it for the backend-loss policy), follows device and runtime liveliness, keeps each device's info and latest state, forwards control
queries to runtimes, and hands every telemetry batch and session event to its sinks (the recorder and
the live hub). Zenoh callbacks only decode and hand over; nothing here blocks the network threads.
"""

from __future__ import annotations

import logging
import os
import re
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import zenoh

from devices.protocol import (
    DeviceInfo,
    DeviceState,
    DropCounter,
    InfoRequest,
    RuntimeReply,
    RuntimeRequest,
    RuntimeStatus,
    SessionEvent,
    SpoolReply,
    SpoolRequest,
    TelemetryBatch,
    decode,
    encode,
    keys,
)
from devices.protocol.bus import open_session

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_MS = 15_000  # how long start-up waits for the bus router
STATE_RING = 64  # device states kept when the backend falls behind (newest win)
STREAM_FIFO = 20_000  # telemetry batches / events buffered (~6 min at 50 batches/s)


class RuntimeUnavailable(Exception):
    """The runtime did not answer in time (HTTP 504)."""


@dataclass
class DeviceEntry:
    device_id: str
    online: bool = False
    info: DeviceInfo | None = None
    runtime_online: bool = False
    last_seen: float = field(default_factory=time.time)
    _state_payload: bytes | None = None

    @property
    def state(self) -> DeviceState | None:
        if self._state_payload is None:
            return None
        try:
            return decode(keys.device_state(self.device_id), self._state_payload)
        except ValueError:
            return None

    @property
    def status(self) -> str:
        if not self.online:
            return "offline"
        state = self.state
        return state.status if state is not None else "unknown"


class BusBridge:
    def __init__(self, listen: str, connect: str = "", mode: str = "peer",
                 on_telemetry: Callable[[TelemetryBatch], None] | None = None,
                 on_event: Callable[[SessionEvent], None] | None = None):
        self.drops = DropCounter("backend bus")
        self.devices: dict[str, DeviceEntry] = {}
        self._lock = threading.Lock()
        self._runtime_lost_sinks: list[Callable[[str], None]] = []
        self._runtime_found_sinks: list[Callable[[str], None]] = []
        self._telemetry_sinks = [on_telemetry] if on_telemetry else []
        self._event_sinks = [on_event] if on_event else []
        self.z = open_session(mode=mode, listen=listen, connect=connect, connect_timeout_ms=CONNECT_TIMEOUT_MS)
        self.instance = re.sub(r"[^A-Za-z0-9_\-.]", "-", f"{socket.gethostname()}-{os.getpid()}")[:64]
        self._handles = [
            self.z.liveliness().declare_token(keys.backend_alive(self.instance)),
            self.z.liveliness().declare_subscriber(keys.ALL_DEVICES_ALIVE, self._on_device_alive, history=True),
            self.z.liveliness().declare_subscriber(keys.ALL_RUNTIMES_ALIVE, self._on_runtime_alive, history=True),
        ]
        # The streams go through Zenoh's own channels and are drained by threads of ours: a Python callback
        # would run on Zenoh's network threads and wait there for the GIL whenever the web app holds it —
        # and in the embedded default those threads route every state and command between device and
        # runtime. States: only the newest matters (a ring drops the oldest); telemetry and events: nothing
        # may be dropped (a FIFO deep enough for minutes; the runtime's spool fills any gap anyway).
        streams = [
            (f"{keys.PREFIX}/device/*/state", zenoh.handlers.RingChannel(STATE_RING), self._on_state),
            (keys.ALL_SESSION_TELEMETRY, zenoh.handlers.FifoChannel(STREAM_FIFO), self._on_telemetry),
            (keys.ALL_SESSION_EVENTS, zenoh.handlers.FifoChannel(STREAM_FIFO), self._on_event),
        ]
        self._threads = []
        for key, channel, handler in streams:
            subscriber = self.z.declare_subscriber(key, channel)
            self._handles.append(subscriber)
            thread = threading.Thread(target=self._drain, args=(subscriber, handler), name=f"bus {key}",
                                      daemon=True)
            thread.start()
            self._threads.append(thread)

    def add_telemetry_sink(self, sink: Callable[[TelemetryBatch], None]) -> None:
        self._telemetry_sinks.append(sink)

    def add_event_sink(self, sink: Callable[[SessionEvent], None]) -> None:
        self._event_sinks.append(sink)

    def add_runtime_lost_sink(self, sink: Callable[[str], None]) -> None:
        """``sink(device_id)`` when a device's control runtime leaves the bus."""
        self._runtime_lost_sinks.append(sink)

    def add_runtime_found_sink(self, sink: Callable[[str], None]) -> None:
        """``sink(device_id)`` when a device's control runtime joins the bus (a restart, or the bus back)."""
        self._runtime_found_sinks.append(sink)

    def close(self) -> None:
        for handle in self._handles:
            handle.undeclare()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self.z.close()

    def _drain(self, subscriber, handler: Callable[[zenoh.Sample], None]) -> None:
        for sample in subscriber:  # ends when the subscriber is undeclared
            try:
                handler(sample)
            except Exception:  # a sink's bug must not stop the stream
                log.exception("bus handler failed on %s", sample.key_expr)

    # --- callbacks ---------------------------------------------------------------------------------

    def _entry(self, device_id: str) -> DeviceEntry:
        with self._lock:
            if device_id not in self.devices:
                self.devices[device_id] = DeviceEntry(device_id)
            return self.devices[device_id]

    def _on_device_alive(self, sample: zenoh.Sample) -> None:
        try:
            _, device_id, _ = keys.parse(str(sample.key_expr))
        except ValueError:
            return
        entry = self._entry(device_id)
        entry.online = sample.kind == zenoh.SampleKind.PUT
        entry.last_seen = time.time()
        if entry.online:
            entry.info = None  # fetched again on demand: a restarted node may be another device
        log.info("device %s %s", device_id, "online" if entry.online else "offline")

    def _on_runtime_alive(self, sample: zenoh.Sample) -> None:
        try:
            _, device_id, _ = keys.parse(str(sample.key_expr))
        except ValueError:
            return
        entry = self._entry(device_id)
        was_online, entry.runtime_online = entry.runtime_online, sample.kind == zenoh.SampleKind.PUT
        log.info("runtime of %s %s", device_id, "online" if entry.runtime_online else "offline")
        if was_online and not entry.runtime_online:
            for sink in self._runtime_lost_sinks:
                sink(device_id)
        if entry.runtime_online and not was_online:
            for sink in self._runtime_found_sinks:
                sink(device_id)

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            _, device_id, _ = keys.parse(str(sample.key_expr))
        except ValueError:
            self.drops.record("foreign_key", str(sample.key_expr))
            return
        entry = self.devices.get(device_id)
        if entry is not None:
            entry._state_payload = sample.payload.to_bytes()  # decoded lazily: 500 Hz is cheap to keep

    def _on_telemetry(self, sample: zenoh.Sample) -> None:
        batch = self.drops.decode(str(sample.key_expr), sample.payload.to_bytes(), TelemetryBatch)
        if batch is not None:
            for sink in self._telemetry_sinks:
                sink(batch)

    def _on_event(self, sample: zenoh.Sample) -> None:
        event = self.drops.decode(str(sample.key_expr), sample.payload.to_bytes(), SessionEvent)
        if event is not None:
            for sink in self._event_sinks:
                sink(event)

    # --- queries (blocking: call from a worker thread) -----------------------------------------------

    def device_info(self, device_id: str, timeout: float = 2.0) -> DeviceInfo | None:
        entry = self._entry(device_id)
        if entry.info is not None:
            return entry.info
        key = keys.device_info(device_id)
        for reply in self.z.get(key, payload=encode(InfoRequest()), timeout=timeout):
            if reply.ok is not None:
                info = self.drops.decode(key, reply.ok.payload.to_bytes(), DeviceInfo)
                if info is not None:
                    entry.info = info
                    return info
        return None

    def runtime_request(self, device_id: str, request: RuntimeRequest, timeout: float) -> RuntimeReply:
        key = keys.runtime_control(device_id)
        for reply in self.z.get(key, payload=encode(request), timeout=timeout):
            if reply.ok is not None:
                answer = self.drops.decode(key, reply.ok.payload.to_bytes(), RuntimeReply)
                if answer is not None:
                    return answer
        raise RuntimeUnavailable(f"the runtime of device {device_id} did not answer within {timeout:.0f} s; "
                                 f"check that its control runtime process is running")

    def runtime_status(self, device_id: str, timeout: float = 2.0) -> RuntimeStatus | None:
        """The runtime's status, None when it does not answer."""
        try:
            return self.runtime_request(device_id, RuntimeRequest(op="status"), timeout).status
        except RuntimeUnavailable:
            return None

    def fetch_spool(self, session_id: str, from_seq: int, from_event_seq: int = -1,
                    timeout: float = 3.0) -> SpoolReply | None:
        """Batches from ``from_seq`` on (a page) and events from ``from_event_seq`` on (-1: none)."""
        key = keys.session_spool(session_id)
        request = SpoolRequest(session_id=session_id, from_seq=from_seq, from_event_seq=from_event_seq)
        for reply in self.z.get(key, payload=encode(request), timeout=timeout):
            if reply.ok is not None:
                return self.drops.decode(key, reply.ok.payload.to_bytes(), SpoolReply)
        return None
