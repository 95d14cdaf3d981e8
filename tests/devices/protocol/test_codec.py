"""The bus codec: round trips, and every kind of bad payload refused with a reason, never raised raw."""

from __future__ import annotations

import math
import random

import msgspec
import pytest

from devices import protocol
from devices.protocol import DecodeError, DropCounter, decode, encode, keys
from devices.protocol.messages import (
    Command,
    DeviceInfo,
    DeviceState,
    EmgBlock,
    RuntimeReply,
    RuntimeRequest,
    RuntimeStatus,
    SessionEvent,
    TelemetryBatch,
)

STATE = DeviceState(device_id="pvsed-1", seq=7, t=0.014, status="active", q=[0.3], qd=[0.1], motor_q=[0.31],
                    motor_qd=[0.0], stiffness=[16.95], stiffness_actuator=[0.0], interaction=[0.17])
INFO = DeviceInfo(device_id="pvsed-1", kind="pvsed", dof=1, joint_names=["elbow"], rate_hz=500.0,
                  physics_rate_hz=1000.0, joint_min=[0.0], joint_max=[2.27], velocity_max=[6.0], torque_max=[40.0],
                  stiffness_min=[16.95], stiffness_max=[119.49])


def test_every_message_round_trips_on_its_key():
    cases = [
        (keys.device_state("pvsed-1"), STATE),
        (keys.device_info("pvsed-1"), INFO),
        (keys.device_emg("pvsed-1"), EmgBlock(device_id="pvsed-1", seq=1, t0=0.0, rate_hz=1000.0,
                                              channels=["biceps", "triceps"], samples=[[0.1, 0.2], [0.0, -0.1]])),
        (keys.device_command("pvsed-1"), Command(device_id="pvsed-1", seq=3, state_seq=7, motor_torque=[1.5],
                                                 stiffness=[20.0])),
        (keys.runtime_control("pvsed-1"), RuntimeRequest(op="start", session_id="12", controller="tpi",
                                                         params={"R_a": 5.0})),
        (keys.runtime_control("pvsed-1"), RuntimeReply(ok=False, op="start", code="busy", error="busy",
                                                       status=RuntimeStatus(device_id="pvsed-1", state="running"))),
        (keys.session_telemetry("12"), TelemetryBatch(session_id="12", seq=0, t=[0.0, 0.002],
                                                      series={"q_0": [0.1, 0.2]})),
        (keys.session_events("12"), SessionEvent(session_id="12", seq=0, t=0.5, wall_time=1.7e9, kind="started",
                                                 message="started")),
    ]
    for key, message in cases:
        assert decode(key, encode(message)) == message


def test_a_message_on_the_wrong_key_is_refused():
    with pytest.raises(DecodeError) as caught:
        decode(keys.device_command("pvsed-1"), encode(STATE))
    assert caught.value.reason == "invalid"


def test_foreign_keys_and_versions_are_refused_with_their_reason():
    with pytest.raises(DecodeError) as caught:
        decode("other/app/state", encode(STATE))
    assert caught.value.reason == "foreign_key"
    with pytest.raises(DecodeError) as caught:
        decode("rehab/v2/device/pvsed-1/state", encode(STATE))
    assert caught.value.reason == "foreign_key"
    future = msgspec.msgpack.encode({**msgspec.to_builtins(STATE), "type": "device_state", "protocol_version": 2})
    with pytest.raises(DecodeError) as caught:
        decode(keys.device_state("pvsed-1"), future)
    assert caught.value.reason == "wrong_version"
    assert "protocol_version 2 is not supported" in str(caught.value)


@pytest.mark.parametrize("field,value,message", [
    ("q", [math.nan], "q holds a non-finite value"),
    ("qd", [0.0, 1.0], "qd has 2 values, expected 1"),
    ("status", "dancing", "Invalid enum value 'dancing'"),
    ("seq", -3, r"Expected `int` >= 0 - at `\$.seq`"),
    ("missed_periods", -1, r"Expected `int` >= 0 - at `\$.missed_periods`"),
    ("device_id", "a/b", r"Expected `str` matching regex .* - at `\$.device_id`"),
])
def test_out_of_range_states_are_refused(field, value, message):
    raw = {**msgspec.to_builtins(STATE), "type": "device_state", field: value}
    with pytest.raises(DecodeError, match=message):
        decode(keys.device_state("pvsed-1"), msgspec.msgpack.encode(raw))


def test_a_command_never_carries_a_non_finite_set_point():
    raw = {**msgspec.to_builtins(Command(device_id="d", seq=0, state_seq=0)), "type": "command",
           "motor_torque": [math.inf]}
    with pytest.raises(DecodeError, match="motor_torque holds a non-finite value"):
        decode(keys.device_command("d"), msgspec.msgpack.encode(raw))


@pytest.mark.parametrize("topic,raw,message", [
    ("command", {"type": "command", "device_id": "d", "seq": 1, "state_seq": 1, "stiffness": [-5.0]},
     r"Expected `float` >= 0.0 - at `\$.stiffness\[0\]`"),
    ("emg", {"type": "emg_block", "device_id": "d", "seq": 0, "t0": 0.0, "rate_hz": 0.0, "channels": [], "samples": []},
     r"Expected `float` > 0.0 - at `\$.rate_hz`"),
    ("command", {"type": "command", "device_id": "d", "seq": -2, "state_seq": 0},
     r"Expected `int` >= -1 - at `\$.seq`"),
])
def test_out_of_range_values_are_refused_with_the_field(topic, raw, message):
    with pytest.raises(DecodeError, match=message) as caught:
        decode(f"rehab/v1/device/d/{topic}", msgspec.msgpack.encode(raw))
    assert caught.value.reason == "invalid"


def test_fuzzed_payloads_are_counted_and_dropped_never_raised():
    rng = random.Random(1234)
    counter = DropCounter("fuzz")
    good = encode(STATE)
    key = keys.device_state("pvsed-1")
    accepted = 0
    for i in range(5000):
        kind = i % 4
        if kind == 0:
            payload = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
        elif kind == 1:
            payload = good[: rng.randint(0, len(good) - 1)]
        elif kind == 2:
            flipped = bytearray(good)
            flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
            payload = bytes(flipped)
        else:
            payload = msgspec.msgpack.encode({"type": rng.choice(["device_state", "command", "x"]),
                                              "seq": rng.randint(-5, 5)})
        if counter.decode(key, payload, DeviceState) is not None:
            assert kind == 2, f"payload of kind {kind} accepted"  # a flipped bit in a float can stay valid
            accepted += 1
    assert counter.total + accepted == 5000
    assert counter.total >= 3750
    assert set(counter.snapshot()) <= {"malformed", "invalid", "wrong_version", "unexpected_type"}


def test_ids_that_would_break_key_expressions_are_refused():
    for bad in ["", "a/b", "*", "a b", "x" * 65, "$x"]:
        with pytest.raises(ValueError):
            keys.device_state(bad)


def test_parse_splits_keys():
    assert keys.parse(keys.session_telemetry("12")) == ("session", "12", "telemetry")
    assert protocol.PROTOCOL_VERSION == 1


def test_a_telemetry_batch_wall_time_is_optional_both_ways():
    """``wall_time`` came later: a batch of a peer that does not send it decodes with 0 (unknown), and a peer
    whose batch has no such field still decodes one that carries it."""
    key = keys.session_telemetry("12")
    stamped = TelemetryBatch(session_id="12", seq=3, t=[0.0, 0.002], series={"q_0": [0.1, 0.2]},
                             wall_time=1.7e9 + 0.25)
    assert decode(key, encode(stamped)).wall_time == 1.7e9 + 0.25

    class OldTelemetryBatch(msgspec.Struct, frozen=True, kw_only=True, tag_field="type", tag="telemetry_batch"):
        protocol_version: int = protocol.PROTOCOL_VERSION
        session_id: str
        seq: int
        t: list[float]
        series: dict[str, list[float]]

    old = OldTelemetryBatch(session_id="12", seq=3, t=[0.0, 0.002], series={"q_0": [0.1, 0.2]})
    assert decode(key, msgspec.msgpack.encode(old)).wall_time == 0.0
    assert msgspec.msgpack.decode(encode(stamped), type=OldTelemetryBatch) == old
    with pytest.raises(DecodeError) as caught:
        decode(key, msgspec.msgpack.encode({**msgspec.to_builtins(old), "wall_time": -1.0}))
    assert caught.value.reason == "invalid"
