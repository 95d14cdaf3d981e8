"""The suite's side of the bus: one Zenoh session that watches one device and drives it.

``Probe`` records every DeviceState, ReferenceState and EmgBlock the device publishes (with the wall
time of receipt, ``time.perf_counter()`` s), answers its queries and sends commands. Its *responder*
plays a minimal runtime: while enabled it answers every ``active`` state with one command (the next
seq, ``state_seq`` = that state's seq, safe set-points), from the Zenoh callback thread so the answer
leaves within the same period. Keys come from ``devices.protocol.keys``; messages go through the codec.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import zenoh

from devices.protocol import keys
from devices.protocol.codec import DecodeError, decode, encode
from devices.protocol.messages import (
    Command,
    DeviceControlReply,
    DeviceControlRequest,
    DeviceInfo,
    DeviceState,
    EmgBlock,
    InfoRequest,
    ReferenceState,
)

Timed = tuple[float, object]  # (wall time of receipt s, message)
PayloadBuilder = Callable[[int, int], bytes]  # (seq, state_seq) -> command payload


@dataclass(frozen=True)
class Sent:
    """A command the probe put on the bus: its seq, the state seq it answers, wall time sent (s)."""

    seq: int
    state_seq: int
    wall: float


class Probe:
    def __init__(self, session: zenoh.Session, device_id: str, reply_timeout_s: float = 2.0):
        keys.check_id(device_id)
        self.session = session
        self.device_id = device_id
        self.reply_timeout_s = reply_timeout_s
        self.key_state = keys.device_state(device_id)
        self.key_reference = keys.device_reference(device_id)
        self.key_emg = keys.device_emg(device_id)
        self.key_command = keys.device_command(device_id)
        self.key_control = keys.device_control(device_id)
        self.key_info = keys.device_info(device_id)
        self.key_alive = keys.device_alive(device_id)

        self.states: list[tuple[float, DeviceState]] = []
        self.references: list[tuple[float, ReferenceState]] = []
        self.emg: list[tuple[float, EmgBlock]] = []
        self.drops: Counter[str] = Counter()  # "<topic>:<reason>" of undecodable or foreign publications
        self.callback_errors = 0
        self.sent: list[Sent] = []
        self.safe_fields: dict[str, list[float]] = {}  # set-points of a harmless command (from the info)

        self._cond = threading.Condition()
        self._next_seq = 1
        self._responding = False
        self.responding_log: list[tuple[float, bool]] = []  # (wall s, responder on) at every switch
        self._final: PayloadBuilder | None = None
        self._final_sent: Sent | None = None

        # BLOCK: a crafted payload must reach the device, never be dropped on our side
        self._publisher = session.declare_publisher(self.key_command, express=True,
                                                    congestion_control=zenoh.CongestionControl.BLOCK,
                                                    priority=zenoh.Priority.DATA_HIGH)
        self._subscribers = [
            session.declare_subscriber(self.key_state, self._on_state),
            session.declare_subscriber(self.key_reference, self._on_reference),
            session.declare_subscriber(self.key_emg, self._on_emg),
        ]

    # --- stream intake (zenoh threads) ---------------------------------------------------------------

    def _decode(self, topic: str, sample: zenoh.Sample, kind: type):
        try:
            message = decode(str(sample.key_expr), sample.payload.to_bytes())
        except DecodeError as exc:
            self.drops[f"{topic}:{exc.reason}"] += 1
            return None
        if not isinstance(message, kind):
            self.drops[f"{topic}:unexpected_type"] += 1
            return None
        if message.device_id != self.device_id:
            self.drops[f"{topic}:wrong_device_id"] += 1
            return None
        return message

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            wall = time.perf_counter()
            state = self._decode("state", sample, DeviceState)
            if state is None:
                return
            with self._cond:
                self.states.append((wall, state))
                if state.status == "active" and (self._responding or self._final is not None):
                    self._answer_locked(state)
                self._cond.notify_all()
        except Exception:  # zenoh swallows callback exceptions: count them instead
            self.callback_errors += 1

    def _answer_locked(self, state: DeviceState) -> None:
        seq = self._next_seq
        self._next_seq += 1
        final = self._final
        if final is not None:
            payload = final(seq, state.seq)
            self._final = None
            self._switch_locked(False)
        else:
            payload = self.command(seq, state.seq)
        self._publisher.put(payload)
        sent = Sent(seq, state.seq, time.perf_counter())
        self.sent.append(sent)
        if final is not None:
            self._final_sent = sent

    def _on_reference(self, sample: zenoh.Sample) -> None:
        try:
            wall = time.perf_counter()
            message = self._decode("reference", sample, ReferenceState)
            if message is not None:
                with self._cond:
                    self.references.append((wall, message))
        except Exception:
            self.callback_errors += 1

    def _on_emg(self, sample: zenoh.Sample) -> None:
        try:
            wall = time.perf_counter()
            message = self._decode("emg", sample, EmgBlock)
            if message is not None:
                with self._cond:
                    self.emg.append((wall, message))
        except Exception:
            self.callback_errors += 1

    # --- reading what was recorded ----------------------------------------------------------------------

    def mark(self) -> int:
        """Index of the next state to arrive (pass it as ``since`` to look only at later states)."""
        with self._cond:
            return len(self.states)

    def states_since(self, since: int = 0) -> list[tuple[float, DeviceState]]:
        with self._cond:
            return self.states[since:]

    def latest(self) -> DeviceState | None:
        with self._cond:
            return self.states[-1][1] if self.states else None

    def wait_state(self, predicate: Callable[[DeviceState], bool], timeout: float,
                   since: int | None = None) -> tuple[int, float, DeviceState] | None:
        """The first state from index ``since`` on (default: from now) that satisfies ``predicate``."""
        deadline = time.monotonic() + timeout
        with self._cond:
            index = len(self.states) if since is None else since
            while True:
                while index < len(self.states):
                    wall, state = self.states[index]
                    if predicate(state):
                        return index, wall, state
                    index += 1
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def wait_status(self, status: str, timeout: float, since: int | None = None):
        return self.wait_state(lambda s: s.status == status, timeout, since)

    def wait_periods(self, n: int, timeout: float) -> int:
        """Wait until ``n`` more states have arrived (or ``timeout`` s); return how many did."""
        with self._cond:
            start = len(self.states)
            self._cond.wait_for(lambda: len(self.states) >= start + n, timeout)
            return len(self.states) - start

    # --- queries ----------------------------------------------------------------------------------------

    def query(self, key: str, payload: bytes | None, timeout: float | None = None):
        """(decoded reply, "") or (None, why): no reply, an error reply, or an undecodable one."""
        timeout = self.reply_timeout_s if timeout is None else timeout
        problem = f"no reply within {timeout:g} s"
        for reply in self.session.get(key, payload=payload, timeout=timeout):
            if reply.ok is None:
                problem = f"error reply: {reply.err.payload.to_bytes()[:80]!r}"
                continue
            try:
                return decode(key, reply.ok.payload.to_bytes()), ""
            except DecodeError as exc:
                problem = f"reply does not decode ({exc.reason}: {exc.detail[:80]})"
        return None, problem

    def info(self, timeout: float | None = None) -> tuple[DeviceInfo | None, str]:
        message, problem = self.query(self.key_info, encode(InfoRequest()), timeout)
        if message is not None and not isinstance(message, DeviceInfo):
            return None, f"info query answered a {type(message).__name__}"
        return message, problem

    def control(self, op: str, reason: str = "conformance suite") -> tuple[DeviceControlReply | None, str]:
        return self.control_raw(encode(DeviceControlRequest(op=op, reason=reason)))

    def control_raw(self, payload: bytes | None) -> tuple[DeviceControlReply | None, str]:
        message, problem = self.query(self.key_control, payload)
        if message is not None and not isinstance(message, DeviceControlReply):
            return None, f"control query answered a {type(message).__name__}"
        return message, problem

    def alive(self, timeout: float = 1.0) -> bool:
        replies = self.session.liveliness().get(self.key_alive, timeout=timeout)
        return any(r.ok is not None and str(r.ok.key_expr) == self.key_alive for r in replies)

    # --- commands ---------------------------------------------------------------------------------------

    def take_seq(self) -> int:
        """A fresh command seq (monotonic over the whole run)."""
        with self._cond:
            seq = self._next_seq
            self._next_seq += 1
            return seq

    def raise_seq(self, floor: int) -> None:
        """Make every later command seq at least ``floor``."""
        with self._cond:
            self._next_seq = max(self._next_seq, floor)

    def command(self, seq: int, state_seq: int, **fields) -> bytes:
        """A harmless command (zero torque, minimum stiffness) unless ``fields`` say otherwise."""
        values = {**self.safe_fields, **fields}
        return encode(Command(device_id=self.device_id, seq=seq, state_seq=state_seq, **values))

    def send(self, payload: bytes) -> float:
        """Put raw bytes on the command key; return the wall time (s)."""
        self._publisher.put(payload)
        return time.perf_counter()

    def _switch_locked(self, on: bool) -> None:
        if on != self._responding:
            self.responding_log.append((time.perf_counter(), on))
        self._responding = on

    def respond(self, on: bool = True) -> Sent | None:
        """Turn the responder on or off; return the last command it sent (None before any)."""
        with self._cond:
            self._switch_locked(on)
            self._final = None
            return self.sent[-1] if self.sent else None

    def respond_finally(self, build: PayloadBuilder) -> None:
        """Answer the next active state with ``build(seq, state_seq)``, then stop responding."""
        with self._cond:
            self._final_sent = None
            self._final = build
            self._switch_locked(True)

    def responding_at(self, wall: float) -> bool:
        """Whether the responder was on at wall time ``wall`` (s)."""
        with self._cond:
            on = False
            for switched, state in self.responding_log:
                if switched > wall:
                    break
                on = state
            return on

    def device_time_at(self, wall: float, window_s: float = 1.0) -> float | None:
        """Estimate of the device clock (s) at wall time ``wall``: the states received in the ``window_s``
        before it give the offset wall − t of the fastest delivery (the others were delayed on the way)."""
        with self._cond:
            offsets = [w - s.t for w, s in self.states if wall - window_s <= w <= wall]
        return wall - min(offsets) if offsets else None

    def wait_final(self, timeout: float) -> Sent | None:
        """The command ``respond_finally`` sent, once it is out."""
        with self._cond:
            self._cond.wait_for(lambda: self._final_sent is not None, timeout)
            return self._final_sent

    def close(self) -> None:
        with self._cond:
            self._responding, self._final = False, None
        for entity in (*self._subscribers, self._publisher):
            try:
                entity.undeclare()
            except Exception:  # the session may already be closing
                pass
