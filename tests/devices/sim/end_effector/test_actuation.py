"""End-effector cylinders: pressure lag, supply saturation, compressibility; stick–slip friction."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from devices.sim.end_effector import plant as pl
from devices.sim.end_effector import pneumatic as pn
from devices.sim.end_effector.friction import friction_impulse, stribeck_bound

DT = 1e-3


# --- pneumatic --------------------------------------------------------------------------------------


@pytest.mark.parametrize("cylinder", [pn.SHOULDER, pn.ELBOW], ids=["shoulder", "elbow"])
def test_pressure_step_response_has_the_stated_time_constant(cylinder):
    command = 0.5 * cylinder.torque_max
    state, torques = pn.CylinderState(), []
    for _ in range(int(10 * cylinder.time_constant / DT)):
        state = pn.advance(cylinder, state, command, 0.0, DT)
        torques.append(pn.torque(cylinder, state))
    t = DT * np.arange(1, len(torques) + 1)
    assert torques[-1] == pytest.approx(command, rel=1e-4)
    t63 = t[np.argmax(np.asarray(torques) >= (1.0 - math.exp(-1.0)) * command)]
    assert abs(t63 - cylinder.time_constant) <= DT + 1e-9
    # first order: log of the remaining error falls linearly with slope −1/T
    slope = np.polyfit(t[:50], np.log(1.0 - np.asarray(torques[:50]) / command), 1)[0]
    assert slope == pytest.approx(-1.0 / cylinder.time_constant, rel=1e-6)


def test_torque_saturates_at_the_supply_pressure():
    c = pn.SHOULDER
    assert c.torque_max == pytest.approx(20.0 * 0.6)
    state = pn.CylinderState()
    for _ in range(500):
        state = pn.advance(c, state, -1000.0, 0.0, DT)
    assert pn.torque(c, state) == pytest.approx(-c.torque_max)
    pa, pb = pn.chamber_pressures(c, state)
    assert 0.0 <= pa <= c.supply_mpa and 0.0 <= pb <= c.supply_mpa and pb - pa == pytest.approx(c.supply_mpa)


def test_vane_motion_compresses_the_chambers_and_the_valve_relaxes_it():
    """With no command, turning the vane builds a pressure difference against the motion (a spring,
    k_τ·γ per rad while fast), which the valve's loop takes out again with T_p."""
    c = pn.SHOULDER
    state = pn.CylinderState()
    for _ in range(5):  # a 5 ms move at 1 rad/s
        state = pn.advance(c, state, 0.0, 1.0, DT)
    assert pn.torque(c, state) < 0
    assert pn.torque(c, state) == pytest.approx(-c.torque_per_mpa * c.compressibility * 0.005, rel=0.1)
    held = pn.torque(c, state)
    for _ in range(int(3 * c.time_constant / DT)):
        state = pn.advance(c, state, 0.0, 0.0, DT)
    assert abs(pn.torque(c, state)) < 0.06 * abs(held)


# --- friction ---------------------------------------------------------------------------------------


def robot(**changes) -> pl.ArmParams:
    return replace(pl.ArmParams(endpoint_mass_x=0.46, endpoint_mass_y=0.40), **changes)


def run(params, state, inputs, seconds):
    trace = []
    for _ in range(int(round(seconds / DT))):
        out, state = pl.step(params, state, inputs, DT)
        trace.append((state, out))
    return state, trace


def test_torque_below_static_friction_does_not_move_the_joints():
    p = robot()
    start = pl.ArmState(0.8, 1.6, 0.0, 0.0)
    end, _ = run(p, start, pl.ArmInputs(0.95 * p.static_1, -0.95 * p.static_2), 2.0)
    assert end == start  # not a creep: exactly still


def test_torque_above_static_friction_moves_the_joint():
    p = robot()
    start = pl.ArmState(0.8, 1.6, 0.0, 0.0)
    end, trace = run(p, start, pl.ArmInputs(1.05 * p.static_1, 0.0), 0.2)
    assert end.q1 > start.q1 + 0.01 and end.w1 > 0.1
    # once sliding, the friction is the Stribeck value against the motion, not more
    _, out = trace[-1]
    assert -p.static_1 <= out.friction1 < -p.coulomb_1 * 0.99


def test_friction_opposes_motion_and_only_dissipates():
    p = robot()
    rng = np.random.default_rng(7)
    state = pl.ArmState(0.8, 1.6, 0.0, 0.0)
    for k in range(4000):
        if k % 200 == 0:
            inputs = pl.ArmInputs(*rng.uniform(-2, 2, 2), *rng.uniform(-5, 5, 2))
        out, new = pl.step(p, state, inputs, DT)
        assert out.friction1 * new.w1 <= 1e-15 and out.friction2 * new.w2 <= 1e-15
        assert abs(out.friction1) <= p.static_1 * (1 + 1e-12) and abs(out.friction2) <= p.static_2 * (1 + 1e-12)
        state = new


def test_friction_impulse_is_the_minimum_of_the_kinetic_energy_over_the_box():
    """Against a general-purpose bounded minimiser on random cases (sticking, sliding, mixed)."""
    rng = np.random.default_rng(8)
    for _ in range(60):
        a = rng.normal(size=(2, 2))
        m = a @ a.T + 0.01 * np.eye(2)
        v = rng.normal(scale=0.01, size=2)
        bounds = rng.uniform(0.0, 0.01, 2)
        w = np.linalg.inv(m)

        def cost(lam):
            u = v + w @ lam
            return 0.5 * u @ m @ u

        ref = minimize(cost, np.zeros(2), bounds=[(-bounds[0], bounds[0]), (-bounds[1], bounds[1])],
                       method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-13})
        got = friction_impulse(m[0, 0], m[0, 1], m[1, 1], v[0], v[1], bounds[0], bounds[1])
        assert cost(np.array(got)) <= ref.fun + 1e-12
        assert abs(got[0]) <= bounds[0] * (1 + 1e-12) and abs(got[1]) <= bounds[1] * (1 + 1e-12)


def test_stribeck_curve_falls_from_static_to_coulomb():
    assert stribeck_bound(1.0, 0.7, 0.05, 0.0) == 1.0
    speeds = np.linspace(1e-4, 0.5, 50)
    values = [stribeck_bound(1.0, 0.7, 0.05, s) for s in speeds]
    assert np.all(np.diff(values) <= 0) and values[-1] == pytest.approx(0.7, abs=1e-12)


def test_slow_drive_through_a_spring_crawls_in_stick_slip_cycles():
    """The classic stick–slip rig: the shoulder dragged through a spring from an anchor moving slower than
    the Stribeck velocity sticks, breaks away when the spring reaches the static friction, slips, sticks
    again. No chattering: each stick lasts many steps with the velocity exactly zero."""
    p = robot(static_2=10.0, coulomb_2=10.0)  # the elbow held, the shoulder alone
    k, v_anchor = 20.0, 0.03  # N·m/rad, rad/s
    state = pl.ArmState(0.8, 1.6, 0.0, 0.0)
    anchor, stuck, breakaway_torques = state.q1, [], []
    for _ in range(int(6.0 / DT)):
        anchor += v_anchor * DT
        spring = k * (anchor - state.q1)
        was_stuck = state.w1 == 0.0
        state = pl.advance(p, state, pl.ArmInputs(spring, 0.0), DT)
        if was_stuck and state.w1 != 0.0:
            breakaway_torques.append(spring)
        stuck.append(state.w1 == 0.0)
    stuck = np.asarray(stuck)
    runs = np.diff(np.flatnonzero(np.diff(stuck.astype(int)) != 0))
    assert len(breakaway_torques) >= 3
    # breakaway when the spring just exceeds static friction: within its growth per step (k·v·dt) plus the
    # viscous drag of the velocity the half step would reach (b·a·dt/2), together 0.3 %
    assert all(p.static_1 < torque < 1.003 * p.static_1 for torque in breakaway_torques)
    assert runs.min() > 50  # stick and slip phases last tens of ms, no flipping step to step
