"""The virtual patient of the cable arm (SCIENCE.md §6): the affected arm, strapped to the robot, trying to
do the task, and the muscle activations its sEMG is synthesised from.

Pure code, explicit state, no clock, no I/O. Joints (shoulder, elbow), angles as in ``kinematics``, torques
in N·m (flexing positive), times in s.

Joint torque of the patient on each joint i:

    τ_h = (1 − impairment)·F·p(t_s)·sat(τ_vol) + τ_tremor + τ_spastic + τ_passive
    τ_vol = [M_a(q) q̈_int]_i + g_a,i(q) + kp_i (q_int − q)_i + kd_i (q̇_int − q̇)_i

- q_int(t) = the task's reference delayed by ``delay_s`` (the patient lags the cue); M_a, g_a the patient's
  own arm (``plant.patient_arm``): it lifts and accelerates its own segments, not the robot's links; the
  PD is the voluntary correction, saturated at the maximal voluntary torques (flexion / extension);
- F fatigue in [fatigue_floor, 1] (``profiles.fatigue_step``) driven by the effort p·mean_i |sat(τ_vol)|/τ_max;
  p the participation of the behaviour schedule at session time t_s (``profiles.participation``);
- tremor A sin(2π f t + φ_i) per joint (``profiles.tremor_torque``), phases drawn once;
- spasticity (``profiles.spastic_torque``): the post-stroke flexor pattern — elbow flexors resist extension
  (a flexing torque while the elbow extends), and the shoulder's extensors–adductors resist flexion (an
  extending torque while the shoulder flexes);
- passive impedance of the relaxed arm, present in every profile: −k_p (q − q_neutral) − b_p q̇.

Muscle activations (channels ``EMG_CHANNELS``: biceps and triceps for the elbow, anterior and posterior
deltoid for the shoulder): from the active torque τ_act = strength·sat(τ_vol) + τ_tremor + τ_spastic
(everything but the passive tissue), split into agonist and antagonist with co-contraction c:
τ_flex = max(τ_act, 0) + c|τ_act|, τ_ext = max(−τ_act, 0) + c|τ_act| (their difference is τ_act), and
a = tone + τ_flex / τ_flex,max (resp. τ_ext / τ_ext,max), clipped to [0, 1]. So the sEMG falls to the resting
tone when the patient is passive or relaxed and rises with the torque they produce: the joint strength
index computed from it follows the behaviour schedule.

The simulator (``sim``) updates the patient every 2 ms and holds its torques in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from devices.sim.cable_arm import task as tk
from devices.sim.cable_arm.anthropometry import Subject
from devices.sim.cable_arm.dynamics import ArmParams
from devices.sim.cable_arm.plant import patient_arm
from devices.sim.patient.profiles import Impairment, fatigue_step, participation, spastic_torque, tremor_torque

EMG_CHANNELS = ("biceps", "triceps", "deltoid_anterior", "deltoid_posterior")


@dataclass(frozen=True)
class AffectedArm(Impairment):
    """The affected arm: the shared impairment fields (``devices.sim.patient.profiles.Impairment``; its
    tremor and spasticity act on each joint with the same values) plus, each (shoulder, elbow):

    kp, kd: voluntary correction gains at full strength, (40, 25) N·m/rad and (4, 2) N·m·s/rad (≈ 1.2 Hz
        and 2 Hz on the coupled arm, damping ratio ≈ 0.4–0.5: a modest human "servo").
    tau_flex_max, tau_ext_max: maximal voluntary torques, (60, 60) and (50, 40) N·m (adult male).
    passive_stiffness (2.0, 1.5) N·m/rad about passive_neutral (0°, 40°), passive_damping (0.5, 0.3)
        N·m·s/rad: the relaxed arm (it hangs with the elbow bent ≈ 10°).
    tone: resting activation of every muscle, 0.02. co_contraction: antagonist torque per unit of net
        active torque, 0.3.
    schedule: ((t_start_s, participation), …) in session time; participation 0 = passive, 1 = active.
    """

    kp: tuple[float, float] = (40.0, 25.0)
    kd: tuple[float, float] = (4.0, 2.0)
    tau_flex_max: tuple[float, float] = (60.0, 60.0)
    tau_ext_max: tuple[float, float] = (50.0, 40.0)
    passive_stiffness: tuple[float, float] = (2.0, 1.5)
    passive_neutral: tuple[float, float] = (0.0, math.radians(40.0))
    passive_damping: tuple[float, float] = (0.5, 0.3)
    tone: float = 0.02
    co_contraction: float = 0.3
    schedule: tuple[tuple[float, float], ...] = ((0.0, 1.0),)

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("kp", "kd", "tau_flex_max", "tau_ext_max", "passive_stiffness", "passive_neutral",
                     "passive_damping"):
            if len(getattr(self, name)) != 2:
                raise ValueError(f"{name} needs two values (shoulder, elbow), got {getattr(self, name)!r}")
        for name in ("tau_flex_max", "tau_ext_max"):
            if min(getattr(self, name)) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be positive")
        if not 0.0 <= self.tone <= 1.0:
            raise ValueError(f"tone = {self.tone} is not in [0, 1]")
        if self.co_contraction < 0:
            raise ValueError(f"co_contraction = {self.co_contraction} must be ≥ 0")


@dataclass(frozen=True)
class PatientParams:
    """subject: anthropometrics; arm: the affected arm; task: what the patient is asked to do."""

    subject: Subject = field(default_factory=Subject)
    arm: AffectedArm = field(default_factory=AffectedArm)
    task: tk.EllipseTask = field(default_factory=tk.EllipseTask)

    @cached_property
    def body(self) -> ArmParams:
        """The patient's own arm segments (what their feed-forward knows)."""
        return patient_arm(self.subject)

    @cached_property
    def path(self) -> tk.TaskPath:
        """The task for this arm."""
        return tk.path_for(self.task, self.subject.upper_arm_length, self.subject.grip_distance)

    @cached_property
    def _constants(self) -> tuple[float, ...]:
        """What :func:`step` needs every tick, computed once: the own arm's mass-matrix and gravity constants
        (as in ``dynamics``)."""
        b = self.body
        m22 = b.I2 + b.m2 * b.lc2 * b.lc2
        return (b.I1 + b.m1 * b.lc1 * b.lc1 + b.m2 * b.l1 * b.l1 + m22, m22, b.m2 * b.l1 * b.lc2,
                (b.m1 * b.lc1 + b.m2 * b.l1) * b.g0, b.m2 * b.lc2 * b.g0)


@dataclass(frozen=True)
class PatientState:
    """fatigue F in [floor, 1]; tremor_phase φ per joint (rad), drawn once."""

    fatigue: float = 1.0
    tremor_phase: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PatientOutputs:
    """human_torque τ_h and its active (muscle) part (N·m), intended joint angles (rad), the effort (0…1),
    activation per ``EMG_CHANNELS`` (0…1); joint tuples are (shoulder, elbow)."""

    human_torque: tuple[float, float]
    active_torque: tuple[float, float]
    intended: tuple[float, float]
    effort: float
    activation: tuple[float, float, float, float]


def initial_state(rng: np.random.Generator) -> PatientState:
    phases = rng.uniform(0.0, 2.0 * math.pi, size=2)
    return PatientState(fatigue=1.0, tremor_phase=(float(phases[0]), float(phases[1])))


def passive_torque(arm: AffectedArm, q: tuple[float, float], qd: tuple[float, float]) -> tuple[float, float]:
    """The relaxed arm's tissue torque (N·m)."""
    return (-arm.passive_stiffness[0] * (q[0] - arm.passive_neutral[0]) - arm.passive_damping[0] * qd[0],
            -arm.passive_stiffness[1] * (q[1] - arm.passive_neutral[1]) - arm.passive_damping[1] * qd[1])


def activations(arm: AffectedArm, active: tuple[float, float]) -> tuple[float, float, float, float]:
    """Activations (biceps, triceps, deltoid_anterior, deltoid_posterior) for the active torques
    (shoulder, elbow) in N·m."""
    tone, cc = arm.tone, arm.co_contraction
    fmax, emax = arm.tau_flex_max, arm.tau_ext_max
    shoulder, elbow = active
    co = cc * abs(elbow)
    biceps = tone + ((elbow if elbow > 0.0 else 0.0) + co) / fmax[1]
    triceps = tone + ((-elbow if elbow < 0.0 else 0.0) + co) / emax[1]
    co = cc * abs(shoulder)
    anterior = tone + ((shoulder if shoulder > 0.0 else 0.0) + co) / fmax[0]
    posterior = tone + ((-shoulder if shoulder < 0.0 else 0.0) + co) / emax[0]
    return (biceps if biceps < 1.0 else 1.0, triceps if triceps < 1.0 else 1.0,
            anterior if anterior < 1.0 else 1.0, posterior if posterior < 1.0 else 1.0)


def step(params: PatientParams, state: PatientState, t: float, session_time: float, task_time: float,
         anchor: tuple[float, float], q: tuple[float, float], qd: tuple[float, float],
         dt: float) -> tuple[PatientOutputs, PatientState]:
    """The patient's torques at device time t (s) for the arm at q (rad), q̇ (rad/s); fatigue advanced by dt.

    session_time: the behaviour schedule's clock (s); task_time: time since the task's anchor (s), whose
    posture is ``anchor`` (rad). ``dynamics.mass_matrix`` and ``gravity`` of the own arm are inlined with
    constants computed once: this runs at the physics rate.
    """
    arm = params.arm
    m11_0, m22, h, g1c, g2c = params._constants
    qi1, qi2, qdi1, qdi2, qddi1, qddi2 = tk.joint_reference(params.path, anchor, task_time - arm.delay_s)
    q1, q2 = q
    v1, v2 = qd
    # own arm's inertia and weight at the actual posture
    c = h * math.cos(q2)
    m11, m12 = m11_0 + 2.0 * c, m22 + c
    g2 = g2c * math.sin(q1 + q2)
    g1 = g1c * math.sin(q1) + g2
    kp, kd, fmax, emax = arm.kp, arm.kd, arm.tau_flex_max, arm.tau_ext_max
    drive1 = m11 * qddi1 + m12 * qddi2 + g1 + kp[0] * (qi1 - q1) + kd[0] * (qdi1 - v1)
    drive2 = m12 * qddi1 + m22 * qddi2 + g2 + kp[1] * (qi2 - q2) + kd[1] * (qdi2 - v2)
    drive1 = -emax[0] if drive1 < -emax[0] else (fmax[0] if drive1 > fmax[0] else drive1)
    drive2 = -emax[1] if drive2 < -emax[1] else (fmax[1] if drive2 > fmax[1] else drive2)

    p = participation(arm.schedule, session_time)
    strength = (1.0 - arm.impairment) * state.fatigue * p
    active1, active2 = strength * drive1, strength * drive2
    if arm.tremor_amplitude:
        active1 += tremor_torque(arm, t, state.tremor_phase[0])
        active2 += tremor_torque(arm, t, state.tremor_phase[1])
    if arm.spasticity:
        active1 -= spastic_torque(arm, v1)  # shoulder extensors, stretched by flexion, resist it
        active2 += spastic_torque(arm, -v2)  # elbow flexors, stretched by extension, resist it
    ks, qn, bs = arm.passive_stiffness, arm.passive_neutral, arm.passive_damping
    human1 = active1 - ks[0] * (q1 - qn[0]) - bs[0] * v1
    human2 = active2 - ks[1] * (q2 - qn[1]) - bs[1] * v2

    effort = 0.5 * p * ((drive1 / fmax[0] if drive1 >= 0 else -drive1 / emax[0])
                        + (drive2 / fmax[1] if drive2 >= 0 else -drive2 / emax[1]))
    # positional (human_torque, active_torque, intended, effort, activation): cheaper at the physics rate
    out = PatientOutputs((human1, human2), (active1, active2), (qi1, qi2), effort, activations(arm, (active1, active2)))
    fatigue = fatigue_step(arm, state.fatigue, effort, dt)
    if fatigue == state.fatigue:  # rested and at rest: no new state object at the physics rate
        return out, state
    return out, PatientState(fatigue, state.tremor_phase)
