"""PVSED plant: VSA curve, energy, equilibrium, stiffness rate limit, saturation, stops, step-size stability."""

import math

import numpy as np
import pytest

from devices.sim.pvsed import plant as pl
from devices.sim.pvsed.patient import Subject, plant_params_for

DT = 1e-3


def run(params, state, inputs, seconds, dt=DT):
    outputs = None
    for _ in range(int(round(seconds / dt))):
        outputs, state = pl.step(params, state, inputs, dt)
    return outputs, state


def test_vsa_curve_end_points():
    assert pl.stiffness_from_pivot(0.0) == pytest.approx(16.95, abs=1e-12)
    assert pl.stiffness_from_pivot(math.radians(1440.0)) == pytest.approx(119.49, abs=1e-9)
    assert pl.L_P_MAX == pytest.approx(2.459, abs=5e-4)  # the paper's rounded pivot travel
    # beyond the screw's travel the curve saturates
    assert pl.stiffness_from_pivot(-1.0) == pytest.approx(16.95)
    assert pl.stiffness_from_pivot(1e3) == pytest.approx(119.49)


def test_vsa_curve_inverse_and_monotone():
    previous = -1.0
    for i in range(101):
        theta_2 = pl.THETA2_MAX * i / 100
        k = pl.stiffness_from_pivot(theta_2)
        assert k > previous
        previous = k
        assert pl.pivot_from_stiffness(k) == pytest.approx(theta_2, abs=1e-9)
    assert pl.pivot_from_stiffness(0.0) == 0.0
    assert pl.pivot_from_stiffness(500.0) == pytest.approx(pl.THETA2_MAX)


def test_default_params_match_the_paper_and_the_subject():
    params = plant_params_for(Subject())
    assert params.J_j == pytest.approx(0.53, abs=0.002)
    assert Subject().forearm_inertia == pytest.approx(0.08, abs=0.001)
    assert params.gravity_torque == pytest.approx(pl.PvsedParams().gravity_torque, abs=1e-3)
    assert set(params.nominal_model()) == {"J_j", "B_j", "J_1", "B_1", "gravity_torque"}


@pytest.mark.parametrize("stiffness", [pl.STIFFNESS_MIN, pl.STIFFNESS_MAX])
def test_energy_conserved_without_damping_actuation_and_gravity(stiffness):
    params = pl.with_changes(pl.PvsedParams(), B_j=0.0, B_1=0.0, gravity_torque=0.0)
    # zero total momentum (J_j ω_j + J_1 ω_1 = 0) so the pair oscillates in place, away from the stops
    state = pl.PvsedState(theta_j=1.0, omega_j=0.02, theta_1=1.1, omega_1=-0.02 * params.J_j / params.J_1,
                          theta_2=pl.pivot_from_stiffness(stiffness))
    inputs = pl.PvsedInputs(stiffness_setpoint=stiffness)
    e0 = pl.energy(params, state)
    worst = 0.0
    for _ in range(10):
        _, state = run(params, state, inputs, 0.5)
        worst = max(worst, abs(pl.energy(params, state) - e0) / e0)
    # RK4 at ω·dt ≈ 0.15 loses ~(ω dt)^6/144 per step: ≈ 1e-3 relative over 5 s at K_max
    assert worst < 2e-3
    assert 0.3 < state.theta_j < 2.0  # stayed away from the stops (energy test is about the smooth part)


def test_energy_never_increases_with_damping_only():
    params = pl.with_changes(pl.PvsedParams(), gravity_torque=0.0)
    state = pl.PvsedState(theta_j=1.0, omega_j=1.0, theta_1=1.2, omega_1=0.0, theta_2=pl.THETA2_MAX)
    inputs = pl.PvsedInputs(stiffness_setpoint=pl.STIFFNESS_MAX)
    energy = pl.energy(params, state)
    for _ in range(2000):
        _, state = pl.step(params, state, inputs, DT)
        e = pl.energy(params, state)
        assert e <= energy + 1e-12
        energy = e


def test_static_equilibrium_under_gravity_with_holding_torque():
    params = pl.PvsedParams()
    theta = math.radians(60.0)
    k = 50.0
    hold = params.gravity_torque * math.sin(theta)
    state = pl.PvsedState(theta_j=theta, theta_1=theta + hold / pl.stiffness_from_pivot(pl.pivot_from_stiffness(k)),
                          theta_2=pl.pivot_from_stiffness(k))
    inputs = pl.PvsedInputs(motor_torque=hold, stiffness_setpoint=k)
    outputs, end = run(params, state, inputs, 2.0)
    assert end.theta_j == pytest.approx(theta, abs=1e-9)
    assert end.omega_j == pytest.approx(0.0, abs=1e-9)
    assert outputs.spring_torque == pytest.approx(hold, abs=1e-9)


def test_holding_torque_pulls_the_link_to_its_equilibrium():
    params = pl.PvsedParams()
    theta = math.radians(60.0)
    hold = params.gravity_torque * math.sin(theta)
    state = pl.initial_state(params, math.radians(40.0), 50.0)
    _, end = run(params, state, pl.PvsedInputs(motor_torque=hold, stiffness_setpoint=50.0), 30.0)
    assert math.degrees(end.theta_j) == pytest.approx(60.0, abs=0.1)
    k = pl.stiffness_from_pivot(end.theta_2)
    assert k * (end.theta_1 - end.theta_j) == pytest.approx(hold, abs=0.02)


def test_without_torque_the_arm_falls_to_the_lower_stop():
    params = pl.PvsedParams()
    _, end = run(params, pl.initial_state(params, math.radians(90.0)), pl.PvsedInputs(), 10.0)
    # the unpowered frame keeps ringing a little (B_1 = 0.0021 is tiny): within 1° of the stop
    assert abs(math.degrees(end.theta_j)) < 1.0


def test_stiffness_rate_limit_respected():
    params = pl.PvsedParams()
    state = pl.initial_state(params, math.radians(30.0), pl.STIFFNESS_MIN)
    inputs = pl.PvsedInputs(stiffness_setpoint=pl.STIFFNESS_MAX)
    max_step = params.pivot_speed_max * DT
    max_dk = max(pl.stiffness_slope(x) for x in (0.0, pl.THETA2_MAX)) * max_step
    k_prev = pl.stiffness_from_pivot(state.theta_2)
    reached = None
    for i in range(1000):
        out, new = pl.step(params, state, inputs, DT)
        assert new.theta_2 - state.theta_2 <= max_step + 1e-12
        assert out.stiffness - k_prev <= max_dk + 1e-9
        assert out.stiffness >= k_prev  # monotone, no overshoot
        k_prev = out.stiffness
        state = new
        if reached is None and out.stiffness >= 0.99 * pl.STIFFNESS_MAX:
            reached = (i + 1) * DT
    assert reached is not None and 0.45 <= reached <= 0.7  # full range in ≈ 0.5 s, not faster
    assert k_prev <= pl.STIFFNESS_MAX + 1e-9
    # and back down: the set-point is clamped into the device range
    out, _ = pl.step(params, state, pl.PvsedInputs(stiffness_setpoint=-5.0), DT)
    assert out.theta_2_target == 0.0


def test_motor_torque_saturates():
    params = pl.PvsedParams()
    out, _ = pl.step(params, pl.initial_state(params), pl.PvsedInputs(motor_torque=100.0), DT)
    assert out.motor_torque == params.torque_max
    out, _ = pl.step(params, pl.initial_state(params), pl.PvsedInputs(motor_torque=-100.0), DT)
    assert out.motor_torque == -params.torque_max


def test_hard_stops_hold_against_full_torque():
    params = pl.PvsedParams()
    state = pl.initial_state(params, math.radians(100.0), pl.STIFFNESS_MAX)
    inputs = pl.PvsedInputs(motor_torque=params.torque_max, stiffness_setpoint=pl.STIFFNESS_MAX)
    worst = 0.0
    for _ in range(3000):
        _, state = pl.step(params, state, inputs, DT)
        worst = max(worst, state.theta_j)
        assert all(math.isfinite(v) for v in (state.theta_j, state.omega_j, state.theta_1, state.omega_1))
    assert math.degrees(worst - params.joint_max) < 5.0  # impact at ≈ 9 rad/s
    assert math.degrees(state.theta_j - params.joint_max) < 0.5  # resting: 40 N·m / stop stiffness
    assert abs(math.degrees(state.theta_1 - state.theta_j)) <= math.degrees(params.deflection_max) + 10.0


def _rk4_gain(z: complex) -> float:
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


@pytest.mark.parametrize("in_stops", [False, True])
def test_rk4_is_stable_at_max_stiffness_and_1khz(in_stops):
    params = pl.PvsedParams()
    modes = pl.linear_modes(params, pl.STIFFNESS_MAX, theta=0.0, in_stops=in_stops)
    fastest = max(abs(m) for m in modes)
    assert 140.0 < fastest < 300.0  # the frame-spring mode (≈ 152 rad/s, ≈ 250 in the stops)
    for mode in modes:
        assert _rk4_gain(mode * DT) <= 1.0 + 1e-12
    # RK4's own numerical dissipation on the fastest undamped mode: < 1e-5 per step
    assert _rk4_gain(1j * fastest * DT) > 1.0 - 1e-5


def test_free_swing_with_max_stiffness_stays_bounded_and_decays():
    params = pl.PvsedParams()
    state = pl.PvsedState(theta_j=math.radians(120.0), omega_j=3.0, theta_1=math.radians(100.0), omega_1=10.0,
                          theta_2=pl.THETA2_MAX)
    _, state = run(params, state, pl.PvsedInputs(stiffness_setpoint=pl.STIFFNESS_MAX), 20.0)
    assert abs(state.omega_j) < 0.05 and abs(state.omega_1) < 1.0


def test_advance_equals_the_reference_rk4():
    """The written-out RK4 of ``advance`` is the textbook RK4 over ``_derivatives``, step by step from the same
    states, also in the deflection and link end stops (only rounding may differ)."""
    params = pl.PvsedParams()
    rng = np.random.default_rng(3)
    state = pl.PvsedState(theta_j=math.radians(120.0), theta_1=math.radians(150.0))
    in_stops = 0
    for _ in range(3000):
        inputs = pl.PvsedInputs(motor_torque=float(rng.uniform(-45, 45)), stiffness_setpoint=float(rng.uniform(10, 130)),
                                human_torque=float(rng.uniform(-10, 10)))
        fast = pl.advance(params, state, inputs, 1e-3)
        slow = pl.reference_step(params, state, inputs, 1e-3)
        for name in ("theta_j", "omega_j", "theta_1", "omega_1", "theta_2"):
            assert getattr(fast, name) == pytest.approx(getattr(slow, name), rel=1e-12, abs=1e-12), name
        in_stops += (abs(slow.theta_1 - slow.theta_j) > params.deflection_max
                     or not params.joint_min <= slow.theta_j <= params.joint_max)
        state = slow
    assert in_stops > 100  # the random drive really exercised the end stops
