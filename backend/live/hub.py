"""Fan-out of live telemetry and events from the bus threads to the WebSocket clients of each session.

The bus calls ``publish`` from Zenoh's threads; the hub hands each message to the asyncio loop, which
puts it into every subscriber's bounded queue (a slow browser loses its oldest messages, never blocks the
bus or other viewers).
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from typing import Any

import msgspec

from devices.protocol import SessionEvent, TelemetryBatch

QUEUE_SIZE = 200  # ~4 s of telemetry batches per viewer

_json = msgspec.json.Encoder()


def telemetry_message(batch: TelemetryBatch) -> dict[str, Any]:
    return {"type": "telemetry", "seq": batch.seq, "t": batch.t, "series": batch.series}


def event_message(event: SessionEvent) -> dict[str, Any]:
    return {"type": "event", "seq": event.seq, "t": event.t, "kind": event.kind, "message": event.message,
            "data": event.data}


class LiveHub:
    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        self.subscribers: dict[str, set[asyncio.Queue[bytes]]] = defaultdict(set)
        self.dropped = 0

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop

    def subscribe(self, session_id: str) -> asyncio.Queue[bytes]:
        queue: asyncio.Queue[bytes] = asyncio.Queue(QUEUE_SIZE)
        self.subscribers[session_id].add(queue)
        return queue

    def unsubscribe(self, session_id: str, queue: asyncio.Queue[bytes]) -> None:
        self.subscribers[session_id].discard(queue)
        if not self.subscribers[session_id]:
            del self.subscribers[session_id]

    def publish_batch(self, batch: TelemetryBatch) -> None:
        if batch.session_id in self.subscribers:
            self.publish(batch.session_id, telemetry_message(batch))

    def publish_event(self, event: SessionEvent) -> None:
        self.publish(event.session_id, event_message(event))

    def publish_status(self, session_id: str, status: str) -> None:
        """Sent once the recorder has the session's end in the database (a reload then shows it too)."""
        self.publish(session_id, {"type": "status", "status": status})

    def publish(self, session_id: str, message: dict[str, Any]) -> None:
        """Thread-safe: callable from any thread."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        payload = _json.encode(message)
        loop.call_soon_threadsafe(self._fanout, session_id, payload)

    def _fanout(self, session_id: str, payload: bytes) -> None:
        for queue in self.subscribers.get(session_id, ()):
            if queue.full():
                queue.get_nowait()
                self.dropped += 1
            queue.put_nowait(payload)
