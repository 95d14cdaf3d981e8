"""Cable arm as a device-node model: every profile runs, seeds are deterministic, activation starts a
session without a jump, the description is complete, options are checked."""

import math

import numpy as np
import pytest

from devices.node.node import DeviceNode
from devices.protocol.messages import DeviceInfo
from devices.sim.cable_arm import EMG_CHANNELS, build, semg
from devices.sim.cable_arm import sim as S
from devices.sim.kinds import SimOptions, build_model
from devices.sim.patient.profiles import PROFILES

from tests.devices.conftest import RecordingBus, command_bytes

ID = "cable-arm-t"


def node_for(options=None, bus=None, **node_kwargs):
    model = build_model("cable_arm", options or SimOptions())
    return DeviceNode(model, ID, publish=(bus or RecordingBus()).publish, **node_kwargs), model


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_every_profile_runs_five_seconds_in_a_node(profile):
    bus = RecordingBus()
    node, model = node_for(SimOptions(patient=profile, schedule="ppc"), bus)
    node.control("activate")
    for k in range(2500):
        node.on_command(command_bytes(ID, k + 1, motor_torque=[0.0, 0.0]))
        node.tick()
    assert node.status == "active", node.reason
    assert len(bus.states) == 2500 and len(bus.references) == 2500
    assert len(bus.emg) == 250  # 20 ms blocks of 1 kHz sEMG
    for state in bus.states[::50]:
        assert all(math.isfinite(v) for v in state.q + state.qd + state.motor_q + state.motor_qd)
        assert state.interaction == [] and state.stiffness == []
    samples = np.concatenate([np.asarray(b.samples) for b in bus.emg], axis=1)
    assert samples.shape == (4, 5000) and np.all(np.isfinite(samples))
    assert bus.emg[-1].channels == list(EMG_CHANNELS)
    assert np.all(np.isfinite(model.outputs.human_torque))


def run(seed, seconds=2.0, block_s=0.02, torque=(3.0, 1.0)):
    bus = RecordingBus()
    node, model = node_for(SimOptions(patient="moderate", seed=seed), bus, emg_block_s=block_s)
    node.control("activate")
    for k in range(int(seconds * 500)):
        node.on_command(command_bytes(ID, k + 1, motor_torque=list(torque)))
        node.tick()
    q = np.array([s.q + s.qd for s in bus.states])
    emg = np.concatenate([np.asarray(b.samples) for b in bus.emg], axis=1)
    return q, emg, model


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    q1, e1, _ = run(4)
    q2, e2, _ = run(4)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(e1, e2)
    q3, e3, _ = run(5)
    assert not np.array_equal(e1, e3)  # sEMG noise
    assert not np.array_equal(q1, q3)  # tremor phases


def test_semg_does_not_depend_on_the_block_size():
    _, e20, _ = run(4, seconds=1.2, block_s=0.02)
    _, e50, _ = run(4, seconds=1.2, block_s=0.05)
    n = min(e20.shape[1], e50.shape[1])
    assert n >= 1150
    np.testing.assert_array_equal(e20[:, :n], e50[:, :n])


def test_semg_amplitude_follows_the_activation():
    rng = np.random.default_rng(2)
    p = S.make_params("healthy").emg
    levels = np.repeat([[0.1], [0.4], [0.8]], 4000, axis=0) * np.ones((1, 4))
    x, _ = semg.step(p, semg.initial_state(p, rng), levels, rng)
    for i, a in enumerate((0.1, 0.4, 0.8)):
        rms = np.sqrt(np.mean(x[i * 4000 + 500:(i + 1) * 4000] ** 2, axis=0))
        np.testing.assert_allclose(rms, math.sqrt((a * p.rms_full_mV) ** 2 + p.noise_rms_mV ** 2), rtol=0.08)


def test_activation_starts_a_session_without_a_jump():
    bus = RecordingBus()
    node, model = node_for(SimOptions(patient="mild", schedule="ppc"), bus)
    node.advance(1500)  # 3 s inactive: the task runs from process start, the arm hangs
    before = bus.states[-1]
    fatigue_before = model.state.patient.fatigue
    node.control("activate")
    node.tick()
    node.tick()
    after = bus.states[-2]  # the state published right after activation (before on_activate ran)
    assert np.max(np.abs(np.subtract(after.q, before.q))) < 1e-3
    assert model.state.session_time == pytest.approx(4e-3)  # two control periods since the activation
    assert model.state.patient.fatigue == 1.0 >= fatigue_before
    ref = bus.references[-1]
    np.testing.assert_allclose(ref.q, model.state.session.anchor, atol=1e-6)  # the task starts where the arm is
    np.testing.assert_allclose(model.state.session.anchor, after.q, atol=1e-3)


def test_describe_gives_the_node_everything_it_needs():
    node, model = node_for(SimOptions(patient="severe", schedule="ppc", seed=11))
    info = node.info
    assert isinstance(info, DeviceInfo)
    assert info.kind == "cable_arm" and info.dof == 2 and info.joint_names == ["shoulder", "elbow"]
    assert info.command_interfaces == ["motor_torque"]
    assert info.stiffness_min == [] and info.torque_max == [40.0, 20.0]
    assert info.emg_channels == list(EMG_CHANNELS) and info.emg_rate_hz == 1000.0
    for key in ("l1", "l2", "m1", "lc1", "I1", "m2", "lc2", "I2", "g0", "robot_m1", "cable_K1", "motor_J2"):
        assert key in info.model
    extra = info.extra
    assert extra["patient_profile"] == "severe" and extra["schedule"] == "ppc" and extra["seed"] == 11
    assert len(extra["emg_mvc_mV"]) == 4 and all(v > 0 for v in extra["emg_mvc_mV"])
    assert extra["impairment"] == PROFILES["severe"].impairment
    assert extra["task"]["period_s"] == 8.0
    # the model's coupled arm is the robot plus the patient's segments
    assert info.model["m1"] == pytest.approx(info.model["robot_m1"] + 0.028 * extra["body_mass_kg"])


def test_build_honours_the_options():
    model = build(SimOptions(patient="mild", schedule="passive", seed=3, hum_mV=0.05, mains_hz=60.0,
                             patient_params={"impairment": 0.4, "delay_s": 0.15, "kd": [3.0, 1.5]},
                             device_params={"height_m": 1.7, "body_mass_kg": 70.0, "period_s": 10.0,
                                            "encoder_rate_hz": 1000.0}))
    p = model.params
    assert p.patient.arm.impairment == 0.4 and p.patient.arm.delay_s == 0.15 and p.patient.arm.kd == (3.0, 1.5)
    assert p.patient.arm.schedule == ((0.0, 0.0),)
    assert p.plant.arm.l1 == pytest.approx(0.186 * 1.7)
    assert p.patient.task.period_s == 10.0 and p.encoders.period_s == pytest.approx(1e-3)
    assert p.emg.hum_mV == 0.05 and p.emg.mains_hz == 60.0
    assert model.seed == 3


@pytest.mark.parametrize("options, message", [
    (SimOptions(device_params={"imu_rate_hz": 100}), "imu_rate_hz"),
    (SimOptions(patient_params={"strength": 0.5}), "strength"),
    (SimOptions(patient="superhuman"), "superhuman"),
    (SimOptions(schedule="sometimes"), "sometimes"),
    (SimOptions(load_kg=1.5), "load_kg"),
    (SimOptions(device_params={"radius_x": 0.4}), "ellipse"),
    (SimOptions(device_params={"encoder_rate_hz": 0}), "encoder_rate_hz"),
    (SimOptions(device_params={"height_m": 3.5}), "height_m"),
])
def test_build_refuses_what_it_does_not_know(options, message):
    with pytest.raises(ValueError, match=message):
        build(options)


def test_compliant_actuation_drives_nothing():
    node, model = node_for(SimOptions(patient="flaccid"))
    rest = model.state.plant.q
    node.advance(500)  # inactive: the node passes the compliant actuation
    np.testing.assert_allclose(model.state.plant.q, rest, atol=1e-6)  # the arm stays at rest
    assert model.state.motor_torque == (0.0, 0.0)
