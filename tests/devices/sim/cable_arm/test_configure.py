"""The cable-arm simulator's ``configure``: a new virtual patient while inactive, the device's clock,
state stream and sEMG stream carrying on, refusals with the messages ``build`` gives."""

import math

import numpy as np
import pytest

from devices.node import DeviceNode
from devices.sim.cable_arm import build
from devices.sim.cable_arm import patient as pt
from devices.sim.cable_arm.device import CableArmDevice
from devices.sim.kinds import SimOptions, build_model, merge_options

from tests.devices.conftest import RecordingBus

ID = "cable-arm-c"
PERIODS = 255  # 0.51 s at 500 Hz: not a whole number of 20 ms sEMG blocks, so samples are pending
CUT = 510  # the first sEMG sample (1 kHz) after the configure


def node_for(options: SimOptions | None = None, bus: RecordingBus | None = None) -> DeviceNode:
    node = DeviceNode(build_model("cable_arm", options or SimOptions(patient="moderate", seed=5)), ID,
                      publish=(bus or RecordingBus()).publish)
    node.advance(PERIODS)
    return node


def semg(bus: RecordingBus) -> np.ndarray:
    return np.concatenate([np.asarray(b.samples) for b in bus.emg], axis=1)


def test_configure_changes_the_virtual_patient_and_the_info():
    node = node_for()
    model = node.model
    before_info, before_measure, t, seq = node.info, model.measure(), node.t, node.seq
    reply = node.configure({"patient": "severe", "schedule": "ppc", "patient_params": {"delay_s": 0.4}})
    assert reply.ok and reply.status == "inactive"
    extra = node.info.extra
    assert extra["patient_profile"] == "severe" and extra["impairment"] == 0.8
    assert extra["schedule"] == "ppc" and extra["schedule_table"] == [[0.0, 0.0], [48.0, 1.0], [90.0, 0.0]]
    assert model.params.patient.arm.delay_s == 0.4 and model.options.patient == "severe"
    for key in ("task", "body_mass_kg", "height_m", "joint_encoder_counts", "encoder_rate_hz", "seed"):
        assert extra[key] == before_info.extra[key]  # the device options stay
    assert node.info.model == before_info.model and node.info.torque_max == before_info.torque_max
    assert model.params.plant == build(SimOptions()).params.plant
    # the clock and the state stream carry on, the sensors do not jump; the patient starts a session rested,
    # the task anchored where the arm is
    assert (node.t, node.seq) == (t, seq) and model.state.t == pytest.approx(t)
    assert model.measure() == before_measure
    state = model.state
    assert state.session_time == 0.0 and state.patient.fatigue == 1.0 and state.session.anchor == state.plant.q
    # the torques held until the next update are the new patient's (and it updates at the next step)
    out, _ = pt.step(model.params.patient, state.patient, state.t, 0.0, 0.0, state.plant.q, state.plant.q,
                     state.plant.qd, 0.0)
    assert state.patient_out == out and state.patient_due == state.t
    bus = RecordingBus()
    node.set_publisher(bus.publish)
    node.advance(10)
    assert [s.seq for s in bus.states] == list(range(seq, seq + 10))
    assert bus.states[0].t == pytest.approx(t)
    assert model.state.t == pytest.approx(node.t)


def test_a_device_made_directly_configures_from_its_own_parameters():
    device = CableArmDevice(seed=2)
    assert device.options == SimOptions(patient="moderate", schedule="active", seed=2)
    device.configure({"patient": "mild"})
    assert device.params.profile == "mild" and device.describe().extra["patient_profile"] == "mild"


def test_the_semg_stream_carries_on_across_a_configure():
    buses = RecordingBus(), RecordingBus()
    configured, plain = (node_for(bus=bus) for bus in buses)
    assert configured.configure({"patient": "flaccid"}).ok
    configured.advance(745)
    plain.advance(745)
    blocks = buses[0].emg
    assert [b.seq for b in blocks] == list(range(blocks[0].seq, blocks[0].seq + 100))
    np.testing.assert_allclose(np.diff([b.t0 for b in blocks]), 0.02, atol=1e-12)  # no gap, no overlap
    x, y = semg(buses[0]), semg(buses[1])
    assert x.shape == (4, 2000)
    # samples before the configure are the old patient's, exactly (the activations already recorded);
    # after it the flaccid arm's muscles are at their resting tone
    np.testing.assert_array_equal(x[:, :CUT], y[:, :CUT])
    assert not np.array_equal(x[:, CUT:CUT + 20], y[:, CUT:CUT + 20])
    tone = np.sqrt(0.02**2 + 0.003**2)  # rms_full·tone and the electrode noise (mV)
    np.testing.assert_allclose(np.sqrt(np.mean(x[:, CUT:] ** 2, axis=1)), tone, rtol=0.1)


def test_a_new_hum_starts_at_the_configure_in_phase():
    """The same patient twice, one with no hum until the configure, one with the new hum from the start:
    they differ by the hum before the configure and not after."""
    quiet, hummed = RecordingBus(), RecordingBus()
    a = node_for(SimOptions(patient="moderate", seed=5), quiet)
    b = node_for(SimOptions(patient="moderate", seed=5, hum_mV=0.05, mains_hz=60.0), hummed)
    assert a.configure({"hum_mV": 0.05, "mains_hz": 60.0}).ok and b.configure({}).ok
    assert a.info.extra == b.info.extra
    a.advance(745)  # past the 1000 samples synthesised ahead at a time: the later ones are made with the new hum
    b.advance(745)
    x, y = semg(quiet), semg(hummed)
    assert np.sqrt(np.mean((y[:, :CUT] - x[:, :CUT]) ** 2)) == pytest.approx(0.05 / math.sqrt(2.0), rel=0.02)
    np.testing.assert_allclose(x[:, CUT:], y[:, CUT:], rtol=0.0, atol=1e-12)


def test_after_a_configure_to_flaccid_the_arm_gives_only_its_passive_torque():
    node = node_for()
    model = node.model
    assert max(map(abs, model.outputs.active_torque)) > 0.1  # moderate: it tries the task
    assert node.configure({"patient": "flaccid"}).ok
    node.advance(1)
    assert model.outputs.active_torque == (0.0, 0.0)  # already at the first step after the configure
    node.advance(499)  # 1 s, inactive: the motors apply no torque
    o, arm = model.outputs, model.params.patient.arm
    assert all(math.isfinite(v) for v in o.q + o.qd + o.motor_q + o.motor_qd + o.human_torque)
    assert max(map(abs, o.true_qd)) < 0.01  # it hangs still
    assert o.active_torque == (0.0, 0.0) and o.activation == (arm.tone,) * 4
    np.testing.assert_allclose(o.human_torque, pt.passive_torque(arm, o.true_q, o.true_qd), atol=1e-3)


@pytest.mark.parametrize("config,error", [
    ({"patient": "nobody"}, "unknown patient profile 'nobody'; choose one of healthy, mild, moderate, severe, flaccid"),
    ({"schedule": "sometimes"}, "unknown behaviour schedule 'sometimes'; choose one of active, passive, ppc, slacking"),
    ({"bogus": 1}, "unknown simulator option(s) bogus; configurable: patient, schedule, load_kg, patient_params, "
                   "hum_mV, mains_hz"),
    ({"patient_params": {"delay_s": -1}}, "delay_s = -1 must be ≥ 0"),
    ({"patient_params": {"kd": [1.0]}}, "kd needs two values (shoulder, elbow), got (1.0,)"),
    ({"patient_params": {"strength": 0.5}}, "unknown patient parameter(s) strength; known: co_contraction, "
                                            "delay_s, fatigue_floor, fatigue_rate, impairment, kd, kp, "
                                            "passive_damping, passive_neutral, passive_stiffness, recovery_rate, "
                                            "spasticity, spasticity_threshold, tau_ext_max, tau_flex_max, tone, "
                                            "tremor_amplitude, tremor_frequency_hz"),
    ({"load_kg": 1.5}, "load_kg is a load in the healthy hand of the curl task; the cable arm has no healthy arm "
                       "(leave it 0)"),
    ({"load_kg": "heavy"}, "load_kg must be a number, got 'heavy'"),
])
def test_bad_options_are_refused_as_build_refuses_them_and_change_nothing(config, error):
    node = node_for()
    model = node.model
    info, params, options, state, emg_state = node.info, model.params, model.options, model.state, model.emg_state
    reply = node.configure(config)
    assert not reply.ok and reply.error == error
    assert node.info == info
    assert (model.params, model.options, model.state) == (params, options, state)
    assert model.emg_state is emg_state
    try:
        merged = merge_options(options, config)
    except ValueError:
        return  # a malformed request: build never sees it
    with pytest.raises(ValueError) as refused:
        build(merged)
    assert str(refused.value) == error


def test_configure_is_refused_unless_inactive():
    node = node_for()
    node.control("activate")
    reply = node.configure({"patient": "mild"})
    assert not reply.ok
    assert reply.error == "configure is accepted only while inactive (device is active); deactivate first"
    assert node.info.extra["patient_profile"] == "moderate"
    node.control("deactivate")
    assert node.configure({"patient": "mild"}).ok and node.info.extra["patient_profile"] == "mild"
