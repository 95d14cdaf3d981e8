"""Device node in lockstep (no wall clock, no Zenoh): lifecycle, watchdog, commands, publication, info."""

import math

import numpy as np
import pytest

from devices.node import DeviceNode, MockDevice, transition
from devices.node.clock import RealTimeClock
from devices.protocol.codec import decode, encode
from devices.protocol.messages import DeviceControlReply, DeviceControlRequest, DeviceInfo, InfoRequest
from devices.sim.pvsed import PvsedDevice

from tests.devices.conftest import command_bytes

ID = "pvsed-t"


def pvsed_node(bus, seed=0, **kwargs):
    return DeviceNode(PvsedDevice.from_profile("moderate", seed=seed), ID, publish=bus.publish, **kwargs)


def mock_node(bus, **kwargs):
    return DeviceNode(MockDevice(), "mock-t", publish=bus.publish, **kwargs)


def control(node, op, reason=""):
    reply = decode(node.key_control, node.handle_control(encode(DeviceControlRequest(op=op, reason=reason))))
    assert isinstance(reply, DeviceControlReply)
    return reply


# --- lifecycle table ------------------------------------------------------------------------------------

@pytest.mark.parametrize("status, op, after, ok", [
    ("inactive", "activate", "active", True),
    ("active", "activate", "active", True),
    ("active", "deactivate", "inactive", True),
    ("inactive", "deactivate", "inactive", True),
    ("protective_stop", "activate", "protective_stop", False),
    ("estop", "activate", "estop", False),
    ("protective_stop", "deactivate", "protective_stop", True),
    ("protective_stop", "reset", "inactive", True),
    ("estop", "reset", "inactive", True),
    ("active", "reset", "inactive", True),
    ("active", "estop", "estop", True),
    ("protective_stop", "estop", "estop", True),
    ("estop", "protective_stop", "estop", True),
    ("active", "protective_stop", "protective_stop", True),
    ("inactive", "protective_stop", "protective_stop", True),
])
def test_transition_table(status, op, after, ok):
    step = transition(status, op)
    assert (step.status, step.ok) == (after, ok)


def test_refusal_texts():
    assert transition("protective_stop", "activate").error == "device is in protective stop; send reset first"
    assert transition("estop", "activate").error == "device is in estop; send reset first"
    assert not transition("inactive", "dance").ok


# --- publication ----------------------------------------------------------------------------------------

def test_starts_inactive_and_publishes_state_reference_and_emg(bus):
    node = pvsed_node(bus)
    node.advance(50)  # 100 ms
    assert [s.seq for s in bus.states] == list(range(50))
    assert [s.t for s in bus.states] == pytest.approx([k * 0.002 for k in range(50)])
    assert {s.status for s in bus.states} == {"inactive"}
    assert all(s.last_command_seq == -1 and s.missed_periods == 0 for s in bus.states)
    state = bus.states[-1]
    assert len(state.q) == len(state.qd) == len(state.motor_q) == len(state.stiffness) == 1
    assert state.stiffness[0] == pytest.approx(16.95)
    assert [r.seq for r in bus.references] == list(range(50))
    assert [b.seq for b in bus.emg] == list(range(5))
    assert [b.t0 for b in bus.emg] == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08])
    for block in bus.emg:
        assert block.channels == ["biceps", "triceps"] and block.rate_hz == 1000.0
        assert [len(row) for row in block.samples] == [20, 20]
    samples = np.array([b.samples for b in bus.emg])
    assert 0.001 < np.abs(samples).mean() < 0.5  # mV, resting curls at low activation


def test_rates_are_configurable(bus):
    node = pvsed_node(bus, rate_hz=1000.0, physics_rate_hz=2000.0)
    node.advance(40)
    assert node.decimation == 2 and node.info.rate_hz == 1000.0 and node.info.physics_rate_hz == 2000.0
    assert bus.states[-1].t == pytest.approx(0.039)
    assert len(bus.emg) == 2  # EMG stays at 1 kHz in 20-sample blocks
    with pytest.raises(ValueError, match="integer multiple"):
        pvsed_node(bus, rate_hz=300.0, physics_rate_hz=1000.0)


def test_info(bus):
    node = pvsed_node(bus)
    info = decode(node.key_info, node.handle_info(encode(InfoRequest())))
    assert isinstance(info, DeviceInfo)
    assert decode(node.key_info, node.handle_info(b"")) == info  # an empty query is answered too
    assert (info.device_id, info.kind, info.dof, info.joint_names) == (ID, "pvsed", 1, ["elbow"])
    assert (info.rate_hz, info.physics_rate_hz, info.watchdog_periods) == (500.0, 1000.0, 20)
    assert info.joint_min == [0.0] and info.joint_max == [pytest.approx(math.radians(130))]
    assert info.stiffness_min == [16.95] and info.stiffness_max == [119.49]
    assert info.torque_max == [40.0]
    assert info.command_interfaces == ["motor_torque", "stiffness"]
    assert info.emg_channels == ["biceps", "triceps"] and info.emg_rate_hz == 1000.0
    assert set(info.model) == {"J_j", "B_j", "J_1", "B_1", "gravity_torque"}
    assert info.model["J_j"] == pytest.approx(0.53, abs=0.002) and info.model["B_1"] == 0.0021
    assert info.extra["patient_profile"] == "moderate" and info.extra["impairment"] == 0.5
    assert info.extra["load_kg"] == 0.0
    assert len(info.extra["emg_mvc_mV"]) == len(info.emg_channels)  # in channel order
    assert all(0.7 < value < 0.8 for value in info.extra["emg_mvc_mV"])


# --- commands and lifecycle -----------------------------------------------------------------------------

def test_commands_ignored_when_inactive(bus):
    from tests.devices.conftest import RecordingBus

    quiet = RecordingBus()
    commanded, reference = pvsed_node(bus, seed=4), pvsed_node(quiet, seed=4)
    for k in range(100):
        commanded.on_command(command_bytes(ID, k, motor_torque=[20.0], stiffness=[100.0]))
        commanded.tick()
        reference.tick()
    assert commanded.stats["ignored"] == 100 and commanded.stats["applied"] == 0
    assert bus.states == quiet.states  # bit-identical: nothing of the commands reached the plant
    assert bus.states[-1].last_command_seq == -1


def test_activate_applies_commands_and_holds_the_latest(bus):
    node = pvsed_node(bus)
    reply = control(node, "activate", "test")
    assert (reply.ok, reply.status, reply.error) == (True, "active", "")
    for k in range(100):
        node.on_command(command_bytes(ID, k, motor_torque=[0.0], stiffness=[119.49]))
        node.tick()
    stiffness = [s.stiffness[0] for s in bus.states]
    assert stiffness[0] == pytest.approx(16.95) and stiffness[-1] > 30.0  # the pivot moves, rate-limited
    assert all(b >= a for a, b in zip(stiffness, stiffness[1:]))
    for _ in range(10):  # no new commands: the device holds seq 99 (watchdog not yet due)
        node.tick()
    assert bus.states[-1].status == "active"
    assert bus.states[-1].last_command_seq == 99 and bus.states[-1].missed_periods == 10
    assert bus.states[-1].stiffness[0] > stiffness[-1]  # still applying the held set-point


def test_watchdog_trips_after_exactly_20_missed_periods(bus):
    node = pvsed_node(bus)
    control(node, "activate")
    for k in range(50):
        node.on_command(command_bytes(ID, k, motor_torque=[1.0], stiffness=[60.0]))
        node.tick()
    node.advance(30)
    states = bus.states
    last = next(s for s in states if s.last_command_seq == 49 and s.missed_periods == 0)
    stop = next(s for s in states if s.status == "protective_stop")
    assert stop.seq - last.seq == 20
    assert stop.t - last.t == pytest.approx(20 * 0.002)
    assert [s.missed_periods for s in states[last.seq:stop.seq]] == list(range(20))
    assert all(s.status == "active" for s in states[last.seq:stop.seq])
    assert stop.reason.startswith("watchdog: no command for 20 control periods") and "seq 49" in stop.reason
    assert node.stats["watchdog_trips"] == 1
    # compliant in the stop: stiffness set-point back to minimum, commands no longer applied
    node.on_command(command_bytes(ID, 50, motor_torque=[5.0], stiffness=[119.49]))
    node.advance(400)
    assert bus.states[-1].stiffness[0] == pytest.approx(16.95)
    assert bus.states[-1].status == "protective_stop" and bus.states[-1].last_command_seq == 49


def test_activate_refused_when_latched_and_reset_works(bus):
    node = pvsed_node(bus)
    control(node, "activate")
    node.advance(25)  # no command at all after activation → watchdog
    assert node.status == "protective_stop"
    reply = control(node, "activate")
    assert (reply.ok, reply.status, reply.error) == (False, "protective_stop",
                                                      "device is in protective stop; send reset first")
    reply = control(node, "deactivate")
    assert (reply.ok, reply.status) == (True, "protective_stop")  # deactivate never clears a latch
    reply = control(node, "reset")
    assert (reply.ok, reply.status) == (True, "inactive")
    node.tick()
    assert bus.states[-1].status == "inactive" and bus.states[-1].reason == ""
    assert control(node, "activate").ok


def test_estop_is_latched_and_immediate(bus):
    node = pvsed_node(bus)
    control(node, "activate")
    node.on_command(command_bytes(ID, 0, stiffness=[100.0]))
    node.tick()
    reply = control(node, "estop", "dashboard button")
    assert (reply.ok, reply.status) == (True, "estop")
    node.tick()
    assert bus.states[-1].status == "estop" and bus.states[-1].reason == "estop: dashboard button"
    assert control(node, "activate").error == "device is in estop; send reset first"
    assert control(node, "protective_stop").status == "estop"
    assert control(node, "reset").status == "inactive"


def test_protective_stop_requests(bus):
    node = pvsed_node(bus)
    control(node, "activate")
    node.on_command(command_bytes(ID, 0))
    node.tick()
    node.on_command(command_bytes(ID, 1, protective_stop=True))
    node.tick()
    assert bus.states[-1].status == "protective_stop"
    assert bus.states[-1].reason == "command 1 requested a protective stop"
    control(node, "reset")
    control(node, "activate")
    reply = control(node, "protective_stop", "runtime fault")
    assert (reply.ok, reply.status) == (True, "protective_stop")
    node.tick()
    assert bus.states[-1].reason == "protective stop requested: runtime fault"


def test_stale_commands_do_not_feed_the_watchdog(bus):
    node = pvsed_node(bus)
    control(node, "activate")
    node.on_command(command_bytes(ID, 10))
    node.tick()
    for _ in range(25):
        node.on_command(command_bytes(ID, 10))  # the same seq again and again
        node.tick()
    # each repeat is stale on arrival (dropped there, so it cannot displace a newer command either)
    assert node.status == "protective_stop" and node.stats["stale"] == 25
    control(node, "reset")
    control(node, "activate")
    node.on_command(command_bytes(ID, 0))  # after activation a restarted runtime may count from 0 again
    node.tick()
    assert bus.states[-1].last_command_seq == 0 and bus.states[-1].status == "active"


@pytest.mark.parametrize("as_object", [False, True], ids=["payload", "object"])
def test_wrong_device_and_wrong_dof_are_dropped(bus, as_object):
    node = pvsed_node(bus)
    control(node, "activate")
    # a Command object from the same process (accept_command) gets the checks a payload gets after decoding
    take = (lambda payload: node.accept_command(decode(node.key_command, payload))) if as_object else node.on_command
    take(command_bytes("someone-else", 0))
    take(command_bytes(ID, 1, motor_torque=[1.0, 2.0]))
    take(command_bytes(ID, 2, stiffness=[]))  # empty = not commanded: accepted
    node.tick()
    assert node.drops.snapshot() == {"wrong_device": 1, "wrong_dof": 1}
    assert bus.states[-1].last_command_seq == 2


def test_thousands_of_garbage_payloads_are_dropped_and_counted(bus):
    node = pvsed_node(bus)
    rng = np.random.default_rng(7)
    valid = command_bytes(ID, 123, motor_torque=[1.0], stiffness=[50.0])
    sent = 0
    for i in range(3000):
        node.on_command(rng.bytes(int(rng.integers(0, 200))))  # random bytes
        node.on_command(valid[: int(rng.integers(0, len(valid)))])  # truncated valid messages
        sent += 2
    node.on_command(b"\x00" * 10_000)
    node.on_command(encode(DeviceControlRequest(op="activate")))  # a foreign message on the command key
    sent += 2
    assert node.drops.total == sent
    assert node.stats["received"] == 0
    control(node, "activate")
    node.on_command(valid)
    node.tick()
    assert bus.states[-1].last_command_seq == 123  # still alive and listening


def test_malformed_control_request_is_answered_with_an_error(bus):
    node = pvsed_node(bus)
    reply = decode(node.key_control, node.handle_control(b"\x01\x02garbage"))
    assert reply.ok is False and reply.status == "inactive" and "malformed" in reply.error
    assert node.control_drops.total == 1


def test_saturation_at_device_limits_is_counted(bus):
    node = mock_node(bus)
    control(node, "activate")
    node.on_command(command_bytes("mock-t", 0, motor_torque=[0.0], stiffness=[500.0]))
    node.advance(2)
    assert bus.states[-1].stiffness == [119.49] and node.stats["saturated"] == 1


# --- the mock device ------------------------------------------------------------------------------------

def test_mock_echoes_position_stiffness_and_torque(bus):
    node = mock_node(bus)
    assert node.info.kind == "mock"
    control(node, "activate")
    node.on_command(command_bytes("mock-t", 0, position=[0.5], stiffness=[50.0]))
    node.advance(2)
    state = bus.states[-1]
    assert state.q == [0.5] and state.stiffness == [50.0] and state.motor_q == [0.5]
    for k in range(1, 1500):  # 3 s: J q̈ = τ − B q̇ → q̇ → τ/B = 2 rad/s ... until the upper limit
        node.on_command(command_bytes("mock-t", k, motor_torque=[2.0]))
        node.tick()
    state = bus.states[-1]
    assert state.interaction == [2.0] and state.q == [pytest.approx(math.radians(130))]
    assert state.stiffness == [16.95]  # an empty stiffness field is "not commanded" → minimum


def test_mock_is_compliant_when_inactive(bus):
    node = mock_node(bus)
    node.on_command(command_bytes("mock-t", 0, position=[1.0], motor_torque=[3.0], stiffness=[80.0]))
    node.advance(5)
    state = bus.states[-1]
    assert state.q == [pytest.approx(math.radians(15))] and state.stiffness == [16.95] and state.interaction == [0.0]


def test_over_speed_trips_a_protective_stop(bus):
    node = mock_node(bus)
    control(node, "activate")
    for k in range(200):  # 40 N·m on J = 1, B = 1: q̇ passes 2π rad/s after ≈ 0.17 s
        node.on_command(command_bytes("mock-t", k, motor_torque=[40.0]))
        node.tick()
        if node.status != "active":
            break
    assert node.status == "protective_stop" and node.reason.startswith("over-speed: joint elbow")
    assert 0.15 < node.t < 0.2


# --- the real-time clock --------------------------------------------------------------------------------

class FakeTime:
    def __init__(self):
        self.now = 100.0
        self.slept = []

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.slept.append(seconds)
        self.now += seconds


def test_clock_sleeps_to_deadlines_without_drift():
    fake = FakeTime()
    clock = RealTimeClock(0.002, now=fake, sleep=fake.sleep)
    clock.start()
    for k in range(1000):
        fake.now += 0.0003  # work of each tick
        clock.wait()
    assert fake.now == pytest.approx(100.0 + 1000 * 0.002, abs=1e-9)
    assert clock.late_ticks == 0


def test_clock_counts_late_ticks_catches_up_and_reanchors():
    fake = FakeTime()
    clock = RealTimeClock(0.002, late_threshold_s=0.001, max_behind_s=0.25, now=fake, sleep=fake.sleep)
    clock.start()
    clock.wait()
    fake.now += 0.010  # a 10 ms hiccup: the next ticks run back to back until caught up
    late = [clock.wait() for _ in range(6)]
    assert late[0] == pytest.approx(0.008) and clock.late_ticks >= 3
    assert late[-1] == pytest.approx(0.0)
    fake.now += 1.0  # suspended for a second: re-anchor instead of a burst of 500 ticks
    clock.wait()
    assert clock.overruns == 1
    assert clock.wait() == pytest.approx(0.0)
    assert clock.stats().lateness_max_ms > 900


# --- closed loop through the node -----------------------------------------------------------------------

def _closed_loop(assist: bool, periods: int = 4000) -> float:
    """A minimal runtime in lockstep: each state answered by a command applied one period later."""
    from tests.devices.conftest import RecordingBus

    bus = RecordingBus()
    node = DeviceNode(PvsedDevice.from_profile("severe", seed=2), ID, publish=bus.publish)
    control(node, "activate")
    gravity, k = node.info.model["gravity_torque"], 119.49
    errors = []
    for n in range(periods):
        if bus.states:
            state, ref = bus.states[-1], bus.references[-1]
            torque = 0.0
            if assist:  # collocated PD of the frame to θ_ref + the deflection that carries the arm's weight
                target = ref.q[0] + gravity * math.sin(ref.q[0]) / k
                torque = gravity * math.sin(ref.q[0]) + 8.0 * (target - state.motor_q[0]) - 0.2 * state.motor_qd[0]
            node.on_command(command_bytes(ID, n, motor_torque=[torque], stiffness=[k if assist else 16.95]))
        node.tick()
        if node.t > 3.0:
            errors.append(node.model.outputs.true_ref - node.model.outputs.true_theta)
    assert node.status == "active"
    return math.degrees(float(np.sqrt(np.mean(np.square(errors)))))


def test_assistance_through_the_node_helps_a_severe_patient():
    alone, assisted = _closed_loop(False), _closed_loop(True)
    assert alone > 20.0 and assisted < 0.5 * alone
