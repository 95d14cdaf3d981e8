"""The composed TPI step in closed loop with the nominal PVSED plant (tests/controllers/pvsed_sim.py)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from controllers.tpi import TpiInputs, TpiParams, initial_state, reference_stiffness, step

from .pvsed_sim import curl, simulate

P = TpiParams()
DT = 1e-3


def hold(theta):
    return lambda t: (theta, 0.0)


def test_tracks_the_healthy_arm_without_human_torque():
    log = simulate(P, 4.0, curl)
    err = np.degrees(np.abs(log.theta_ref - log.theta_j))[300:]
    # what remains is the reference filter's lag on the curl: ~6 (w / p)^2 of its 50 deg amplitude
    w, p = 2 * math.pi / 4.0, P.reference_filter_bandwidth
    assert err.max() < 1.1 * 6 * (w / p) ** 2 * 50.0 + 0.05
    assert np.abs(log.tau_h_hat).max() < 0.05  # the sensorless estimate sees no human torque
    assert log.tpi.min() > 0.99 and set(log.mode) == {"patient_in_charge"}
    assert np.allclose(log.stiffness_setpoint, P.sigma_min, atol=0.01)  # TPI ~ 0.9999, not 1
    assert np.all(np.isfinite(log.motor_torque))


def loop_stiffness(K):
    """Static stiffness (N m/rad) of the backstepping position loop against a constant human torque, from
    the error equations of backstepping.py at rest: J_j (1 + k1 k2) e - K Ups = -tau_h with
    Ups = -c k1 e / (k3 + 1 / k4), c = K / (J_j w) the cross-term coefficient."""
    c = K / (P.J_j * P.motor_error_weight)
    return P.J_j * (1 + P.k1 * P.k2) + K * c * P.k1 / (P.k3 + 1 / P.k4)


def _push(mode, torque, duration=3.0):
    p = replace(P, forced_mode=mode)
    log = simulate(p, duration, hold(0.8), tau_h=lambda t, x: torque if t >= 0.5 else 0.0)
    deflection = log.theta_j[-1] - log.theta_ref[-1]
    return log, deflection


@pytest.mark.parametrize("torque", [3.0, -3.0])
def test_device_yields_in_the_direction_of_the_push(torque):
    log, deflection = _push("patient_in_charge", torque)
    assert math.copysign(1.0, deflection) == math.copysign(1.0, torque)
    assert log.tau_h_hat[-1] == pytest.approx(torque, abs=1e-3)
    # the admittance renders K^TPI = sigma_min, in series with the position loop
    expected = 1 / (1 / P.sigma_min + 1 / loop_stiffness(P.sigma_min))
    assert abs(torque / deflection) == pytest.approx(expected, rel=0.1)
    # the compliant reference is where the admittance puts it: theta_ref + tau / K_m
    assert log.theta_compliant[-1] - log.theta_ref[-1] == pytest.approx(torque / P.sigma_min, rel=0.02)


def test_robot_in_charge_is_stiffer_than_patient_in_charge():
    log_r, d_robot = _push("robot_in_charge", 3.0)
    _, d_patient = _push("patient_in_charge", 3.0)
    assert log_r.stiffness_setpoint[-1] == pytest.approx(P.k_max)
    assert 0 < d_robot < d_patient / 4
    assert 3.0 / d_robot == pytest.approx(1 / (1 / P.k_max + 1 / loop_stiffness(P.k_max)), rel=0.1)


def test_forced_mode_changes_ramp_the_stiffness():
    robot = replace(P, forced_mode="robot_in_charge")
    patient = replace(P, forced_mode="patient_in_charge")
    log = simulate(P, 3.0, curl, params_at=lambda t: robot if 0.5 <= t < 1.8 else patient)
    steps = np.diff(log.stiffness_setpoint)
    assert np.all(np.abs(steps) <= P.stiffness_rate_limit * DT * (1 + 1e-9))
    ramp = (P.k_max - P.sigma_min) / P.stiffness_rate_limit
    reached = log.t[np.argmax(log.stiffness_setpoint >= P.k_max - 1e-9)]
    assert reached == pytest.approx(0.5 + ramp, abs=0.01)
    assert log.stiffness_setpoint[-1] == pytest.approx(P.sigma_min)
    assert log.mode[int(1.0 / DT)] == "robot_in_charge" and log.mode[-1] == "patient_in_charge"


def test_poor_tracking_moves_through_the_three_modes():
    """A patient who resists the motion (a spring back to 0.2 rad): the error grows, TPI falls and the
    stiffness rises toward sigma_min + K_d."""
    K_d = 6.0
    log = simulate(P, 4.0, curl, tau_h=lambda t, x: -40.0 * (x[0] - 0.2), K_d=K_d)
    seen = set(log.mode)
    assert seen == {"patient_in_charge", "cooperation", "robot_in_charge"}
    err = np.abs(log.theta_ref - log.theta_j)
    robot = np.array([m == "robot_in_charge" for m in log.mode])
    assert np.degrees(err[robot]).min() > P.R_a
    assert log.stiffness_setpoint.max() > P.sigma_min + 0.5 * K_d
    assert log.stiffness_setpoint.min() >= P.sigma_min and log.stiffness_setpoint.max() <= P.k_max


def test_K_d_from_activations_or_precomputed_gives_the_same_step():
    inputs = TpiInputs(0.8, 0.1, 0.95, 0.1, 20.0, 0.9, 0.2, activation=(0.3, 0.05))
    a, sa = step(P, initial_state(P), inputs, DT)
    K_d = reference_stiffness(P, (0.3, 0.05), 0.9)
    b, sb = step(P, initial_state(P), inputs._replace(K_d=K_d), DT)
    assert a == b and sa == sb
    assert a.K_d == pytest.approx(K_d) and K_d > P.beta


def test_step_is_pure():
    s0 = initial_state(P)
    inputs = TpiInputs(0.5, 0.0, 0.6, 0.0, 18.0, 0.55, 0.1, K_d=4.0)
    out1, s1 = step(P, s0, inputs, DT)
    out2, s2 = step(P, s0, inputs, DT)
    assert out1 == out2 and s1 == s2 and s0 == initial_state(P)
    # the error is reported in degrees, the stiffness starts at sigma_min and is rate-limited
    assert out1.theta_error_deg == pytest.approx(math.degrees(0.05))
    assert abs(out1.stiffness_setpoint - P.sigma_min) <= P.stiffness_rate_limit * DT
    with pytest.raises(ValueError):
        step(P, s0, inputs._replace(stiffness=0.0), DT)


def test_params_for_subject_and_shared_stiffness_map():
    p = TpiParams.for_subject(70.0, 0.45)
    assert p.m_f == pytest.approx(P.m_f) and p.l_f == pytest.approx(P.l_f) and p.M_m == pytest.approx(P.M_m)
    q = TpiParams.for_subject(85.0, 0.48, alpha=8.0)
    assert q.m_f == pytest.approx(0.022 * 85) and q.l_f == pytest.approx(0.682 * 0.48)
    assert q.M_m == P.M_m == P.J_j  # the admittance renders the link-and-forearm inertia, not J_h alone
    assert q.elbow.alpha == 8.0 and q.elbow.sti_ref_torque == q.sti_ref_torque
    with pytest.raises(ValueError):
        TpiParams(forced_mode="bogus")


def test_paper_gains_leave_the_stiffness_without_effect():
    """Why the default k1, k2 differ from the paper's: with k1 = 0.68, k2 = 0.42 the position loop is only
    J_j (1 + k1 k2) ~ 0.7 N m/rad stiff, so even robot-in-charge (K = 119.49) lets a 3 N m push move the
    arm by a large angle; the defaults render about half of K_max (and all they can through the soft VSA
    at sigma_min, see TpiParams)."""
    paper = replace(P, k1=0.68, k2=0.42, forced_mode="robot_in_charge")
    log = simulate(paper, 3.0, hold(0.8), tau_h=lambda t, x: 3.0 if t >= 0.5 else 0.0)
    rendered_paper = 3.0 / (log.theta_j[-1] - log.theta_ref[-1])
    _, d_default = _push("robot_in_charge", 3.0)
    assert rendered_paper < 0.25 * P.k_max < 3.0 / d_default
