"""The MVC calibration step with real processes: device and runtime over a real bus router."""

from __future__ import annotations

import time

import pytest

from devices.protocol import RuntimeRequest, TelemetryBatch, decode, encode, keys
from tests.controllers.runtime.bus_rig import PATIENT, Rig, RigBus

pytestmark = pytest.mark.bus


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    bus = RigBus(tmp_path_factory.mktemp("calibration-bus"))
    rig = Rig(bus, "pvsed-cal")
    try:
        rig.wait_ready()
        yield rig
    finally:
        rig.close()
        bus.close()


def test_an_mvc_trial_streams_live_envelopes_and_gives_every_channel_its_mvc(rig: Rig):
    batches: list[TelemetryBatch] = []
    key = keys.session_telemetry("mvc-1")
    listener = rig.z.declare_subscriber(key, lambda s: batches.append(decode(key, s.payload.to_bytes())))
    events = []
    events_key = keys.session_events("mvc-1")
    event_listener = rig.z.declare_subscriber(events_key,
                                              lambda s: events.append(decode(events_key, s.payload.to_bytes())))
    try:
        reply = rig.runtime_query(encode(RuntimeRequest(op="calibrate", session_id="mvc-1", duration_s=3.0)))
        assert reply.ok and reply.status.state == "calibrating", reply
        busy = rig.runtime_query(encode(RuntimeRequest(op="start", session_id="s-1", controller="tpi",
                                                       patient=PATIENT)))
        assert not busy.ok and busy.code == "busy" and "calibrating" in busy.error
        deadline = time.monotonic() + 8.0
        while time.monotonic() < deadline and rig.status().state == "calibrating":
            time.sleep(0.1)
        status = rig.status()
    finally:
        listener.undeclare()
        event_listener.undeclare()
    assert status.state == "idle", status
    channels = rig.info.emg_channels
    assert len(status.mvc) == len(channels) and all(v > 0 for v in status.mvc)
    kinds = [e.kind for e in events]
    assert kinds == ["calibrating", "calibrated"], kinds
    assert events[-1].data["mvc"] == status.mvc and events[-1].data["channels"] == channels
    # the clinician watched the effort: ~50 envelope rows a second, one column per channel, in order
    rows = sum(len(b.t) for b in batches)
    assert 140 <= rows <= 160, rows
    assert [b.seq for b in batches] == list(range(len(batches)))
    assert set(batches[0].series) == {f"mvc_envelope_{c}" for c in channels}
    # the device was never activated by the trial
    with rig.watch.lock:
        assert rig.watch.statuses <= {"inactive"}, rig.watch.statuses
    # and the calibration is what the next session normalises with
    started = rig.runtime_query(encode(RuntimeRequest(op="start", session_id="s-2", controller="tpi",
                                                      patient={**PATIENT, "mvc": status.mvc})), timeout=5.0)
    assert started.ok and started.status.state == "running", started
    stopped = rig.runtime_query(encode(RuntimeRequest(op="stop", session_id="s-2")), timeout=5.0)
    assert stopped.ok and stopped.status.state == "idle"


def test_a_calibration_can_be_stopped_and_bad_requests_are_refused(rig: Rig):
    refused = rig.runtime_query(encode(RuntimeRequest(op="calibrate", session_id="bad/id")))
    assert not refused.ok and refused.code == "bad_request"
    started = rig.runtime_query(encode(RuntimeRequest(op="calibrate", session_id="mvc-2", duration_s=30.0)))
    assert started.ok and started.status.state == "calibrating"
    stopped = rig.runtime_query(encode(RuntimeRequest(op="stop", reason="patient tired")))
    assert stopped.ok and stopped.status.state == "idle" and stopped.status.fault == ""
