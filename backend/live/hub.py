"""Fan-out of live telemetry and events from the bus threads to the WebSocket clients of each session.

The bus calls ``publish`` from Zenoh's threads; the hub hands each message to the asyncio loop, which
puts it into every subscriber's bounded queue (a slow browser loses its oldest messages, never blocks the
bus or other viewers). A subscriber may ask for telemetry decimated to a rate (``max_rate_hz``, min/max
pairs that keep peaks): each batch is decimated and encoded once per rate asked for, not per viewer.
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from typing import Any

import msgspec

from backend.sessions.telemetry import decimate_to_rate
from devices.protocol import SessionEvent, TelemetryBatch

QUEUE_SIZE = 200  # ~4 s of telemetry batches per viewer

_json = msgspec.json.Encoder()


def telemetry_message(batch: TelemetryBatch, max_rate_hz: float | None = None) -> dict[str, Any]:
    """``wall_time``: the runtime's unix time of the message's last sample ``t[-1]`` (0: unknown), so that
    the browser can tell each sample's age (``wall_time - (t[-1] - t[i])``) when it draws it."""
    if max_rate_hz is None:
        return {"type": "telemetry", "seq": batch.seq, "t": batch.t, "series": batch.series,
                "wall_time": batch.wall_time}
    t, series = decimate_to_rate(batch.t, batch.series, max_rate_hz)
    wall_time = batch.wall_time
    if wall_time and t and batch.t:  # still the wall time of the message's own last sample
        wall_time -= batch.t[-1] - t[-1]
    return {"type": "telemetry", "seq": batch.seq, "t": t, "series": series, "decimated": len(t) < len(batch.t),
            "wall_time": wall_time}


def event_message(event: SessionEvent) -> dict[str, Any]:
    return {"type": "event", "seq": event.seq, "t": event.t, "kind": event.kind, "message": event.message,
            "data": event.data}


class LiveHub:
    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        # session → {queue: the rate its telemetry is decimated to (None: every sample)}
        self.subscribers: dict[str, dict[asyncio.Queue[bytes], float | None]] = defaultdict(dict)
        self.dropped = 0

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop

    def subscribe(self, session_id: str, max_rate_hz: float | None = None) -> asyncio.Queue[bytes]:
        queue: asyncio.Queue[bytes] = asyncio.Queue(QUEUE_SIZE)
        self.subscribers[session_id][queue] = max_rate_hz
        return queue

    def unsubscribe(self, session_id: str, queue: asyncio.Queue[bytes]) -> None:
        self.subscribers[session_id].pop(queue, None)
        if not self.subscribers[session_id]:
            del self.subscribers[session_id]

    def publish_batch(self, batch: TelemetryBatch) -> None:
        subscribers = self.subscribers.get(batch.session_id)
        if not subscribers:
            return
        for rate in set(subscribers.values()):
            self.publish(batch.session_id, telemetry_message(batch, rate), rate=rate)

    def publish_event(self, event: SessionEvent) -> None:
        self.publish(event.session_id, event_message(event))

    def publish_status(self, session_id: str, status: str) -> None:
        """Sent once the recorder has the session's end in the database (a reload then shows it too)."""
        self.publish(session_id, {"type": "status", "status": status})

    def publish(self, session_id: str, message: dict[str, Any], *, rate: float | None | bool = True) -> None:
        """Thread-safe: callable from any thread. ``rate``: only to the subscribers at that telemetry rate
        (True: to every subscriber)."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        payload = _json.encode(message)
        loop.call_soon_threadsafe(self._fanout, session_id, payload, rate)

    def _fanout(self, session_id: str, payload: bytes, rate: float | None | bool = True) -> None:
        for queue, subscribed_rate in list(self.subscribers.get(session_id, {}).items()):
            if rate is not True and subscribed_rate != rate:
                continue
            if queue.full():
                queue.get_nowait()
                self.dropped += 1
            queue.put_nowait(payload)
