"""Shared helpers for the device tests."""

from __future__ import annotations

from collections import defaultdict

import pytest

from devices.protocol import keys
from devices.protocol.codec import decode, encode
from devices.protocol.messages import Command


class RecordingBus:
    """Stands in for the transport: decodes and keeps everything the node publishes, by topic."""

    def __init__(self):
        self.messages = defaultdict(list)

    def publish(self, key: str, payload: bytes) -> None:
        topic = keys.parse(key)[2]
        self.messages[topic].append(decode(key, payload))

    @property
    def states(self):
        return self.messages["state"]

    @property
    def references(self):
        return self.messages["reference"]

    @property
    def emg(self):
        return self.messages["emg"]


def command_bytes(device_id: str, seq: int, **fields) -> bytes:
    return encode(Command(device_id=device_id, seq=seq, state_seq=max(seq - 1, 0), **fields))


@pytest.fixture
def bus():
    return RecordingBus()
