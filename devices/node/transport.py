"""Wiring a :class:`DeviceNode` to a Zenoh session: publishers, the command subscriber, the ``info`` and
``device_control`` queryables and the liveliness token. Keys come from ``devices.protocol.keys``.

State and reference are published as ``devices.protocol.bus.publisher_qos`` says: ``express`` (no batching) with priority DATA_HIGH and
congestion control DROP (a slow subscriber never stalls the device clock); EMG blocks the same at DATA.
Zenoh swallows exceptions raised in callbacks, so every callback catches, counts (``errors``) and logs.
"""

from __future__ import annotations

import logging
from collections import Counter

import zenoh

from devices.node.node import DeviceNode
from devices.protocol import keys
from devices.protocol.bus import publisher_qos

log = logging.getLogger("devices.node.transport")


class ZenohTransport:
    def __init__(self, session: zenoh.Session, node: DeviceNode):
        self.session = session
        self.node = node
        self.errors: Counter[str] = Counter()
        self._publishers = {
            node.key_state: session.declare_publisher(node.key_state, **publisher_qos("state")),
            node.key_reference: session.declare_publisher(node.key_reference, **publisher_qos("state")),
            node.key_emg: session.declare_publisher(node.key_emg, **publisher_qos("emg")),
        }
        node.set_publisher(self.publish)
        self._subscriber = session.declare_subscriber(node.key_command, self._on_command)
        self._queryables = [
            session.declare_queryable(node.key_info, self._on_info),
            session.declare_queryable(node.key_control, self._on_control),
        ]
        self._token = session.liveliness().declare_token(keys.device_alive(node.device_id))
        self._closed = False

    def publish(self, key: str, payload: bytes) -> None:
        self._publishers[key].put(payload)

    def _on_command(self, sample: zenoh.Sample) -> None:
        try:
            self.node.on_command(sample.payload.to_bytes())
        except Exception:
            self.errors["command_callback"] += 1
            log.exception("command callback failed")

    def _on_info(self, query: zenoh.Query) -> None:
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            query.reply(self.node.key_info, self.node.handle_info(payload))
        except Exception:
            self.errors["info_callback"] += 1
            log.exception("info query failed")

    def _on_control(self, query: zenoh.Query) -> None:
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            query.reply(self.node.key_control, self.node.handle_control(payload))
        except Exception:
            self.errors["control_callback"] += 1
            log.exception("control query failed")

    def close(self) -> None:
        """Undeclare everything (the session itself is closed by its owner)."""
        if self._closed:
            return
        self._closed = True
        self.node.set_publisher(lambda key, payload: None)
        for entity in (self._token, self._subscriber, *self._queryables, *self._publishers.values()):
            try:
                entity.undeclare()
            except Exception:
                log.exception("undeclare failed")

