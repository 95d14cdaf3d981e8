"""Cable arm plant: energy, static equilibrium, cable tensions, friction, saturation and stops."""

import math
from dataclasses import replace

import numpy as np
import pytest

from devices.sim.cable_arm import cable as cb
from devices.sim.cable_arm import plant as pl

PARAMS = pl.PlantParams()
LOSSLESS = replace(
    PARAMS,
    drives=tuple(replace(d, damping=0.0, motor_damping=0.0, coulomb=0.0, tension_friction=0.0) for d in PARAMS.drives),
    joint_damping=(0.0, 0.0), stop_damping=0.0)


def free_swing(params, dt, seconds, q=(1.0, 0.9), qd=(1.2, -1.5)):
    """Energy error (J, max over the run) of the unactuated arm swinging from q with velocity qd."""
    state = replace(pl.initial_state(params, q), qd=qd, motor_qd=qd)
    e0 = pl.energy(params, state)
    worst = 0.0
    for _ in range(int(round(seconds / dt))):
        state = pl.advance(params, state, (0.0, 0.0), (0.0, 0.0), dt)
        worst = max(worst, abs(pl.energy(params, state) - e0))
    return worst, e0, state


def test_energy_is_conserved_without_damping_friction_or_actuation():
    # away from the stops (the elbow swings through −50° here, so the range is opened for this test)
    open_range = replace(LOSSLESS, joint_min=(-10.0, -10.0), joint_max=(10.0, 10.0))
    err_1ms, e0, _ = free_swing(open_range, 1e-3, 4.0)
    err_half, _, _ = free_swing(open_range, 5e-4, 4.0)
    assert err_1ms / e0 < 2e-5
    assert err_1ms / err_half > 3.5  # the error is the integrator's: it shrinks as dt² (4× per halving)


def test_energy_with_the_stops_is_conserved_to_first_order_in_the_contacts():
    err, e0, _ = free_swing(LOSSLESS, 2.5e-4, 2.0)
    assert err / e0 < 5e-3


def test_energy_only_decreases_with_damping_and_friction():
    state = replace(pl.initial_state(PARAMS, (1.0, 0.9)), qd=(1.2, -1.5), motor_qd=(1.2, -1.5))
    last = pl.energy(PARAMS, state)
    for _ in range(3000):
        state = pl.advance(PARAMS, state, (0.0, 0.0), (0.0, 0.0), 1e-3)
        e = pl.energy(PARAMS, state)
        assert e <= last + 1e-6
        last = e


def hold_torque(q):
    """g(q) from the centres of mass placed by hand (independent of the module's gravity)."""
    a = PARAMS.arm

    def potential(q1, q2):
        y1 = -a.lc1 * math.cos(q1)
        y2 = -a.l1 * math.cos(q1) - a.lc2 * math.cos(q1 + q2)
        return a.g0 * (a.m1 * y1 + a.m2 * y2)

    h = 1e-6
    return ((potential(q[0] + h, q[1]) - potential(q[0] - h, q[1])) / (2 * h),
            (potential(q[0], q[1] + h) - potential(q[0], q[1] - h)) / (2 * h))


@pytest.mark.parametrize("q", [(0.3, 1.2), (1.0, 0.5), (-0.3, 1.8), (1.6, 0.2), (0.7, 2.2)])
def test_gravity_torque_holds_the_arm_still(q):
    tau = hold_torque(q)
    state = pl.initial_state(PARAMS, q, hold=tau)
    for _ in range(2000):
        state = pl.advance(PARAMS, state, tau, (0.0, 0.0), 1e-3)
    np.testing.assert_allclose(state.q, q, atol=1e-6)
    np.testing.assert_allclose(state.qd, 0.0, atol=1e-6)


def test_without_the_hold_torque_the_arm_falls():
    q = (1.0, 0.5)
    state = pl.initial_state(PARAMS, q)
    for _ in range(300):
        state = pl.advance(PARAMS, state, (0.0, 0.0), (0.0, 0.0), 1e-3)
    assert state.q[0] < q[0] - 0.1


def test_cable_tensions_are_never_negative_and_the_strands_go_slack():
    rng = np.random.default_rng(3)
    state = pl.initial_state(PARAMS, (0.5, 1.0))
    slack = 0
    for k in range(4000):
        if k % 50 == 0:
            command = tuple(rng.uniform(-1.0, 1.0) * m for m in PARAMS.torque_max)
            human = tuple(rng.normal(0.0, 5.0, 2))
        state = pl.advance(PARAMS, state, command, human, 1e-3)
        out = pl.outputs(PARAMS, state)
        assert min(out.tension_flex + out.tension_ext) >= 0.0
        slack += sum(t == 0.0 for t in out.tension_flex + out.tension_ext)
        for i, d in enumerate(PARAMS.drives):
            assert out.cable_torque[i] == pytest.approx(d.pulley_radius * (out.tension_flex[i] - out.tension_ext[i]))
    assert slack > 0  # full torque exceeds 2 r T0: a strand went slack some of the time


def test_cable_transmission_is_linear_while_taut_and_half_as_stiff_once_slack():
    d = cb.SHOULDER_DRIVE
    small = 0.2 * d.slack_torque / d.stiffness
    f, e = cb.tensions(d, small, 0.0)
    assert f > 0 and e > 0
    assert cb.torque(d, f, e) == pytest.approx(d.stiffness * small)
    beyond = 2.0 * d.slack_torque / d.stiffness
    f1, e1 = cb.tensions(d, beyond, 0.0)
    f2, e2 = cb.tensions(d, beyond + 1e-4, 0.0)
    assert e1 == e2 == 0.0
    assert (cb.torque(d, f2, e2) - cb.torque(d, f1, e1)) / 1e-4 == pytest.approx(0.5 * d.stiffness)
    for tau in (-40.0, -24.0, -3.0, 0.0, 5.0, 23.9, 24.1, 38.0):
        assert cb.torque(d, *cb.tensions(d, cb.deflection_for(d, tau), 0.0)) == pytest.approx(tau)


def test_strain_energy_is_the_integral_of_the_cable_torque():
    d = cb.ELBOW_DRIVE
    deflections = np.linspace(-0.05, 0.05, 2001)  # through both slack thresholds (±0.015 rad)
    torques = [cb.torque(d, *cb.tensions(d, x, 0.0)) for x in deflections]
    integral = float(np.sum(np.diff(deflections) * (np.array(torques[1:]) + np.array(torques[:-1])) / 2.0))
    assert cb.strain_energy(d, 0.05) - cb.strain_energy(d, -0.05) == pytest.approx(integral, rel=1e-5)


def test_coulomb_friction_holds_the_motor_below_its_level():
    q = (0.0, 0.0)
    params = replace(PARAMS, drives=tuple(replace(d, damping=0.0) for d in PARAMS.drives))
    level = [cb.friction_level(d, d.pretension, d.pretension) for d in params.drives]
    state = pl.initial_state(params, q)
    # the links held still by their own stops would hide a moving motor: pin them with large inertia instead
    heavy = replace(params, arm=replace(params.arm, I1=1e6, I2=1e6))
    for _ in range(500):
        state = pl.advance(heavy, state, (0.8 * level[0], -0.8 * level[1]), (0.0, 0.0), 1e-3)
    assert state.motor_qd == (0.0, 0.0)
    assert state.motor_q == pytest.approx(q, abs=1e-12)
    for _ in range(200):
        state = pl.advance(heavy, state, (1.5 * level[0], -1.5 * level[1]), (0.0, 0.0), 1e-3)
    assert state.motor_q[0] > q[0] and state.motor_q[1] < q[1]


def test_motor_torque_saturates_at_the_limits():
    state = pl.initial_state(PARAMS, (0.5, 1.0))
    over = pl.advance(PARAMS, state, (500.0, -500.0), (0.0, 0.0), 1e-3)
    at = pl.advance(PARAMS, state, (PARAMS.torque_max[0], -PARAMS.torque_max[1]), (0.0, 0.0), 1e-3)
    assert over == at
    assert pl.saturate(PARAMS, (500.0, -500.0)) == (PARAMS.torque_max[0], -PARAMS.torque_max[1])


def test_hard_stops_hold_the_elbow_in_range():
    state = pl.initial_state(PARAMS, (0.5, 1.0))
    deepest = 0.0
    for _ in range(3000):
        state = pl.advance(PARAMS, state, (0.0, PARAMS.torque_max[1]), (0.0, 0.0), 1e-3)
        deepest = max(deepest, state.q[1] - PARAMS.joint_max[1])
    assert deepest < math.radians(2.0)
    assert abs(state.qd[1]) < 1e-3
    out = pl.outputs(PARAMS, state)
    assert out.stop_torque[1] < 0 and out.stop_torque[0] == 0.0


def test_step_returns_the_outputs_of_the_new_state():
    state = pl.initial_state(PARAMS, (0.5, 1.0))
    inputs = pl.PlantInputs(motor_torque=(3.0, 1.0), human_torque=(0.5, -0.2))
    outputs, new = pl.step(PARAMS, state, inputs, 1e-3)
    assert new == pl.advance(PARAMS, state, inputs.motor_torque, inputs.human_torque, 1e-3)
    assert outputs == pl.outputs(PARAMS, new, inputs.motor_torque)
