"""The hardware template in lockstep: the loopback link echoes set-points, its own timeout, the E-stop."""

from __future__ import annotations

import math

import pytest

from devices.adapters.template.device import TemplateDevice
from devices.adapters.template.link import LoopbackLink, SetPoint
from devices.node import DeviceNode
from tests.devices.conftest import command_bytes


def make(bus, **link_options):
    clock = {"stall": 0.0}  # added to the node's clock: a stalled process, as the hardware sees it
    node = None
    link = LoopbackLink(clock=lambda: (node.t if node else 0.0) + clock["stall"], **link_options)
    model = TemplateDevice(link)
    node = DeviceNode(model, "tpl-1", rate_hz=500.0, physics_rate_hz=500.0, publish=bus.publish)
    model.attach(node.control)
    return node, model, link, clock


def drive(node, periods, seq0=0, **fields):
    for i in range(periods):
        node.on_command(command_bytes(node.device_id, seq0 + i, **fields))
        node.advance(1)
    return seq0 + periods


def test_describe_comes_from_the_link(bus):
    node, model, link, _ = make(bus)
    info = node.info
    assert info.kind == "template" and info.joint_names == ["elbow"] and info.torque_max == [10.0]
    assert info.stiffness_min == [5.0] and info.stiffness_max == [100.0]
    assert info.command_interfaces == ["motor_torque", "stiffness"]
    assert info.extra == {"link": "LoopbackLink", "hardware_timeout_s": 0.05}


def test_the_loopback_turns_torque_into_motion_and_echoes_stiffness(bus):
    node, model, link, _ = make(bus)
    node.advance(5)
    assert bus.states[-1].interaction == [0.0] and bus.states[-1].stiffness == [5.0]  # inactive: compliant
    assert node.control("activate").ok
    drive(node, 100, motor_torque=[2.0], stiffness=[40.0])
    last = bus.states[-1]
    assert last.status == "active" and last.interaction == [2.0] and last.stiffness == [40.0]
    # J q'' = tau - B q' from rest: q' = (tau/B)(1 - exp(-B t / J)), integrated at 1 kHz
    t = 99 * 0.002
    expected_qd = 2.0 / 0.5 * (1 - math.exp(-0.5 * t / 0.05))
    assert last.qd[0] == pytest.approx(expected_qd, rel=0.02)
    assert last.q[0] > math.radians(15.0)
    assert node.control("deactivate").ok
    node.advance(2)
    assert bus.states[-1].interaction == [0.0] and bus.states[-1].stiffness == [5.0]


def test_the_hardware_falls_back_to_compliant_by_itself_and_only_a_compliant_write_rearms_it():
    now = {"t": 0.0}
    link = LoopbackLink(clock=lambda: now["t"], hardware_timeout_s=0.05)
    link.open()
    link.write(SetPoint(torque=(3.0,), stiffness=(50.0,)))
    now["t"] = 0.04
    assert link.read().torque == (3.0,) and not link.read().fallback
    now["t"] = 0.2  # the process died: no write for 200 ms
    reading = link.read()
    assert reading.fallback and reading.torque == (0.0,) and reading.stiffness == (5.0,)
    link.write(SetPoint(torque=(3.0,), stiffness=(50.0,)))  # a stale torque does not resume
    assert link.read().fallback and link.read().torque == (0.0,)
    link.write(SetPoint(torque=(0.0,), compliant=True))
    link.write(SetPoint(torque=(1.0,)))
    assert not link.read().fallback and link.read().torque == (1.0,)
    with pytest.raises(ValueError, match="torque set-point is not finite"):
        link.write(SetPoint(torque=(math.nan,)))
    link.close()
    with pytest.raises(RuntimeError, match="link is not open"):
        link.read()


def test_a_hardware_fallback_while_driving_becomes_a_protective_stop(bus):
    node, model, link, clock = make(bus)
    node.control("activate")
    seq = drive(node, 10, motor_torque=[2.0])
    clock["stall"] = 0.1  # the hardware saw no write for 100 ms
    drive(node, 1, seq0=seq, motor_torque=[2.0])
    assert node.status == "protective_stop"
    assert node.reason == "protective stop requested: the hardware's own timeout made the drives compliant " \
                          "(set-points came too late)"
    node.advance(2)
    assert bus.states[-1].interaction == [0.0] and not link.fallback  # compliant writes re-armed it


def test_the_estop_button_latches_estop_and_holds_reset_off(bus):
    node, model, link, _ = make(bus)
    node.control("activate")
    seq = drive(node, 5, motor_torque=[2.0])
    link.press_estop()
    drive(node, 2, seq0=seq, motor_torque=[2.0])
    assert node.status == "estop" and bus.states[-1].interaction == [0.0]
    reply = node.control("reset")
    assert (reply.ok, reply.error) == (False, "the E-stop button is still pressed; release it first")
    link.release_estop()
    node.advance(1)
    assert node.control("reset").ok and node.status == "inactive"


def test_close_leaves_the_link_compliant_and_closed(bus):
    node, model, link, _ = make(bus)
    node.control("activate")
    drive(node, 5, motor_torque=[2.0])
    model.close()
    assert not link.is_open and link.applied.compliant
