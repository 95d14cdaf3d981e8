"""The TPI law in closed loop with the PVSED simulator and its virtual patient (tests/controllers/closed_loop.py):
device node in lockstep, session loop (messages as objects: the codec path gives the same record, see
tests/controllers/simulate/test_codec_path.py); with one and two control periods of command latency
and with a session that starts in the middle of a curl.

Checked against the device's limits and the papers' equations, not against recorded numbers: no
protective stop; motor torque inside the 40 N m limit always and far below it most of the time; the
spring inside its 25 deg end stops; the sensorless estimate equal to the patient's true torque through the
estimator's own low-pass; the stiffness set-point equal to eq. 20 (rate-limited) on the logged TPI, K_d
and tau_h_hat; forced modes ordered like the paper's (robot-in-charge: K_max and the smaller error).
A longer run from the command line: ``python -m controllers.simulate --controller tpi --duration 60``.
"""

import math

import numpy as np
import pytest
from scipy import signal

from controllers.runtime.bindings import TpiOnPvsed
from controllers.tpi import calibrate_a, rate_limit, tpi_stiffness
from devices.node.node import DeviceNode
from devices.sim.pvsed.device import PvsedDevice

from controllers.simulate import patient_record, run as simulate

DEFLECTION_MAX = PvsedDevice.from_profile("moderate").params.plant.deflection_max


def run_session(profile, seconds, mode=None, **kw):
    r = simulate("tpi", "pvsed", patient=profile, seconds=seconds, mode=mode, **kw)
    r.error_deg = np.degrees(r.series["q_ref_0"] - r.series["q_0"])
    r.torque_max, r.velocity_max = r.info.torque_max[0], r.info.velocity_max[0]
    return r

PROFILES = ("mild", "moderate", "severe")
SCENARIOS = {  # lockstep from rest; later starts catch the arm mid-curl (the curl starts at 2 s, peaks at 4 s)
    "lockstep": dict(seconds=6.0),
    "delay 1, start mid-curl": dict(seconds=5.0, delay_periods=1, activate_at_s=2.6),
    "delay 2, start mid-curl": dict(seconds=5.0, delay_periods=2, activate_at_s=3.0),
}
_RUNS: dict = {}


def run(profile, scenario="lockstep", mode=None):
    key = (profile, scenario, mode)
    if key not in _RUNS:
        _RUNS[key] = run_session(profile, mode=mode, **SCENARIOS[scenario])
    return _RUNS[key]


def params():
    node = DeviceNode(PvsedDevice.from_profile("moderate"), "pvsed-1")
    return TpiOnPvsed().make_params({}, node.info, patient_record(node.info))


@pytest.mark.parametrize("scenario", list(SCENARIOS))
@pytest.mark.parametrize("profile", PROFILES)
def test_stable_within_the_device_limits(profile, scenario):
    r = run(profile, scenario)
    assert r.fault == "", f"faulted at {r.fault_t:.2f} s: {r.fault}"
    assert r.t[-1] - r.t[0] > SCENARIOS[scenario]["seconds"] - 0.1
    torque = np.abs(r.series["tau_cmd_0"])
    assert torque.max() <= r.torque_max + 1e-9
    assert np.percentile(torque, 99) < 0.25 * r.torque_max  # far from saturation nearly all the time
    assert np.abs(r.truth["deflection"]).max() < DEFLECTION_MAX  # never in the VSA's end stops
    assert np.abs(r.truth["omega"]).max() < 0.5 * r.velocity_max  # curls peak at ~1.1 rad/s
    # the sensorless estimate is the patient's torque through the estimator's low-pass (2nd-order
    # Butterworth at torque_filter_hz), and stays inside what the patient produces
    p = params()
    sos = signal.butter(2, p.torque_filter_hz, fs=500.0, output="sos")
    true = r.truth["true_tau_h"]
    low_passed, _ = signal.sosfilt(sos, true, zi=signal.sosfilt_zi(sos) * true[0])
    tau_h = r.series["tau_h_0"]
    assert np.sqrt(np.mean((tau_h - low_passed) ** 2)) < 0.3
    assert true.min() - 1.0 < tau_h.min() and tau_h.max() < true.max() + 1.0
    assert np.abs(r.error_deg).mean() < 10.0


def test_ten_curls_of_the_severe_patient_with_latency():
    """Long enough for the virtual patient to tire (its fatigue state) and for slow drifts to show."""
    r = run_session("severe", 40.0, delay_periods=2, activate_at_s=3.0)
    assert r.fault == "", f"faulted at {r.fault_t:.2f} s: {r.fault}"
    torque = np.abs(r.series["tau_cmd_0"])
    assert torque.max() < 0.5 * r.torque_max and np.percentile(torque, 99) < 0.25 * r.torque_max
    assert np.abs(r.truth["deflection"]).max() < DEFLECTION_MAX
    first, last = r.t < r.t[0] + 20.0, r.t > r.t[-1] - 20.0  # same phase of the curl (period 4 s)
    assert np.abs(r.error_deg[last]).mean() < 1.5 * np.abs(r.error_deg[first]).mean()


@pytest.mark.parametrize("profile", PROFILES)
def test_a_mid_curl_start_is_bumpless(profile):
    r = run(profile, "delay 2, start mid-curl")
    s = r.series
    assert abs(math.degrees(s["q_ref_0"][0] - s["q_0"][0])) > 5.0  # the arms are apart at the start
    assert s["q_cmd_0"][0] == pytest.approx(s["q_0"][0], abs=1e-12)  # the reference starts at the arm
    first = r.t < r.t[0] + 0.5
    assert np.abs(s["tau_cmd_0"][first]).max() < 0.3 * r.torque_max
    # and joins the healthy arm within the catch-up (|offset| <= 30 deg at <= 30 deg/s)
    late = r.t > r.t[0] + 2.5
    assert np.abs(r.error_deg[late]).mean() < 10.0


@pytest.mark.parametrize("profile", PROFILES)
def test_stiffness_is_the_tpi_law(profile):
    """The set-point is eq. 20 on the logged TPI, K_d and tau_h_hat, rate-limited; it stays at sigma_min while
    the patient tracks (|theta_e| < R_a) and rises toward sigma_min + K_d when the error grows."""
    r, p = run(profile), params()
    s = r.series
    target = [tpi_stiffness(float(tpi), float(K_d), p.elbow.stiffness_from_torque(float(tau)), p.sigma_min, p.k_max)
              for tpi, K_d, tau in zip(s["tpi"], s["stiffness_ref_0"], s["tau_h_0"])]
    replayed = [s["stiffness_0"][0]]
    for k in target[1:]:
        replayed.append(rate_limit(replayed[-1], k, p.stiffness_rate_limit, 1 / 500))
    assert np.allclose(replayed, s["stiffness_0"], atol=1e-6)
    err = np.abs(r.error_deg)
    # TPI = 1/2 where a h K_d = R_a, i.e. |theta_e| = sqrt(R_a^2 + R_a / (a K_d)) (~7 deg for K_d ~ 5)
    a = calibrate_a(p.R_a, p.R_p, p.K_d_min)
    half = math.sqrt(p.R_a ** 2 + p.R_a / (a * np.mean(s["stiffness_ref_0"])))
    tracking, lost = err < p.R_a, err > half + 1.0
    assert tracking.mean() > 0.3 and lost.mean() > 0.02
    K = s["stiffness_0"]
    assert np.median(K[tracking]) < p.sigma_min + 0.05
    assert np.mean(K[lost]) > p.sigma_min + 0.5 * np.mean(s["stiffness_ref_0"][lost])
    assert np.corrcoef(err, K)[0, 1] > 0.5


def test_forced_modes_order_the_error_like_the_paper():
    """Paper: patient-in-charge keeps K = 16.95 with the larger error, robot-in-charge K = 119.49 with the
    smaller one (10.85 vs 3.92 deg on its hardware)."""
    patient, robot = run("moderate", mode="patient_in_charge"), run("moderate", mode="robot_in_charge")
    p = params()
    for r, mode in ((patient, "patient_in_charge"), (robot, "robot_in_charge")):
        assert r.fault == "" and set(r.modes) == {mode}
    assert np.allclose(patient.series["stiffness_0"], p.sigma_min)
    ramped = robot.t > robot.t[0] + (p.k_max - p.sigma_min) / p.stiffness_rate_limit + 0.2
    assert np.all(robot.series["stiffness_measured_0"][ramped] > p.k_max - 1.0)
    e_patient, e_robot = np.abs(patient.error_deg).mean(), np.abs(robot.error_deg).mean()
    assert e_robot < 0.6 * e_patient
    assert np.percentile(np.abs(robot.series["tau_cmd_0"]), 99) < 0.25 * robot.torque_max
