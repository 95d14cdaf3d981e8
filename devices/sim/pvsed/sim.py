"""The PVSED simulator as one pure step: plant + affected arm + sensors, at the physics rate.

``sim_step(params, state, actuation, dt, rng) -> (outputs, state)``. The healthy arm is open loop (a
function of time), so its sEMG is synthesised block-wise by ``emg.py`` from ``patient.healthy_activation``
and its IMU is sampled here. Noise comes only from the ``rng`` passed in: the same seed and the same call
sequence give the same run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from devices.sim.pvsed import patient as pt
from devices.sim.pvsed import plant as pl
from devices.sim.patient.emg import EmgParams
from devices.sim.pvsed.sensors import ImuParams, ImuState, imu_initial_state, imu_step, quantise


@dataclass(frozen=True)
class SimParams:
    plant: pl.PvsedParams
    patient: pt.PatientParams
    imu: ImuParams = field(default_factory=ImuParams)
    emg: EmgParams = field(default_factory=EmgParams)
    profile: str = "custom"


def make_params(profile: str = "moderate", load_kg: float = 0.0, imu_rate_hz: float = 200.0,
                emg: EmgParams | None = None, **affected_overrides) -> SimParams:
    """Simulator parameters of a named patient profile (see ``profiles.py``)."""
    from devices.sim.pvsed.profiles import patient_params

    patient = patient_params(profile, load_kg, **affected_overrides)
    return SimParams(plant=pt.plant_params_for(patient.subject), patient=patient,
                     imu=ImuParams(rate_hz=imu_rate_hz), emg=emg or EmgParams(), profile=profile)


class SimState(NamedTuple):
    t: float
    plant: pl.PvsedState
    affected: pt.AffectedState
    imu_arm: ImuState
    imu_ref: ImuState
    human_torque: float = 0.0
    motor_torque: float = 0.0
    session_t0: float = 0.0  # device time (s) of the activation that started the session

    @property
    def session_time(self) -> float:
        """Time since the session started (s): the clock of the behaviour schedule."""
        return self.t - self.session_t0


class Actuation(NamedTuple):
    """motor_torque τ_1 (N·m) and stiffness set-point (N·m/rad) for one physics step."""

    motor_torque: float = 0.0
    stiffness: float = pl.STIFFNESS_MIN


class SimOutputs(NamedTuple):
    """Sensor readings (what the device publishes) and the true values behind them (diagnostics).

    q, qd: affected-arm IMU on the output link (rad, rad/s); motor_q: θ_1 encoder (rad); motor_qd (rad/s,
    drive's velocity estimate, no noise model); stiffness K (N·m/rad); theta_2 (rad); interaction: torque
    the VSA transmits, K(θ_1 − θ_j) plus its deflection end stops (N·m); ref_q, ref_qd: healthy-arm IMU. true_*: noise-free values; human_torque τ_h.
    """

    t: float
    q: float
    qd: float
    motor_q: float
    motor_qd: float
    stiffness: float
    theta_2: float
    interaction: float
    ref_q: float
    ref_qd: float
    true_theta: float
    true_omega: float
    true_ref: float
    human_torque: float
    motor_torque: float


def initial_state(params: SimParams, rng: np.random.Generator) -> SimState:
    """Both arms at rest at the curl's low angle, the device compliant (minimum stiffness)."""
    theta0 = params.patient.task.theta_low
    plant = pl.initial_state(params.plant, theta0, pl.STIFFNESS_MIN)
    affected = pt.affected_initial_state(params.patient, rng)
    ref = pt.curl_reference_scalar(params.patient.task, 0.0)
    return SimState(t=0.0, plant=plant, affected=affected,
                    imu_arm=imu_initial_state(params.imu, plant.theta_j, plant.omega_j, rng),
                    imu_ref=imu_initial_state(params.imu, ref[0], ref[1], rng))


def observe(params: SimParams, state: SimState) -> SimOutputs:
    """The sensor readings held in ``state`` (no noise is drawn here)."""
    p = state.plant
    k = pl.stiffness_from_pivot(p.theta_2)
    ref = pt.curl_reference_scalar(params.patient.task, state.t)
    return SimOutputs(
        t=state.t, q=state.imu_arm.angle, qd=state.imu_arm.rate, motor_q=quantise(p.theta_1),
        motor_qd=p.omega_1, stiffness=k, theta_2=p.theta_2, interaction=pl.spring_torque(params.plant, p),
        ref_q=state.imu_ref.angle, ref_qd=state.imu_ref.rate, true_theta=p.theta_j, true_omega=p.omega_j,
        true_ref=ref[0], human_torque=state.human_torque, motor_torque=state.motor_torque)


def advance(params: SimParams, state: SimState, actuation: Actuation, dt: float,
            rng: np.random.Generator) -> SimState:
    """Advance the device and the patient by dt; sample the IMUs when an update is due (no outputs: the
    device node reads them once per control period with :func:`observe`)."""
    human, affected = pt.affected_step(params.patient, state.affected, state.t, state.plant.theta_j,
                                       state.plant.omega_j, dt, session_time=state.session_time)
    plant = pl.advance(params.plant, state.plant,
                       pl.PvsedInputs(motor_torque=actuation.motor_torque, stiffness_setpoint=actuation.stiffness,
                                      human_torque=human.human_torque), dt)
    t = state.t + dt
    imu_arm = imu_step(params.imu, state.imu_arm, t, plant.theta_j, plant.omega_j, rng)
    if t + 1e-9 >= state.imu_ref.next_update:
        ref = pt.curl_reference_scalar(params.patient.task, t)
        imu_ref = imu_step(params.imu, state.imu_ref, t, ref[0], ref[1], rng)
    else:
        imu_ref = state.imu_ref
    torque_max = params.plant.torque_max
    return SimState(t=t, plant=plant, affected=affected, imu_arm=imu_arm, imu_ref=imu_ref,
                    human_torque=human.human_torque,
                    motor_torque=min(max(actuation.motor_torque, -torque_max), torque_max),
                    session_t0=state.session_t0)


def sim_step(params: SimParams, state: SimState, actuation: Actuation, dt: float,
             rng: np.random.Generator) -> tuple[SimOutputs, SimState]:
    """:func:`advance`, then the sensor readings of the new state."""
    new = advance(params, state, actuation, dt, rng)
    return observe(params, new), new


def start_session(params: SimParams, state: SimState) -> SimState:
    """A session starts now: the behaviour schedule restarts and the arm is rested (fatigue 1). The healthy
    arm's curls carry on where they are, so that no sensor jumps."""
    return state._replace(session_t0=state.t, affected=state.affected._replace(fatigue=1.0))


def tracking_error(outputs: SimOutputs) -> float:
    """θ_ref − θ_j (rad), noise-free."""
    return outputs.true_ref - outputs.true_theta


__all__ = ["SimParams", "SimState", "SimOutputs", "Actuation", "make_params", "initial_state", "observe",
           "advance", "sim_step", "start_session", "tracking_error"]
