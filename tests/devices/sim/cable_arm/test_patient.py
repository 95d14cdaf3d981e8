"""Cable arm virtual patient: impairment grading, the "ppc" schedule in torque, sEMG and the joint strength
index, muscle split, spasticity, fatigue."""

import math
from dataclasses import replace

import numpy as np
import pytest

from controllers.emg import envelope, normalise
from controllers.musculoskeletal.elbow import ElbowModel, elbow_torques
from devices.sim.cable_arm import dynamics as dy
from devices.sim.cable_arm import patient as pt
from devices.sim.cable_arm import semg
from devices.sim.cable_arm import sim as S
from devices.sim.patient import emg

ORDER = ["healthy", "mild", "moderate", "severe", "flaccid"]


def rms_error_without_robot(profile, seconds=12.0, settle=7.0):
    """The patient alone on the compliant robot (zero motor torque), doing the task (the ellipse from 6 s)."""
    params = S.make_params(profile, "active")
    state = S.initial_state(params, np.random.default_rng(1))
    errors = []
    for k in range(int(seconds * 1000)):
        state = S.advance(params, state, (0.0, 0.0), 1e-3)
        if k >= settle * 1000 and k % 10 == 0:
            errors.append(S.tracking_error(S.observe(params, state)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_more_impairment_gives_a_larger_tracking_error_without_assistance():
    errors = [rms_error_without_robot(p) for p in ORDER]
    assert all(a < b for a, b in zip(errors, errors[1:])), errors
    assert errors[0] < 0.5 * errors[-1]


def pd_gravity(params, state, kp=(120.0, 60.0), kd=(8.0, 3.0)):
    """A joint PD on the published reference with gravity compensation from the coupled arm's model: the
    robot guides the arm along the task (what a position-dominant controller does)."""
    e = state.encoders
    r = S.reference(params, state)
    g = dy.gravity(params.plant.arm, *e.q)
    return tuple(g[i] + kp[i] * (r[i] - e.q[i]) + kd[i] * (r[2 + i] - e.qd[i]) for i in range(2))


@pytest.fixture(scope="module")
def ppc_run():
    """The PPC paper's 100 s run: passive until 48 s, active until 90 s, relaxed after; the robot guides."""
    params = S.make_params("moderate", "ppc")
    state = S.start_session(params, S.initial_state(params, np.random.default_rng(0)))
    activation, active_torque, elbow, error = [], [], [], []
    command = (0.0, 0.0)
    for k in range(100_000):
        if k % 2 == 0:  # 500 Hz control
            command = pd_gravity(params, state)
        state = S.advance(params, state, command, 1e-3)
        activation.append(state.patient_out.activation)
        if k % 10 == 0:
            active_torque.append(state.patient_out.active_torque)
            elbow.append(state.plant.q[1])
            error.append(S.tracking_error(S.observe(params, state)))
    rng = np.random.default_rng(5)
    raw, _ = semg.step(params.emg, semg.initial_state(params.emg, rng), np.array(activation), rng)
    u = normalise(envelope(raw.T, params.emg.rate_hz), [emg.mvc_envelope(params.emg)] * 4)
    return dict(params=params, u=u, active_torque=np.array(active_torque), elbow=np.array(elbow),
                error=np.array(error))


PHASES = {"passive": (10.0, 47.0), "active": (52.0, 89.0), "relaxed": (93.0, 100.0)}


def phase_mean(values, rate_hz, phase):
    lo, hi = PHASES[phase]
    return values[..., int(lo * rate_hz):int(hi * rate_hz)].mean(axis=-1)


def test_ppc_phases_show_in_the_patient_torque(ppc_run):
    tau = np.abs(ppc_run["active_torque"]).T  # (joint, sample) at 100 Hz
    passive, active, relaxed = (phase_mean(tau, 100.0, p) for p in PHASES)
    assert np.all(active > 3.0 * passive)
    assert np.all(active > 3.0 * relaxed)
    assert np.max(ppc_run["error"][1000:]) < 0.03  # the robot kept the arm on the task throughout


def test_ppc_phases_show_in_the_semg_envelopes(ppc_run):
    u = ppc_run["u"]  # (channel, sample) at 1 kHz: biceps, triceps, deltoid_anterior, deltoid_posterior
    passive, active, relaxed = (phase_mean(u, 1000.0, p) for p in PHASES)
    tone = ppc_run["params"].patient.arm.tone
    np.testing.assert_allclose(passive, tone, rtol=0.5)  # relaxed muscles: resting tone (and tremor)
    np.testing.assert_allclose(relaxed, passive, rtol=0.2)
    assert active[0] > 1.5 * passive[0]  # biceps: the patient holds up its forearm
    assert active[2] > 2.5 * passive[2]  # anterior deltoid: and its whole arm


def test_joint_strength_index_from_semg_rises_in_the_active_phase(ppc_run):
    """JSI (PPC eq. 21) of the elbow: torque from the two-muscle model on the conditioned sEMG, through the
    sigmoid around the run's median torque."""
    u, elbow = ppc_run["u"], ppc_run["elbow"]
    model = ElbowModel.for_subject(83.0, 0.47)
    times = np.arange(2.0, 100.0, 0.2)
    tau = np.array([elbow_torques(model, u[:2, int(t * 1000)], elbow[int(t * 100)]).tau_net for t in times])
    jsi = 1.0 / (1.0 + np.exp(-2.0 * (tau - np.median(tau))))
    mean = {p: jsi[(times >= lo) & (times < hi)].mean() for p, (lo, hi) in PHASES.items()}
    assert mean["active"] > 0.75
    assert mean["passive"] < 0.5 and mean["relaxed"] < 0.5


def test_activations_split_the_active_torque_into_agonist_and_antagonist():
    arm = pt.AffectedArm()
    for shoulder, elbow in [(5.0, -3.0), (-8.0, 2.0), (0.0, 0.0), (20.0, 10.0)]:
        biceps, triceps, anterior, posterior = pt.activations(arm, (shoulder, elbow))
        f, e = arm.tau_flex_max, arm.tau_ext_max
        assert (biceps - arm.tone) * f[1] - (triceps - arm.tone) * e[1] == pytest.approx(elbow)
        assert (anterior - arm.tone) * f[0] - (posterior - arm.tone) * e[0] == pytest.approx(shoulder)
        assert min(biceps, triceps, anterior, posterior) >= arm.tone
    assert pt.activations(arm, (500.0, -500.0)) == (1.0, 1.0, 1.0, 1.0)  # clipped


def patient_torque(arm, q=(0.6, 1.4), qd=(0.0, 0.0), session_time=60.0):
    params = pt.PatientParams(arm=arm)
    out, _ = pt.step(params, pt.PatientState(), 10.0, session_time, 10.0, (0.6, 1.4), q, qd, 1e-3)
    return out


def test_spasticity_resists_stretch_in_the_flexor_pattern():
    arm = pt.AffectedArm(impairment=1.0, spasticity=2.0, spasticity_threshold=0.1)
    still = patient_torque(arm).human_torque
    extending = patient_torque(arm, qd=(0.0, -1.0)).human_torque
    flexing = patient_torque(arm, qd=(1.0, 0.0)).human_torque
    # reflex b·(v − v_th) against the stretch, plus the passive damping −b_p·q̇
    assert extending[1] - still[1] == pytest.approx(2.0 * (1.0 - 0.1) + 0.3 * 1.0)  # elbow flexors: flexing
    assert flexing[0] - still[0] == pytest.approx(-2.0 * (1.0 - 0.1) - 0.5 * 1.0)  # shoulder extensors
    slow = patient_torque(arm, qd=(0.0, -0.05)).active_torque
    assert slow == pytest.approx((0.0, 0.0))  # below the threshold: no reflex


def test_flaccid_arm_is_only_its_passive_tissue():
    arm = pt.AffectedArm(impairment=1.0)
    q, qd = (0.6, 1.4), (0.3, -0.2)
    out = patient_torque(arm, q, qd)
    assert out.active_torque == (0.0, 0.0)
    assert out.human_torque == pytest.approx(pt.passive_torque(arm, q, qd))
    assert out.activation == (arm.tone,) * 4


def test_passive_participation_produces_no_voluntary_torque():
    arm = pt.AffectedArm(impairment=0.0, schedule=((0.0, 0.0), (48.0, 1.0)))
    assert patient_torque(arm, session_time=10.0).active_torque == (0.0, 0.0)
    assert patient_torque(arm, session_time=50.0).active_torque != (0.0, 0.0)


def test_fatigue_falls_with_effort_recovers_at_rest_and_a_session_rests_the_arm():
    params = S.make_params("severe", "active", fatigue_rate=0.05)  # fast fatigue: seconds instead of minutes
    state = S.initial_state(params, np.random.default_rng(0))
    fatigue = [state.patient.fatigue]
    for k in range(10_000):  # the robot holds nothing: the patient works hard
        state = S.advance(params, state, (0.0, 0.0), 1e-3)
        if k % 1000 == 999:
            fatigue.append(state.patient.fatigue)
    assert all(b < a for a, b in zip(fatigue[1:], fatigue[2:]))
    assert params.patient.arm.fatigue_floor <= fatigue[-1] < 0.9
    resting = S.SimParams(plant=params.plant, patient=replace(params.patient, arm=replace(
        params.patient.arm, schedule=((0.0, 0.0),))))
    tired = state.patient.fatigue
    for _ in range(2_000):  # passive: no effort, the recovery term only
        state = S.advance(resting, state, (0.0, 0.0), 1e-3)
    recovery = params.patient.arm.recovery_rate
    assert state.patient.fatigue == pytest.approx(1.0 - (1.0 - tired) * math.exp(-recovery * 2.0), abs=1e-4)
    rested = S.start_session(params, state)
    assert rested.patient.fatigue == 1.0
    assert rested.session_time == 0.0


def test_unknown_patient_parameter_is_named():
    with pytest.raises(ValueError, match="wobble"):
        S.make_params("mild", wobble=1.0)
    with pytest.raises(ValueError, match="unknown patient profile"):
        S.make_params("superhuman")
    with pytest.raises(ValueError, match="kp needs two values"):
        S.make_params("mild", kp=[1.0])
    assert S.make_params("mild", kp=[10.0, 5.0]).patient.arm.kp == (10.0, 5.0)
