"""A backend catching up after an outage reads the runtime's spool while the session runs on: the runtime
locates the records under the lock its telemetry appends share and reads and decodes them outside it, so
the control loop never waits behind a catch-up read (a wait of 40 ms trips the device's watchdog)."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import pytest

from controllers.runtime import spool as spool_module
from controllers.runtime.node import RuntimeNode
from controllers.runtime.spool import Spool
from devices.protocol import SessionEvent, SpoolReply, SpoolRequest, TelemetryBatch, decode, encode, keys
from devices.protocol.bus import open_session


def _batch(seq: int) -> TelemetryBatch:
    return TelemetryBatch(session_id="7", seq=seq, t=[seq * 0.02], series={"q_0": [float(seq)]})


def _event(seq: int) -> SessionEvent:
    return SessionEvent(session_id="7", seq=seq, t=seq * 1.0, wall_time=0.0, kind="info", message=f"event {seq}")


class _Query:
    """The part of a zenoh.Query the runtime's spool queryable uses (a test double: the reply is kept)."""

    def __init__(self, request: SpoolRequest):
        self.key_expr = keys.session_spool(request.session_id)
        self.payload = SimpleNamespace(to_bytes=lambda: encode(request))
        self.replies: list[bytes] = []

    def reply(self, key_expr, payload: bytes) -> None:
        self.replies.append(payload)


@pytest.fixture
def runtime(tmp_path):
    session = open_session("peer")
    node = RuntimeNode(session, "pvsed-9", tmp_path)
    node.spool = Spool(node.spool_dir, "7")
    for seq in range(50):
        node.spool.append(_batch(seq))
    for seq in range(3):
        node.spool.append_event(_event(seq))
    yield node
    node.spool.close()
    session.close()


def test_a_catch_up_read_does_not_hold_the_lock_the_telemetry_appends_take(runtime, monkeypatch):
    reading, release = threading.Event(), threading.Event()
    read_records = spool_module.read_records

    def slow_disk(path, key, offsets):  # the read of a long outage on a busy machine, held until released
        reading.set()
        assert release.wait(10)
        return read_records(path, key, offsets)

    monkeypatch.setattr(spool_module, "read_records", slow_disk)
    query = _Query(SpoolRequest(session_id="7", from_seq=10, max_batches=30, from_event_seq=1))
    reader = threading.Thread(target=runtime._on_spool_query, args=(query,))
    reader.start()
    try:
        assert reading.wait(10), "the query never reached the spool read"
        # the control loop's next telemetry batch goes in while the read is still under way
        assert runtime._spool_lock.acquire(timeout=2), "a catch-up read held the spool lock"
        try:
            runtime.spool.append(_batch(50))
        finally:
            runtime._spool_lock.release()
    finally:
        release.set()
        reader.join(10)
    reply = decode(query.key_expr, query.replies[0])
    assert isinstance(reply, SpoolReply) and reply.error == ""
    assert [b.seq for b in reply.batches] == list(range(10, 40))
    assert reply.batches[0] == _batch(10)
    assert [e.seq for e in reply.events] == [1, 2] and reply.last_event_seq == 2
    assert reply.last_seq == 49  # as located: the batch appended during the read comes with the next query


def test_an_earlier_session_is_read_from_its_files_and_another_runtimes_is_left_alone(runtime):
    earlier = Spool(runtime.spool_dir, "3")
    earlier.append(TelemetryBatch(session_id="3", seq=0, t=[0.0], series={"q_0": [1.0]}))
    earlier.close()
    query = _Query(SpoolRequest(session_id="3", from_seq=0, max_batches=10))
    runtime._on_spool_query(query)
    reply = decode(query.key_expr, query.replies[0])
    assert [b.seq for b in reply.batches] == [0] and reply.events == [] and reply.last_seq == 0
    unknown = _Query(SpoolRequest(session_id="99", from_seq=0, max_batches=10))
    runtime._on_spool_query(unknown)
    assert unknown.replies == []  # another device's runtime spooled it: that one answers
