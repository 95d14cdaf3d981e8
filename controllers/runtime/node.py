"""The control runtime process: one per device, binds sessions to the device over Zenoh.

Threads: one item of work at a time (``_work``). A device sample is run by the Zenoh callback that
delivered it when nothing is queued or in flight — a hand-off to another thread costs a wake-up per state,
a good part of the state → command latency. Everything else (control queries, liveliness changes, and
samples that arrive while the loop is busy) is queued, and the loop thread runs it in order; it holds
``_work`` even across its blocking device queries, during which samples queue up behind it (a callback
never waits for the lock, so Zenoh's threads are never blocked). Malformed payloads are counted and dropped.

States: idle → calibrating (an MVC trial; the device stays inactive and compliant) → idle, and
idle → running ⇄ paused → idle (stopped), with faulted from running or paused (left by ``reset``).

The backend-loss policy (docs/safety.md): the runtime follows the backends' liveliness tokens. When the last
backend leaves mid-session, a ``backend_lost`` event is spooled; a ``local`` session (a therapist at the
device) keeps running, a ``remote`` one is paused after BACKEND_GRACE_S and stays paused until a therapist
resumes it. Telemetry and events are spooled throughout, so the backend fills the gap when it returns.
"""

from __future__ import annotations

import gc
import logging
import queue
import threading
import time
from pathlib import Path

import msgspec
import zenoh

from controllers.runtime.calibration import MvcCalibration
from controllers.runtime.session import SessionLoop
from controllers.runtime.spool import Spool
from devices.protocol.bus import publisher_qos
from devices.protocol import (
    Command,
    DeviceControlReply,
    DeviceControlRequest,
    DeviceInfo,
    DeviceState,
    DropCounter,
    EmgBlock,
    InfoRequest,
    ReferenceState,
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

log = logging.getLogger("controllers.runtime")

DEVICE_QUERY_TIMEOUT_S = 2.0
STATE_TIMEOUT_S = 1.0  # a running session faults when the device sends no state for this long
BACKEND_GRACE_S = 5.0  # a remote-supervised session pauses when no backend is on the bus for this long


IDLE_STATE_DECIMATION = 25  # states kept while idle: 20 per second at 500 Hz

class RuntimeError_(Exception):
    """A refused control request: ``code`` for programs, the message for people."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


class RuntimeNode:
    def __init__(self, session: zenoh.Session, device_id: str, spool_dir: Path):
        self.z = session
        self.device_id = keys.check_id(device_id)
        self.spool_dir = spool_dir / self.device_id  # one folder per device: a runtime answers for its own
        self.drops = DropCounter(f"runtime {device_id}")
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.state = "idle"
        self.loop: SessionLoop | None = None
        self.spool: Spool | None = None
        self.fault = ""
        self.device_online = False
        self.device_status = ""
        self.last_state: DeviceState | None = None
        self.last_state_wall = 0.0
        self._spool_lock = threading.Lock()
        self._stopping = threading.Event()
        self._work = threading.Lock()  # held by whoever runs an item: the loop thread or a sample's callback
        self._queued_lock = threading.Lock()
        self._queued = 0  # items put and not yet run: while > 0 a callback queues behind them
        self._idle_states = 0
        self.calibration: MvcCalibration | None = None
        self.mvc: list[float] = []
        self.backends: set[str] = set()
        self.backend_lost_at: float | None = None  # monotonic time the last backend left during a session
        self.calibration_deadline = 0.0  # monotonic time by which a trial without sEMG is abandoned

        self._command_pub = session.declare_publisher(keys.device_command(device_id), **publisher_qos("command"))
        self._subscribers = [
            session.declare_subscriber(keys.device_state(device_id), self._enqueue),
            session.declare_subscriber(keys.device_emg(device_id), self._enqueue),
            session.declare_subscriber(keys.device_reference(device_id), self._enqueue),
        ]
        self._alive_sub = session.liveliness().declare_subscriber(
            keys.device_alive(device_id), self._on_device_alive, history=True)
        self._backend_sub = session.liveliness().declare_subscriber(
            keys.ALL_BACKENDS_ALIVE, self._on_backend_alive, history=True)
        self._control = session.declare_queryable(keys.runtime_control(device_id), self._on_control_query)
        # every session spooled here, the current one and earlier ones (a restarted runtime still answers)
        self._spool_queryable = session.declare_queryable(keys.ALL_SESSION_SPOOLS, self._on_spool_query)
        self._token = session.liveliness().declare_token(keys.runtime_alive(device_id))
        self._thread = threading.Thread(target=self._run, name=f"runtime-{device_id}", daemon=True)

    # --- zenoh callbacks ----------------------------------------------------------------------------

    def _put(self, item: tuple) -> None:
        with self._queued_lock:
            self._queued += 1
        self.inbox.put(item)

    def _enqueue(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        calibrating_emg = self.state == "calibrating" and key.endswith("/emg")
        if self.state not in ("running", "paused") and not calibrating_emg:
            # no session: only the device's status matters, so one state in IDLE_STATE_DECIMATION is enough,
            # and sEMG and the reference arm are not needed (an idle runtime then costs next to nothing)
            if not key.endswith("/state"):
                return
            self._idle_states = (self._idle_states + 1) % IDLE_STATE_DECIMATION
            if self._idle_states:
                return
        payload = sample.payload.to_bytes()
        if self._work.acquire(blocking=False):
            try:
                if self._queued == 0:  # nothing waits before it: run it here, now
                    self._process("sample", key, payload)
                    return
            finally:
                self._work.release()
        self._put(("sample", key, payload))

    def _on_device_alive(self, sample: zenoh.Sample) -> None:
        self._put(("alive", sample.kind == zenoh.SampleKind.PUT, None))

    def _on_backend_alive(self, sample: zenoh.Sample) -> None:
        self._put(("backend", sample.kind == zenoh.SampleKind.PUT, str(sample.key_expr)))

    def _on_control_query(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        if b"estop" in payload:  # the E-stop skips the queue: the device's stop goes out from here, at once
            try:
                request = decode(str(query.key_expr), payload)
            except ValueError:
                request = None
            if isinstance(request, RuntimeRequest) and request.op == "estop":
                self._command_pub.put(self._stop_command())
        self._put(("control", query, payload))

    def _on_spool_query(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        request = self.drops.decode(str(query.key_expr), payload, SpoolRequest)
        if request is None:
            reply = SpoolReply(session_id="", batches=[], last_seq=-1, error="malformed spool request")
            return query.reply(query.key_expr, encode(reply))
        # under the lock only where the records are: the control loop appends every telemetry batch under it
        # and must not wait behind the disk reads and decoding of a backend catching up after an outage
        with self._spool_lock:
            current = self.spool if self.spool is not None and request.session_id == self.spool.session_id else None
            where = current.locate(request.from_seq, request.max_batches, request.from_event_seq) if current else None
        if where is None:
            if not Spool.exists(self.spool_dir, request.session_id):
                return  # another device's runtime holds it: stay silent, it answers
            spool = Spool(self.spool_dir, request.session_id)  # an earlier session: nothing appends to it
            try:
                where = spool.locate(request.from_seq, request.max_batches, request.from_event_seq)
            finally:
                spool.close()
        batches, events = where.read()
        reply = SpoolReply(session_id=where.session_id, batches=batches, last_seq=where.last_seq, events=events,
                           last_event_seq=where.last_event_seq)
        query.reply(query.key_expr, encode(reply))

    # --- loop --------------------------------------------------------------------------------------

    def start(self) -> None:
        gc.collect()
        gc.freeze()  # the loop allocates little; freezing the start-up heap keeps GC pauses short
        self._thread.start()

    def close(self) -> None:
        self._stopping.set()
        self._thread.join(timeout=2.0)
        with self._work:
            if self.state in ("running", "paused"):
                self._end_session("stopped", "runtime shut down", kind="stopped")
        self._token.undeclare()

    def _run(self) -> None:
        while not self._stopping.is_set():
            try:
                item = self.inbox.get(timeout=0.05)
            except queue.Empty:
                with self._work:
                    self._check_timeouts()
                continue
            with self._work:
                self._process(*item)
                with self._queued_lock:
                    self._queued -= 1
                self._check_timeouts()
            del item  # a query is finalised (its asker's get ends) once the last reference to it is gone

    def _process(self, kind: str, a, b) -> None:
        """Run one item (the caller holds ``_work``)."""
        try:
            if kind == "sample":
                self._on_sample(a, b)
            elif kind == "alive":
                self._on_alive_change(a)
            elif kind == "backend":
                self._on_backend_change(a, b)
            elif kind == "control":
                self._answer_control(a, b)
        except Exception:  # a bug must not kill the loop: fault the session and carry on
            log.exception("runtime loop error")
            if self.state in ("running", "paused"):
                self._fault("internal error in the runtime loop; see the runtime log")
            elif self.state == "calibrating":
                self._end_calibration("the calibration failed: internal error in the runtime; see its log")

    def _on_sample(self, key: str, payload: bytes) -> None:
        message = self.drops.decode(key, payload, (DeviceState, EmgBlock, ReferenceState))
        if message is None:
            return
        if isinstance(message, DeviceState):
            self.last_state, self.last_state_wall = message, time.monotonic()
            if message.status != self.device_status:
                log.info("device %s status %s %s", self.device_id, message.status, message.reason)
            self.device_status = message.status
            if self.loop is not None and self.state in ("running", "paused"):
                result = self.loop.on_state(message)
                for event in result.events:
                    self._publish_event(event)
                if result.command is not None:
                    self._command_pub.put(encode(result.command))
                if result.batch is not None:
                    self._publish_batch(result.batch)
                if result.fault:
                    self._fault(result.fault, kind="watchdog" if "watchdog" in result.fault else "safety_stop")
        elif self.calibration is not None:
            if isinstance(message, EmgBlock):
                self._calibrate_with(message)
        elif self.loop is not None:
            if isinstance(message, EmgBlock):
                self.loop.on_emg(message)
            else:
                self.loop.on_reference(message)

    def _on_alive_change(self, alive: bool) -> None:
        self.device_online = alive
        log.info("device %s %s", self.device_id, "online" if alive else "lost")
        if not alive and self.state in ("running", "paused"):
            self._fault(f"device {self.device_id} disappeared from the bus", kind="device_lost")

    def _on_backend_change(self, alive: bool, key: str) -> None:
        had = bool(self.backends)
        (self.backends.add if alive else self.backends.discard)(key)
        if self.loop is None or self.state not in ("running", "paused") or had == bool(self.backends):
            return
        if self.backends:
            self.backend_lost_at = None
            self._publish_event(self.loop.event("backend_found", "the backend is back on the bus; the gap in its "
                                                "record is filled from this runtime's spool"))
            return
        self.backend_lost_at = time.monotonic()
        if self.loop.supervision == "local":
            then = "the session goes on under the local therapist's supervision"
        else:
            then = f"the remote-supervised session pauses in {BACKEND_GRACE_S:.0f} s unless it comes back"
        log.warning("backend lost during session %s", self.loop.session_id)
        self._publish_event(self.loop.event("backend_lost", f"no backend on the bus: {then}",
                                            {"supervision": self.loop.supervision}))

    def _check_timeouts(self) -> None:
        if self.state == "running" and time.monotonic() - self.last_state_wall > STATE_TIMEOUT_S:
            self._fault(f"no state from device {self.device_id} for {STATE_TIMEOUT_S:.0f} s", kind="device_lost")
        if (self.state == "running" and self.loop.supervision == "remote" and self.backend_lost_at is not None
                and time.monotonic() - self.backend_lost_at >= BACKEND_GRACE_S):
            self.backend_lost_at = None
            self._pause(f"session paused: no backend for {BACKEND_GRACE_S:.0f} s and the session is supervised "
                        f"remotely; a therapist resumes it once the dashboard is back", {"by": "backend_loss"})
        if self.state == "calibrating" and time.monotonic() > self.calibration_deadline:
            self._end_calibration(f"the calibration got no sEMG from device {self.device_id} for its trial; "
                                  f"is the device streaming?")

    # --- control requests --------------------------------------------------------------------------

    def _answer_control(self, query: zenoh.Query, payload: bytes) -> None:
        request = self.drops.decode(str(query.key_expr), payload, RuntimeRequest)
        if request is None:
            reply = RuntimeReply(ok=False, op="", status=self.status(), code="bad_request",
                                 error="malformed control request: expected a RuntimeRequest message")
        else:
            try:
                self._handle(request)
                reply = RuntimeReply(ok=True, op=request.op, status=self.status())
            except RuntimeError_ as exc:
                reply = RuntimeReply(ok=False, op=request.op, status=self.status(), code=exc.code, error=str(exc))
            except Exception:  # a bug in handling a request: refused and logged; the session goes on
                log.exception("control request %s failed", request.op)
                reply = RuntimeReply(ok=False, op=request.op, status=self.status(), code="internal_error",
                                     error=f"the runtime failed on {request.op}; see its log")
        query.reply(query.key_expr, encode(reply))

    def _handle(self, request: RuntimeRequest) -> None:
        op = request.op
        if op == "status":
            return
        if op == "estop":
            return self._estop(request.reason or "E-stop")
        if self.state == "calibrating":
            if op == "stop":
                return self._end_calibration(request.reason or "calibration stopped on request", kind="stopped")
            raise RuntimeError_("busy", f"device {self.device_id} is calibrating ({self.calibration.calibration_id})")
        if op == "start":
            return self._start(request)
        if op == "calibrate":
            return self._calibrate(request)
        if op == "reset":
            if self.state in ("running", "paused"):
                raise RuntimeError_("busy", "a session is running; stop it before resetting")
            reply = self._device_control("reset", request.reason or "reset by runtime request")
            if not reply.ok:
                raise RuntimeError_("device_refused", reply.error)
            self.state, self.fault = "idle", ""
            self.device_status = reply.status  # before the next (decimated) idle state says so
            return
        if self.loop is None or self.state not in ("running", "paused"):
            raise RuntimeError_("not_running", f"no session is running on {self.device_id}")
        if request.session_id and request.session_id != self.loop.session_id:
            raise RuntimeError_("wrong_session", f"session {request.session_id} is not the one running "
                                                 f"({self.loop.session_id})")
        if op == "stop":
            self._end_session("stopped", request.reason or "stopped on request", kind="stopped")
        elif op == "pause":
            self._pause("session paused")
        elif op == "resume":
            self.loop.paused, self.state = False, "running"
            self.backend_lost_at = None
            self._publish_event(self.loop.event("resumed", "session resumed"))
        elif op == "set_mode":
            if request.mode is None:
                raise RuntimeError_("bad_request", "set_mode needs a mode")
            self._publish_event(self.loop.set_mode(request.mode))
        elif op == "set_params":
            try:
                self._publish_event(self.loop.set_params(request.params))
            except ValueError as exc:
                raise RuntimeError_("invalid_params", str(exc)) from None

    def _pause(self, message: str, data: dict | None = None) -> None:
        self.loop.paused, self.state = True, "paused"
        self._publish_event(self.loop.event("paused", message, data))

    def _stopped_error(self, status: str) -> RuntimeError_:
        return RuntimeError_("device_stopped", f"device {self.device_id} is in {status.replace('_', ' ')}"
                                               f"; reset it before starting a session")

    def _calibrate(self, request: RuntimeRequest) -> None:
        if self.state in ("running", "paused"):
            raise RuntimeError_("busy", f"device {self.device_id} is busy with session {self.loop.session_id}")
        try:
            keys.check_id(request.session_id)
            calibration = MvcCalibration(request.session_id, self._device_info(), request.duration_s)
        except ValueError as exc:
            raise RuntimeError_("bad_request", str(exc)) from None
        self.calibration, self.state, self.fault = calibration, "calibrating", ""
        self.calibration_deadline = time.monotonic() + request.duration_s + STATE_TIMEOUT_S + 1.0
        self._publish_event(calibration.event(
            "calibrating", f"MVC trial of {request.duration_s:g} s on {', '.join(calibration.info.emg_channels)}: "
                           f"contract as hard as you can", {"duration_s": request.duration_s}))

    def _calibrate_with(self, block: EmgBlock) -> None:
        calibration = self.calibration
        batch = calibration.on_emg(block)
        if batch is not None:
            batch = msgspec.structs.replace(batch, wall_time=time.time())
            self.z.put(keys.session_telemetry(batch.session_id), encode(batch))
        if not calibration.done:
            return
        try:
            self.mvc = calibration.result()
        except ValueError as exc:
            return self._end_calibration(f"the calibration failed: {exc}; ask the patient to contract and retry")
        mvc = dict(zip(calibration.info.emg_channels, self.mvc))
        self._publish_event(calibration.event(
            "calibrated", "MVC: " + ", ".join(f"{name} {value:.3g} mV" for name, value in mvc.items()),
            {"mvc": self.mvc, "channels": list(calibration.info.emg_channels)}))
        self.calibration, self.state = None, "idle"

    def _end_calibration(self, reason: str, kind: str = "faulted") -> None:
        """End the trial without a result: back to idle (nothing was commanded, the device stays inactive)."""
        self._publish_event(self.calibration.event(kind, reason))
        self.calibration, self.state = None, "idle"
        self.fault = reason if kind == "faulted" else ""

    def _start(self, request: RuntimeRequest) -> None:
        if self.state in ("running", "paused"):
            raise RuntimeError_("busy", f"device {self.device_id} is busy with session {self.loop.session_id}")
        try:
            keys.check_id(request.session_id)
        except ValueError as exc:
            raise RuntimeError_("bad_request", str(exc)) from None
        info = self._device_info()
        try:
            loop = SessionLoop(request.session_id, request.controller, request.params, info, request.patient,
                               supervision=request.supervision)
        except (KeyError, ValueError) as exc:
            raise RuntimeError_("invalid_params", str(exc).strip("'\"")) from None
        if self.device_status in ("protective_stop", "estop"):
            raise self._stopped_error(self.device_status)
        # the session is live before the device is activated: the states, sEMG and reference that follow the
        # activation are all taken in, and the first ones are answered at once (the watchdog runs from then)
        previous = self.loop
        self.loop, self.state, self.fault = loop, "running", ""
        self.last_state_wall = time.monotonic()
        reply = self._device_control("activate", f"session {request.session_id}", request.session_id)
        if not reply.ok:  # e.g. a stop latched since the last state this (possibly idle) runtime decoded
            self.loop, self.state = previous, "idle"
            raise self._stopped_error(reply.status) if reply.status in ("protective_stop", "estop") \
                else RuntimeError_("device_stopped", reply.error)
        with self._spool_lock:
            if self.spool is not None:
                self.spool.close()
            self.spool = Spool(self.spool_dir, request.session_id)
        self.backend_lost_at = None  # the policy acts on a loss during the session, not on a tool's session
        self._publish_event(loop.event("started", f"session started: {request.controller} on {self.device_id}",
                                       {"params": request.params, "device": info.kind,
                                        "supervision": request.supervision,
                                        # the sEMG normalisation, and whether it is the patient's own
                                        "mvc": [float(v) for v in loop.conditioner.mvc],
                                        "mvc_from": "patient" if request.patient.get("mvc") else "device"}))

    def _stop_command(self) -> bytes:
        """An out-of-band protective-stop command: obeyed by the device whatever its seq."""
        return encode(Command(device_id=self.device_id, seq=-1, state_seq=-1, protective_stop=True,
                              session_id=self.loop.session_id if self.loop else ""))

    def _estop(self, reason: str) -> None:
        self._command_pub.put(self._stop_command())
        self._device_control("estop", reason)
        if self.state == "calibrating":
            self._end_calibration(f"E-stop: {reason}")
        if self.state in ("running", "paused"):
            self._end_session("faulted", f"E-stop: {reason}", kind="estop")

    def _fault(self, reason: str, kind: str = "safety_stop") -> None:
        self._command_pub.put(self._stop_command())
        log.warning("session faulted: %s", reason)
        self._end_session("faulted", reason, kind=kind)

    def _end_session(self, state: str, reason: str, kind: str) -> None:
        loop = self.loop
        if loop is None:
            return
        if state == "stopped":
            seq = self.last_state.seq if self.last_state else -1
            self._command_pub.put(encode(loop.stop_command(seq)))
            self._device_control("deactivate", reason)
        batch = loop.flush()
        if batch is not None:
            self._publish_batch(batch)
        if kind != state:
            self._publish_event(loop.event(kind, reason))
        self._publish_event(loop.event(state, reason, {"last_seq": loop.telemetry_seq}))
        self.state = "idle" if state == "stopped" else "faulted"
        self.fault = reason if state == "faulted" else ""

    # --- bus helpers -------------------------------------------------------------------------------

    def _device_info(self) -> DeviceInfo:
        for reply in self.z.get(keys.device_info(self.device_id), payload=encode(InfoRequest()),
                                timeout=DEVICE_QUERY_TIMEOUT_S):
            if reply.ok is not None:
                info = self.drops.decode(keys.device_info(self.device_id), reply.ok.payload.to_bytes(), DeviceInfo)
                if info is not None:
                    return info
        raise RuntimeError_("device_offline", f"device {self.device_id} did not answer its info query; "
                                              f"is its device node running?")

    def _device_control(self, op: str, reason: str, session_id: str = "") -> DeviceControlReply:
        key = keys.device_control(self.device_id)
        for reply in self.z.get(key, payload=encode(DeviceControlRequest(op=op, reason=reason, session_id=session_id)),
                                timeout=DEVICE_QUERY_TIMEOUT_S):
            if reply.ok is not None:
                answer = self.drops.decode(key, reply.ok.payload.to_bytes(), DeviceControlReply)
                if answer is not None:
                    return answer
        return DeviceControlReply(ok=False, op=op, status="", error=f"device {self.device_id} did not answer {op}")

    def _publish_batch(self, batch: TelemetryBatch) -> None:
        # stamped now, with the batch's last sample just in: what relates its device times to wall time (the
        # dashboard's end-to-end latency; across machines that figure includes the clocks' offset)
        batch = msgspec.structs.replace(batch, wall_time=time.time())
        with self._spool_lock:
            if self.spool is not None:
                self.spool.append(batch)
        self.z.put(keys.session_telemetry(batch.session_id), encode(batch))

    def _publish_event(self, event: SessionEvent) -> None:
        log.info("event %s: %s", event.kind, event.message)
        with self._spool_lock:
            if self.spool is not None and self.loop is not None and event.session_id == self.spool.session_id:
                self.spool.append_event(event)
        self.z.put(keys.session_events(event.session_id), encode(event))

    def status(self) -> RuntimeStatus:
        loop = self.loop
        return RuntimeStatus(
            device_id=self.device_id, state=self.state, session_id=loop.session_id if loop else "",
            controller=loop.binding.name if loop else "", params=loop.user_params if loop else {},
            forced_mode=loop.forced_mode if loop else "auto", mode=loop.mode if loop else "",
            device_status=self.device_status, device_online=self.device_online,
            telemetry_seq=loop.telemetry_seq if loop else -1, states_missed=loop.states_missed if loop else 0,
            fault=self.fault, supervision=loop.supervision if loop else "remote", backend_online=bool(self.backends),
            rate_limited=loop.supervisor.rate_limited if loop else 0,
            saturated=loop.supervisor.saturations if loop else 0, mvc=self.mvc,
        )
