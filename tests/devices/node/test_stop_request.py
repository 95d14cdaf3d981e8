"""A command that asks for the protective stop is obeyed whatever its sequence number."""

from __future__ import annotations

from devices.node import DeviceNode, MockDevice

from tests.devices.conftest import command_bytes


def test_a_stop_request_with_an_old_seq_is_not_ignored_as_stale(bus):
    node = DeviceNode(MockDevice(), "mock-s", publish=bus.publish)
    node.control("activate")
    for seq in range(5):
        node.on_command(command_bytes("mock-s", 100 + seq, motor_torque=[0.5]))
        node.advance(1)
    assert node.status == "active"
    node.on_command(command_bytes("mock-s", -1, protective_stop=True))  # e.g. a runtime's out-of-band stop
    node.advance(1)
    assert node.status == "protective_stop"
    assert "requested a protective stop" in node.reason
    node.on_command(command_bytes("mock-s", 200, motor_torque=[1.0]))  # latched: later commands change nothing
    node.advance(1)
    assert node.status == "protective_stop"


def test_a_stop_request_is_not_lost_to_a_command_that_follows_it_within_the_period(bus):
    node = DeviceNode(MockDevice(), "mock-s2", publish=bus.publish)
    node.control("activate")
    node.on_command(command_bytes("mock-s2", 0, motor_torque=[0.5]))
    node.advance(1)
    node.on_command(command_bytes("mock-s2", 1, protective_stop=True))
    node.on_command(command_bytes("mock-s2", 2, motor_torque=[1.0]))  # arrives before the next tick
    node.advance(1)
    assert node.status == "protective_stop"
    assert node.stats["after_stop_request"] == 1
