"""The node's command timing (devices.node.timing) in lockstep: on time when the command applied at tick
k+1 answers state k, late otherwise; counting starts with the first command of an activation; GC pauses
are recorded through gc.callbacks."""

from __future__ import annotations

import gc

from devices.node import DeviceNode, MockDevice
from devices.node.gcstats import GcPauses
from devices.protocol import Command, encode


def _answer(node: DeviceNode, seq: int, state_seq: int) -> None:
    node.on_command(encode(Command(device_id=node.device_id, seq=seq, state_seq=state_seq, motor_torque=[0.0])))


def test_on_time_late_and_the_longest_late_run():
    node = DeviceNode(MockDevice(), "mock-t")
    node.advance(3)  # inactive: nothing counted
    node.control("activate")
    node.advance(2)  # active, but no command yet: the start-up handshake is not counted
    assert node.timing.summary()["ticks_judged"] == 0
    _answer(node, 0, node.seq - 1)
    node.advance(1)  # the first command: counting starts with the state published now
    for i in range(1, 4):  # three on time
        _answer(node, i, node.seq - 1)
        node.advance(1)
    node.advance(2)  # two periods without an answer: late, late
    _answer(node, 4, node.seq - 3)  # an answer to an older state: applied, but late
    node.advance(1)
    _answer(node, 5, node.seq - 1)
    node.advance(1)
    t = node.timing.summary()
    assert (t["on_time"], t["late"], t["longest_late_run"]) == (4, 3, 3)
    assert t["ticks_judged"] == 7 and abs(t["on_time_ratio"] - 4 / 7) < 1e-12
    # one sample per first answer to a state stamped while counting: the late answer too (its state had
    # none), not the first command's (its state was published before counting began)
    assert t["latency_samples"] == 5
    assert 0 < t["latency_p50_ms"] <= t["latency_p99_ms"] <= t["latency_max_ms"]


def test_counting_stops_when_inactive_and_resumes_with_the_next_command():
    node = DeviceNode(MockDevice(), "mock-u")
    node.control("activate")
    _answer(node, 0, -1)
    node.advance(1)
    _answer(node, 1, node.seq - 1)
    node.advance(1)
    node.control("deactivate")
    node.advance(5)
    node.control("activate")
    node.advance(3)
    assert node.timing.summary()["ticks_judged"] == 1


def test_gc_pauses_are_counted_while_started():
    pauses = GcPauses().start()
    try:
        gc.collect()
    finally:
        pauses.stop()
    gc.collect()
    s = pauses.summary()
    assert s["count"] == 1 and s["by_generation"][2] == 1
    assert 0 < s["max_ms"] <= s["total_ms"] + 1e-9
