"""The runtime's safety supervisor: limits intersected with the patient's range, slew limits that no law,
parameter change or forced mode gets past, and what it counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.runtime.safety import STIFFNESS_SLEW_RANGES_PER_S, TORQUE_SLEW_LIMITS_PER_S, Supervisor
from controllers.simulate import run as simulate
from devices.protocol import DeviceInfo, DeviceState


def _info(dof: int = 1, **extra) -> DeviceInfo:
    names = ["elbow"] if dof == 1 else ["shoulder", "elbow"]
    fields = dict(device_id="dev-1", kind="pvsed", dof=dof, joint_names=names, joint_min=[0.0] * dof,
                  joint_max=[2.5] * dof, velocity_max=[5.0] * dof, torque_max=[10.0] * dof, rate_hz=500.0,
                  physics_rate_hz=2000.0, stiffness_min=[10.0] * dof, stiffness_max=[110.0] * dof)
    fields.update(extra)
    return DeviceInfo(**fields)


def _state(q: list[float], stiffness: list[float]) -> DeviceState:
    n = len(q)
    return DeviceState(device_id="dev-1", seq=0, t=0.0, status="active", q=q, qd=[0.0] * n, motor_q=q,
                       motor_qd=[0.0] * n, stiffness=stiffness, stiffness_actuator=stiffness,
                       interaction=[0.0] * n)


def test_a_stiffness_step_is_ramped_at_the_slew_limit_and_counted():
    supervisor = Supervisor(_info(), {})
    state = _state([1.0], [10.0])
    supervisor.start_from(state)
    step = STIFFNESS_SLEW_RANGES_PER_S * 100.0 / 500.0  # N·m/rad per tick
    sent = []
    for _ in range(300):
        safe, problem = supervisor.check({"stiffness": [110.0], "motor_torque": [0.0]}, {}, state)
        assert problem == ""
        sent.append(safe["stiffness"][0])
    assert np.allclose(np.diff([10.0] + sent)[:10], step)
    assert sent[-1] == 110.0  # it gets there, 0.5 s later
    assert abs(supervisor.rate_limited - 100.0 / step) <= 1  # every tick of the ramp but the last


def test_torque_never_steps_beyond_its_slew_limit_and_is_saturated_at_the_device_limit():
    supervisor = Supervisor(_info(), {})
    state = _state([1.0], [10.0])
    supervisor.start_from(state)
    step = TORQUE_SLEW_LIMITS_PER_S * 10.0 / 500.0
    first, _ = supervisor.check({"motor_torque": [50.0]}, {}, state)
    assert first["motor_torque"][0] == pytest.approx(step)
    for _ in range(50):
        last, _ = supervisor.check({"motor_torque": [50.0]}, {}, state)
    assert last["motor_torque"][0] == 10.0 and supervisor.saturations == 51


def test_non_finite_output_faults_and_names_the_set_point():
    supervisor = Supervisor(_info(), {})
    state = _state([1.0], [10.0])
    _, problem = supervisor.check({"motor_torque": [math.nan]}, {}, state)
    assert "non-finite motor_torque" in problem


def test_the_patients_range_of_motion_narrows_the_device_range_per_joint():
    elbow_only = Supervisor(_info(2), {"rom_min_rad": 0.5, "rom_max_rad": 2.0})
    assert elbow_only.q_min == [0.0, 0.5] and elbow_only.q_max == [2.5, 2.0]  # one number: the elbow
    per_joint = Supervisor(_info(2), {"rom_min_rad": [0.2, None], "rom_max_rad": [1.5, 2.0]})
    assert per_joint.q_min == [0.2, 0.0] and per_joint.q_max == [1.5, 2.0]
    _, problem = per_joint.check({}, {}, _state([1.8, 1.0], [10.0, 10.0]))
    assert "joint shoulder at 103.1° left its range 11.5…85.9°" == problem
    with pytest.raises(ValueError, match="range of motion for elbow does not overlap"):
        Supervisor(_info(1), {"rom_min_rad": 3.0})


def test_a_forced_mode_change_never_steps_the_stiffness():
    """Forcing robot-in-charge mid-session on the TPI law: the stiffness set-point moves by at most the
    law's own ramp per tick (200 N·m/rad/s), far inside the supervisor's limit."""
    run = simulate("tpi", patient="moderate", seconds=6.0, mode="robot_in_charge", activate_at_s=0.5)
    k = run.series["stiffness_0"]
    assert np.nanmax(k) > 100.0, "robot-in-charge should stiffen the joint"
    per_tick = np.abs(np.diff(k[np.isfinite(k)]))
    assert per_tick.max() <= 200.0 / 500.0 + 1e-9
