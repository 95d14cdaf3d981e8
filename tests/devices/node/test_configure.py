"""The ``configure`` step of the device lifecycle: options applied only while inactive, refusals that say why."""

from __future__ import annotations

import pytest

from devices.node import DeviceNode
from devices.sim.kinds import SimOptions, build_model


def pvsed_node() -> DeviceNode:
    node = DeviceNode(build_model("pvsed", SimOptions(patient="moderate")), "pvsed-c")
    node.advance(50)
    return node


def test_configure_changes_the_virtual_patient_and_the_info():
    node = pvsed_node()
    t, seq = node.t, node.seq
    reply = node.configure({"patient": "severe", "schedule": "ppc", "patient_params": {"delay_s": 0.4}})
    assert reply.ok and reply.status == "inactive"
    assert node.info.extra["patient_profile"] == "severe" and node.info.extra["impairment"] == 0.8
    arm = node.model.params.patient.affected
    assert arm.delay_s == 0.4 and arm.schedule == ((0.0, 0.0), (48.0, 1.0), (90.0, 0.0))
    assert (node.t, node.seq) == (t, seq)  # the device clock carries on
    node.advance(10)
    assert node.model.state.t == pytest.approx(node.t)


@pytest.mark.parametrize("config,error", [
    ({"patient": "nobody"}, "unknown patient profile 'nobody'; choose one of healthy, mild, moderate, severe, flaccid"),
    ({"bogus": 1}, "unknown simulator option(s) bogus; configurable: patient, schedule, load_kg, patient_params, "
                   "hum_mV, mains_hz"),
    ({"patient_params": {"delay_s": -1}}, "delay_s = -1 must be ≥ 0"),
    ({"load_kg": "heavy"}, "load_kg must be a number, got 'heavy'"),
])
def test_bad_options_are_refused_and_change_nothing(config, error):
    node = pvsed_node()
    before = node.info
    reply = node.configure(config)
    assert not reply.ok and reply.error == error
    assert node.info == before


def test_configure_is_refused_unless_inactive():
    node = pvsed_node()
    node.control("activate")
    reply = node.configure({"patient": "mild"})
    assert not reply.ok
    assert reply.error == "configure is accepted only while inactive (device is active); deactivate first"
    node.control("estop")
    assert node.configure({"patient": "mild"}).error == ("configure is accepted only while inactive (device is "
                                                         "estop); send reset first")


def test_a_device_without_options_says_so():
    node = DeviceNode(build_model("mock", SimOptions()), "mock-c")
    assert node.configure({"x": 1}).error == "this device (mock) has no configuration options"
