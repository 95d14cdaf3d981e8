"""The one codec of the bus: ``encode(message) -> bytes`` and ``decode(key, payload) -> message``.

``decode`` picks the message types a key may carry, validates the payload against them and raises
``DecodeError`` (with the reason) for anything else: random bytes, truncated or foreign messages, a wrong
protocol version, out-of-range values. Loops use ``DropCounter.decode`` which counts and logs the drop and
returns None, so a malformed message is never raised into a control loop.
"""

from __future__ import annotations

import logging
import threading
from collections import Counter
from typing import Any, Union

import msgspec

from devices.protocol import keys
from devices.protocol.messages import (
    Command,
    DeviceControlReply,
    DeviceControlRequest,
    DeviceInfo,
    DeviceState,
    EmgBlock,
    InfoRequest,
    Message,
    ReferenceState,
    RuntimeReply,
    RuntimeRequest,
    SessionEvent,
    SpoolReply,
    SpoolRequest,
    TelemetryBatch,
)

log = logging.getLogger(__name__)

_TOPIC_TYPES: dict[tuple[str, str], Any] = {
    ("device", "info"): Union[DeviceInfo, InfoRequest],
    ("device", "state"): DeviceState,
    ("device", "emg"): EmgBlock,
    ("device", "reference"): ReferenceState,
    ("device", "command"): Command,
    ("device", "control"): Union[DeviceControlRequest, DeviceControlReply],
    ("runtime", "control"): Union[RuntimeRequest, RuntimeReply],
    ("session", "telemetry"): TelemetryBatch,
    ("session", "events"): SessionEvent,
    ("session", "spool"): Union[SpoolRequest, SpoolReply],
}

_DECODERS = {route: msgspec.msgpack.Decoder(kind) for route, kind in _TOPIC_TYPES.items()}
_ENCODER = msgspec.msgpack.Encoder()


class DecodeError(ValueError):
    """A payload that is not a valid message for its key; ``reason`` is a short category for counters."""

    def __init__(self, key: str, reason: str, detail: str):
        super().__init__(f"{key}: {reason}: {detail}")
        self.key = key
        self.reason = reason
        self.detail = detail


def encode(message: Message) -> bytes:
    """Serialise a message to MessagePack bytes."""
    if not isinstance(message, Message):
        raise TypeError(f"not a bus message: {type(message).__name__}")
    return _ENCODER.encode(message)


def _as_bytes(payload: Any) -> bytes:
    if isinstance(payload, (bytes, bytearray, memoryview)):
        return bytes(payload)
    to_bytes = getattr(payload, "to_bytes", None)  # zenoh.ZBytes
    if to_bytes is not None:
        return to_bytes()
    raise TypeError(f"payload of type {type(payload).__name__} is not bytes")


def decode(key: str, payload: Any) -> Message:
    """Decode ``payload`` received on ``key`` into its typed message, or raise ``DecodeError``."""
    key = str(key)
    try:
        scope, _, topic = keys.parse(key)
    except ValueError as exc:
        raise DecodeError(key, "foreign_key", str(exc)) from None
    decoder = _DECODERS.get((scope, topic))
    if decoder is None:
        raise DecodeError(key, "unknown_topic", f"no message type for {scope}/{topic}")
    try:
        data = _as_bytes(payload)
    except TypeError as exc:
        raise DecodeError(key, "not_bytes", str(exc)) from None
    try:
        return decoder.decode(data)
    except msgspec.ValidationError as exc:
        text = str(exc)
        reason = "wrong_version" if "protocol_version" in text else "invalid"
        raise DecodeError(key, reason, text) from None
    except msgspec.DecodeError as exc:
        raise DecodeError(key, "malformed", str(exc)) from None
    except RecursionError:  # arrays or maps nested deeper than the interpreter's limit (in an Any field, or unknown)
        raise DecodeError(key, "malformed", "nested too deeply") from None


class DropCounter:
    """Counts dropped messages by reason; thread-safe (zenoh callbacks run on its own threads)."""

    def __init__(self, name: str = "bus", log_every: int = 100):
        self.name = name
        self.log_every = log_every
        self.counts: Counter[str] = Counter()
        self._lock = threading.Lock()

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def record(self, reason: str, detail: str = "") -> None:
        with self._lock:
            self.counts[reason] += 1
            n = self.counts[reason]
        if n == 1 or n % self.log_every == 0:
            log.warning("%s: dropped message #%d (%s) %s", self.name, n, reason, detail)

    def decode(self, key: str, payload: Any, expected: type | tuple[type, ...] | None = None) -> Message | None:
        """``decode`` that counts and logs instead of raising; optionally checks the message type."""
        try:
            message = decode(key, payload)
        except DecodeError as exc:
            self.record(exc.reason, str(exc))
            return None
        if expected is not None and not isinstance(message, expected):
            self.record("unexpected_type", f"{key}: got {type(message).__name__}")
            return None
        return message

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self.counts)
