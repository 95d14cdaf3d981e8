"""The end-effector simulator as one pure step: cylinders + arm + affected arm + sensors, at the physics rate.

``advance(params, state, command, dt, noise) -> state`` and ``sim_step(...) -> (outputs, state)``;
``observe(params, state)`` gives the sensor readings of a state (the device reads them once per control
period). Noise comes only from the ``noise`` stream passed in (``sensors.NormalStream``, standard normals):
the same seed and the same call sequence give the same run.

One physics tick, from the state at time t:
1. each cylinder's pressure difference moves toward the command's (``pneumatic``), torque k_τ·Δp;
2. the arm integrates over dt with those torques and the patient's force F_arm(t) held (``plant``). The
   patient's arm mass M_0 = diag(0.21, 0.15) kg moves with the handle: it is part of the plant's endpoint
   mass (handle 0.25 kg + M_0 → diag(0.46, 0.40) kg), and F_arm is the rest of the arm's force;
3. every ``patient_period_s`` (2 ms, 500 Hz) the patient's state (fatigue, strength lag) advances and its
   force at t + dt is computed from the new handle position and velocity (``patient.affected_step``);
   in between it is held. Human motor control and the arm's passive impedance have bandwidths of a few
   Hz — the fastest term, the intrinsic damping B_0 = 25 N·s/m on the ≈ 0.56 kg at the handle, has a rate of
   45 s⁻¹, i.e. 0.09 per update, and the stiffness ω ≈ 30 rad/s, 0.06 rad per update — so the physics
   at 1 kHz gains nothing from a faster patient, which is a quarter of the cost of a tick;
4. the sensors sample t + dt: encoders, velocity estimates, and the handle force sensor, which sits
   between the hand and the handle and so reads F_arm − M_0·Ẍ (Ẍ the handle's mean acceleration over
   the step, ΔẊ/dt), plus noise. In steady motion that is the patient's force; when the robot sticks,
   the hand's mass stopping with the handle shows as a short inertial spike.

The healthy arm is open loop (its circle and activities are functions of time), so it needs no state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from devices.sim.end_effector import kinematics as kin
from devices.sim.end_effector import muscles
from devices.sim.end_effector import patient as pt
from devices.sim.end_effector import plant as pl
from devices.sim.end_effector import pneumatic as pn
from devices.sim.end_effector.sensors import SensorParams, SensorState, count
from devices.sim.end_effector.task import circle
from devices.sim.patient.emg import EmgParams

CHANNELS = tuple(f"{side}_{m}" for side in ("healthy", "affected") for m in muscles.MUSCLES)
HANDLE_MASS = 0.25  # kg, handle with its force sensor (assumed)


@dataclass(frozen=True)
class SimParams:
    arm: pl.ArmParams
    patient: pt.PatientParams
    healthy: muscles.HealthyActivity  # the healthy arm's activities over time (a precomputed table)
    shoulder: pn.CylinderParams = pn.SHOULDER
    elbow: pn.CylinderParams = pn.ELBOW
    sensors: SensorParams = field(default_factory=SensorParams)
    emg: EmgParams = field(default_factory=lambda: EmgParams(channels=CHANNELS))
    handle_mass: float = HANDLE_MASS
    profile: str = "custom"
    schedule: str = "custom"
    patient_period_s: float = 0.002

    def __post_init__(self) -> None:
        if not self.patient_period_s > 0:
            raise ValueError(f"patient_period_s = {self.patient_period_s} must be positive")

    @property
    def torque_max(self) -> tuple[float, float]:
        return self.shoulder.torque_max, self.elbow.torque_max

    @cached_property
    def constants(self) -> tuple[float, ...]:
        """Per-tick constants of :func:`advance`: per cylinder k_τ, p_s, γ·T_p, T_p; L1, L2; the encoder's
        count angle, the velocity filter's time constant, the force noise; the patient's endpoint mass."""
        sh, el, sp = self.shoulder, self.elbow, self.sensors
        return (sh.torque_per_mpa, sh.supply_mpa, sh.compressibility * sh.time_constant, sh.time_constant,
                el.torque_per_mpa, el.supply_mpa, el.compressibility * el.time_constant, el.time_constant,
                self.arm.L1, self.arm.L2, sp.count_angle, sp.velocity_time_constant, sp.force_noise_n,
                *self.patient.impedance.mass)


def arm_params_with_patient(arm: pl.ArmParams, handle_mass: float, impedance: pt.Impedance) -> pl.ArmParams:
    """The robot's arm with the handle and the patient's endpoint mass at its tip."""
    from dataclasses import replace

    return replace(arm, endpoint_mass_x=handle_mass + impedance.mass[0], endpoint_mass_y=handle_mass + impedance.mass[1])


class SimState(NamedTuple):
    """Everything that evolves (a NamedTuple: immutable and cheap at the physics rate).

    t: device time (s); session_t0: device time of the activation that started the session (s);
    arm: joints; dp1, dp2: cylinder pressure differences (MPa); affected: the patient's arm; force: its
    force on the handle, held since its last update; effort: of its drive then; sensors: the readings at t;
    tau1, tau2: cylinder torques applied over the last step (N·m); vx, vy: the handle's velocity at t
    (m/s); patient_t: device time of the patient's last update (s).
    """

    t: float
    session_t0: float
    arm: pl.ArmState
    dp1: float
    dp2: float
    affected: pt.AffectedState
    force: pt.ArmForce
    effort: float
    sensors: SensorState
    tau1: float = 0.0
    tau2: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    patient_t: float = 0.0

    @property
    def session_time(self) -> float:
        """Time since the session started (s): the clock of the behaviour schedule."""
        return self.t - self.session_t0


class Command(NamedTuple):
    """Torque commands of the two cylinders (N·m) for one physics step."""

    tau1: float = 0.0
    tau2: float = 0.0


class SimOutputs(NamedTuple):
    """Sensor readings (what the device publishes) and the true values behind them (diagnostics).

    q, qd: encoder angles (rad) and velocity estimates (rad/s); force: handle force sensor [Fx, Fy, Fz] (N,
    hand on handle, base frame, z up); ref_q, ref_qd: the healthy hand's circle in joint space; true_q,
    true_qd; handle, intended, target: handle / affected arm's intended / task positions (m);
    arm_force: the patient's force on the handle (N, noise-free, x y z); cylinder_torque (N·m);
    chamber_pressure: ((p_a, p_b) shoulder, (p_a, p_b) elbow) MPa gauge; strength, fatigue.
    """

    t: float
    q: tuple[float, float]
    qd: tuple[float, float]
    force: tuple[float, float, float]
    ref_q: tuple[float, float]
    ref_qd: tuple[float, float]
    true_q: tuple[float, float]
    true_qd: tuple[float, float]
    handle: tuple[float, float]
    intended: tuple[float, float]
    target: tuple[float, float]
    arm_force: tuple[float, float, float]
    cylinder_torque: tuple[float, float]
    chamber_pressure: tuple[tuple[float, float], tuple[float, float]]
    strength: float
    fatigue: float


def initial_state(params: SimParams, rng: np.random.Generator) -> SimState:
    """The handle at the circle's start, at rest, cylinders unpressurised, the patient rested."""
    x, y = circle(params.patient.task, 0.0)[:2]
    q1, q2 = kin.inverse(params.arm.L1, params.arm.L2, x, y)
    arm = pl.ArmState(q1, q2, 0.0, 0.0)
    affected = pt.affected_initial_state(params.patient, rng)
    force, effort = pt.arm_force(params.patient, affected, 0.0, x, y, 0.0, 0.0)
    s = params.sensors
    sensors = SensorState(count(s, q1), count(s, q2), 0.0, 0.0, force.fx, force.fy, force.fz)
    return SimState(t=0.0, session_t0=0.0, arm=arm, dp1=0.0, dp2=0.0, affected=affected, force=force,
                    effort=effort, sensors=sensors)


def advance(params: SimParams, state: SimState, command: Command, dt: float, noise) -> SimState:
    """The state after dt (see the module docstring for the order of one tick). ``noise.triple()`` → three
    N(0, 1) numbers (``sensors.NormalStream``).

    Written with locals from ``SimParams.constants`` and tuple unpacking: it runs at the physics rate."""
    (k1, ps1, g1, tc1, k2, ps2, g2, tc2, l1, l2, angle, tv, sigma, mx, my) = params.constants
    t, session_t0, a0, dp1, dp2, affected, force, effort, sensors, _, _, vx0, vy0, patient_t = state
    exp = math.exp
    w1, w2 = a0.w1, a0.w2
    # 1. cylinders (pneumatic.advance written out): Δp → its set-point, compressed by the vane's motion
    tau1, tau2 = command
    target = min(max(tau1 / k1, -ps1), ps1) - g1 * w1
    dp1 = target + (dp1 - target) * exp(-dt / tc1)
    dp1 = -ps1 if dp1 < -ps1 else (ps1 if dp1 > ps1 else dp1)
    target = min(max(tau2 / k2, -ps2), ps2) - g2 * w2
    dp2 = target + (dp2 - target) * exp(-dt / tc2)
    dp2 = -ps2 if dp2 < -ps2 else (ps2 if dp2 > ps2 else dp2)
    tau1, tau2 = k1 * dp1, k2 * dp2
    # 2. arm, the patient's force held over the step
    a1 = pl.advance_with_friction(params.arm, a0, pl.ArmInputs(tau1, tau2, force[0], force[1]), dt)[0]
    t += dt
    # 3. the patient at t + dt, when its update is due
    q1, q2, v1, v2 = a1
    q12 = q1 + q2
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q12), math.cos(q12)
    vx = (-l1 * s1 - l2 * s12) * v1 - l2 * s12 * v2
    vy = (l1 * c1 + l2 * c12) * v1 + l2 * c12 * v2
    elapsed = t - patient_t
    if elapsed >= params.patient_period_s - 1e-9:
        force, effort, affected = pt.affected_step(params.patient, affected, effort, t, t - session_t0,
                                                   l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, vx, vy, elapsed)
        patient_t = t
    # 4. sensors at t + dt: encoders, velocity estimate, force of the hand on the handle F − M_0·Ẍ
    n1, n2 = round(q1 / angle), round(q2 / angle)
    count1, count2, qd1, qd2 = sensors[:4]
    alpha = 1.0 - exp(-dt / tv)
    qd1 += alpha * ((n1 - count1) * angle / dt - qd1)
    qd2 += alpha * ((n2 - count2) * angle / dt - qd2)
    fx, fy, fz = force[:3]
    nx, ny, nz = noise.triple()
    sensors = SensorState(n1, n2, qd1, qd2, fx - mx * (vx - vx0) / dt + sigma * nx, fy - my * (vy - vy0) / dt + sigma * ny,
                          fz + sigma * nz)
    return SimState(t, session_t0, a1, dp1, dp2, affected, force, effort, sensors, tau1, tau2, vx, vy, patient_t)


def reference(params: SimParams, t: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The healthy hand's circle at t in the robot's joints: (q1, q2) rad, (q̇1, q̇2) rad/s
    (``kinematics.inverse`` and ``joint_velocity``, written out: it runs every control period)."""
    x, y, vx, vy = circle(params.patient.task, t)[:4]
    l1, l2 = params.arm.L1, params.arm.L2
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c2 = -1.0 if c2 < -1.0 else (1.0 if c2 > 1.0 else c2)
    s2 = math.sqrt(1.0 - c2 * c2)
    q2 = math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * s2, l1 + l2 * c2)
    if q1 <= -math.pi:
        q1 += 2.0 * math.pi
    elif q1 > math.pi:
        q1 -= 2.0 * math.pi
    # J⁻¹ Ẋ with the elbow's Jacobian column from the hand position: J[:, 1] = L2 (−s12, c12)
    j12, j22 = l1 * math.sin(q1) - y, x - l1 * math.cos(q1)  # = −L2 s12, L2 c12
    j11, j21 = -y, x
    det = j11 * j22 - j12 * j21
    return (q1, q2), ((j22 * vx - j12 * vy) / det, (j11 * vy - j21 * vx) / det)


def observe(params: SimParams, state: SimState) -> SimOutputs:
    """The sensor readings held in ``state`` and the true values behind them (no noise drawn here)."""
    s, a = state.sensors, state.arm
    angle = params.sensors.count_angle
    l1, l2 = params.arm.L1, params.arm.L2
    ref_q, ref_qd = reference(params, state.t)
    f = state.force
    return SimOutputs(
        t=state.t, q=(s.count1 * angle, s.count2 * angle), qd=(s.qd1, s.qd2), force=(s.fx, s.fy, s.fz),
        ref_q=ref_q, ref_qd=ref_qd, true_q=(a.q1, a.q2), true_qd=(a.w1, a.w2), handle=kin.forward(l1, l2, a.q1, a.q2),
        intended=(f.intended_x, f.intended_y), target=circle(params.patient.task, state.t)[:2],
        arm_force=(f.fx, f.fy, f.fz), cylinder_torque=(state.tau1, state.tau2),
        chamber_pressure=(pn.chamber_pressures(params.shoulder, pn.CylinderState(state.dp1)),
                          pn.chamber_pressures(params.elbow, pn.CylinderState(state.dp2))),
        strength=state.affected.strength, fatigue=state.affected.fatigue)


def sim_step(params: SimParams, state: SimState, command: Command, dt: float, noise) -> tuple[SimOutputs, SimState]:
    """:func:`advance`, then the sensor readings of the new state."""
    new = advance(params, state, command, dt, noise)
    return observe(params, new), new


def start_session(params: SimParams, state: SimState) -> SimState:
    """A session starts now: the behaviour schedule restarts and the arm is rested (fatigue 1). The circle
    carries on where it is and the strength follows through its lag, so that no sensor jumps."""
    return state._replace(session_t0=state.t, affected=state.affected._replace(fatigue=1.0))


def tracking_error(outputs: SimOutputs) -> float:
    """|X_task − X_handle| (m), noise-free."""
    return math.hypot(outputs.target[0] - outputs.handle[0], outputs.target[1] - outputs.handle[1])


__all__ = ["SimParams", "SimState", "SimOutputs", "Command", "CHANNELS", "initial_state", "advance", "observe",
           "sim_step", "start_session", "reference", "tracking_error", "arm_params_with_patient"]
