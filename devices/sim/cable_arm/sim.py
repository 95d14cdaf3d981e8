"""The cable-arm simulator as one pure step: plant + virtual patient + encoders, at the physics rate.

``sim_step(params, state, motor_torque, dt) -> (outputs, state)``; ``advance`` is the same step without the
outputs (the device node reads them once per control period with :func:`observe`). No randomness after
:func:`initial_state` (the tremor phases): the device synthesises the sEMG block-wise (``semg``, the model of
``devices.sim.patient.emg``) from the activations each step leaves in the state.

The patient updates its torques and muscle activations every ``patient_period_s`` (2 ms, 500 Hz) and
holds them in between: human motor control and the passive arm have bandwidths of a few Hz (the stiffest
term, severe spasticity on the forearm, has a rate ≈ 13 s⁻¹, i.e. 0.03 per update), so the physics at 1 kHz
gains nothing from a faster patient, and the patient is a third of the cost of a tick.

Clocks: ``t`` is device time. A session (:func:`start_session`, at the device's activation) restarts the
behaviour schedule's clock and anchors the task at the arm's posture then, and rests the arm (fatigue 1).
Before the first session both clocks run from t = 0 with the task anchored at the initial rest posture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from devices.sim.cable_arm import dynamics as dy
from devices.sim.cable_arm import kinematics as kin
from devices.sim.cable_arm import patient as pt
from devices.sim.cable_arm import plant as pl
from devices.sim.cable_arm import sensors as sn
from devices.sim.cable_arm import task as tk
from devices.sim.cable_arm.anthropometry import Subject
from devices.sim.patient import profiles as shared
from devices.sim.patient.emg import EmgParams


@dataclass(frozen=True)
class SimParams:
    plant: pl.PlantParams
    patient: pt.PatientParams
    encoders: sn.EncoderParams = field(default_factory=sn.EncoderParams)
    emg: EmgParams = field(default_factory=lambda: EmgParams(channels=pt.EMG_CHANNELS))
    profile: str = "custom"
    schedule: str = "custom"
    patient_period_s: float = 0.002

    def __post_init__(self) -> None:
        if not self.patient_period_s > 0:
            raise ValueError(f"patient_period_s = {self.patient_period_s} must be positive")

    @property
    def body(self) -> dy.ArmParams:
        """The patient's own arm segments."""
        return self.patient.body


def make_params(profile: str = "moderate", schedule: str = "active", subject: Subject | None = None,
                task: tk.EllipseTask | None = None, encoders: sn.EncoderParams | None = None,
                emg: EmgParams | None = None, **arm_overrides) -> SimParams:
    """Simulator parameters of a named impairment profile and behaviour schedule
    (``devices.sim.patient.profiles``). ``arm_overrides`` set :class:`patient.AffectedArm` fields (lists are
    taken as tuples); an unknown name is a ValueError naming it. The task must fit the subject's arm."""
    if profile not in shared.PROFILES:
        raise ValueError(f"unknown patient profile {profile!r}; choose one of {', '.join(shared.PROFILES)}")
    known = {f.name for f in fields(pt.AffectedArm)} - {"schedule"}
    unknown = set(arm_overrides) - known
    if unknown:
        raise ValueError(f"unknown patient parameter(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    values = {f.name: getattr(shared.PROFILES[profile], f.name) for f in fields(shared.Impairment)}
    values.update({k: tuple(v) if isinstance(v, list) else v for k, v in arm_overrides.items()})
    arm = pt.AffectedArm(schedule=shared.schedule(schedule), **values)
    subject = subject or Subject()
    task = task or tk.EllipseTask()
    plant = pl.PlantParams(arm=pl.coupled_arm(subject))
    tk.check_reachable(task, subject.upper_arm_length, subject.grip_distance, plant.joint_min, plant.joint_max)
    return SimParams(plant=plant, patient=pt.PatientParams(subject=subject, arm=arm, task=task),
                     encoders=encoders or sn.EncoderParams(),
                     emg=emg or EmgParams(channels=pt.EMG_CHANNELS), profile=profile, schedule=schedule)


@dataclass(frozen=True)
class Session:
    """schedule_t0: device time (s) the behaviour schedule counts from; task_t0 (s) and anchor (rad): when and
    at which posture the task started."""

    schedule_t0: float = 0.0
    task_t0: float = 0.0
    anchor: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class SimState:
    """t: device time (s); plant, patient, encoders: the parts' states; patient_out: what the patient did in
    its last update (its torques and muscle activations, held until patient_due, the device time of the
    next update); motor_torque: the command of the last step as given (N·m; the plant saturates it);
    session: the clocks' origins."""

    t: float
    plant: pl.PlantState
    patient: pt.PatientState
    encoders: sn.EncoderState
    patient_out: pt.PatientOutputs
    motor_torque: tuple[float, float]
    session: Session
    patient_due: float = 0.0

    @property
    def session_time(self) -> float:
        """Time on the behaviour schedule's clock (s)."""
        return self.t - self.session.schedule_t0


@dataclass(frozen=True)
class SimOutputs:
    """What the device publishes and the true values behind it; joint tuples (shoulder, elbow).

    q, qd: joint encoders and velocity estimate (rad, rad/s); motor_q, motor_qd: motor encoders at the joint
    side (rad, rad/s); ref_q, ref_qd: the task's desired joint angles / velocities now (rad, rad/s);
    handle, handle_ref: actual and desired handle position (m); true_q, true_qd: noise-free joint state;
    human_torque, active_torque: the patient's torques (N·m); cable_torque (N·m), tension_flex,
    tension_ext (N): the transmission; motor_torque: applied command (N·m); activation: per EMG channel;
    session_time (s) and participation p of the schedule.
    """

    t: float
    q: tuple[float, float]
    qd: tuple[float, float]
    motor_q: tuple[float, float]
    motor_qd: tuple[float, float]
    ref_q: tuple[float, float]
    ref_qd: tuple[float, float]
    handle: tuple[float, float]
    handle_ref: tuple[float, float]
    true_q: tuple[float, float]
    true_qd: tuple[float, float]
    human_torque: tuple[float, float]
    active_torque: tuple[float, float]
    cable_torque: tuple[float, float]
    tension_flex: tuple[float, float]
    tension_ext: tuple[float, float]
    motor_torque: tuple[float, float]
    activation: tuple[float, float, float, float]
    session_time: float
    participation: float


def rest_posture(params: SimParams, iterations: int = 30) -> tuple[float, float]:
    """Where the arm hangs at rest: gravity of the coupled arm balanced by the relaxed arm's passive
    stiffness, no motor torque (Newton's method on g(q) = τ_passive(q))."""
    arm, affected = params.plant.arm, params.patient.arm

    def residual(q1: float, q2: float) -> tuple[float, float]:
        g1, g2 = dy.gravity(arm, q1, q2)
        p1, p2 = pt.passive_torque(affected, (q1, q2), (0.0, 0.0))
        return p1 - g1, p2 - g2

    q1, q2 = 0.0, affected.passive_neutral[1]
    eps = 1e-7
    for _ in range(iterations):
        r1, r2 = residual(q1, q2)
        a1, a2 = residual(q1 + eps, q2)
        b1, b2 = residual(q1, q2 + eps)
        jac = ((a1 - r1) / eps, (b1 - r1) / eps, (a2 - r2) / eps, (b2 - r2) / eps)
        d1, d2 = kin.solve(jac, r1, r2)
        q1, q2 = q1 - d1, q2 - d2
        if abs(d1) + abs(d2) < 1e-13:
            break
    lo, hi = params.plant.joint_min, params.plant.joint_max
    return min(max(q1, lo[0]), hi[0]), min(max(q2, lo[1]), hi[1])


def initial_state(params: SimParams, rng: np.random.Generator, q: tuple[float, float] | None = None) -> SimState:
    """At rest at ``q`` (default: the rest posture), motors free, the task anchored there at t = 0."""
    q = tuple(q) if q is not None else rest_posture(params)
    plant = pl.initial_state(params.plant, q)
    patient = pt.initial_state(rng)
    session = Session(schedule_t0=0.0, task_t0=0.0, anchor=q)
    out, _ = pt.step(params.patient, patient, 0.0, 0.0, 0.0, q, plant.q, plant.qd, 0.0)
    return SimState(t=0.0, plant=plant, patient=patient,
                    encoders=sn.initial_state(params.encoders, plant.q, plant.motor_q),
                    patient_out=out, motor_torque=(0.0, 0.0), session=session, patient_due=0.0)


def advance(params: SimParams, state: SimState, motor_torque: tuple[float, float], dt: float) -> SimState:
    """The state after dt s with ``motor_torque`` (N·m, saturated at the drive's limits) held."""
    t, plant, session = state.t, state.plant, state.session
    if t + 1e-9 >= state.patient_due:
        period = params.patient_period_s
        out, patient = pt.step(params.patient, state.patient, t, t - session.schedule_t0, t - session.task_t0,
                               session.anchor, plant.q, plant.qd, period)
        due = state.patient_due + period
        if due <= t:  # a first update, or a step longer than the period: re-anchor instead of bursting
            due = t + period
    else:
        out, patient, due = state.patient_out, state.patient, state.patient_due
    plant = pl.advance(params.plant, plant, motor_torque, out.human_torque, dt)
    encoders = sn.step(params.encoders, state.encoders, t + dt, plant.q, plant.motor_q)
    return SimState(t + dt, plant, patient, encoders, out, motor_torque, session, due)  # positional: cheaper


def reference(params: SimParams, state: SimState) -> tuple[float, float, float, float]:
    """The task's desired (q1, q2, q̇1, q̇2) now (rad, rad/s)."""
    s = state.session
    return tk.joint_reference(params.patient.path, s.anchor, state.t - s.task_t0)[:4]


def observe(params: SimParams, state: SimState) -> SimOutputs:
    """The sensor readings and true values of ``state`` (no randomness)."""
    p, s, e, o = state.plant, state.session, state.encoders, state.patient_out
    body = params.body
    ref = tk.joint_reference(params.patient.path, s.anchor, state.t - s.task_t0)
    cable = pl.outputs(params.plant, p, state.motor_torque)
    return SimOutputs(
        t=state.t, q=e.q, qd=e.qd, motor_q=e.motor_q, motor_qd=e.motor_qd, ref_q=(ref[0], ref[1]),
        ref_qd=(ref[2], ref[3]), handle=kin.forward(body.l1, body.l2, *p.q),
        handle_ref=kin.forward(body.l1, body.l2, ref[0], ref[1]), true_q=p.q, true_qd=p.qd,
        human_torque=o.human_torque, active_torque=o.active_torque, cable_torque=cable.cable_torque,
        tension_flex=cable.tension_flex, tension_ext=cable.tension_ext, motor_torque=cable.motor_torque,
        activation=o.activation, session_time=state.session_time,
        participation=shared.participation(params.patient.arm.schedule, state.session_time))


def sim_step(params: SimParams, state: SimState, motor_torque: tuple[float, float],
             dt: float) -> tuple[SimOutputs, SimState]:
    """:func:`advance`, then the outputs of the new state."""
    new = advance(params, state, motor_torque, dt)
    return observe(params, new), new


def start_session(params: SimParams, state: SimState) -> SimState:
    """A session starts now: the schedule's clock restarts, the task is anchored at the arm's posture (its
    reference starts where the arm is, with zero velocity), the arm is rested (fatigue 1) and the patient
    updates at the next step. Nothing physical changes, so no sensor jumps."""
    return replace(state, session=Session(schedule_t0=state.t, task_t0=state.t, anchor=state.plant.q),
                   patient=replace(state.patient, fatigue=1.0), patient_due=state.t)


def tracking_error(outputs: SimOutputs) -> float:
    """Distance of the handle from its desired position (m), noise-free."""
    return math.hypot(outputs.handle[0] - outputs.handle_ref[0], outputs.handle[1] - outputs.handle_ref[1])


__all__ = ["SimParams", "SimState", "SimOutputs", "Session", "make_params", "rest_posture", "initial_state",
           "advance", "reference", "observe", "sim_step", "start_session", "tracking_error"]
