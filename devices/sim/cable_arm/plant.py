"""The cable-driven arm: two joints (shoulder, elbow) in the sagittal plane, each driven by a base motor
through a pretensioned cable loop (``cable``), with the patient's arm strapped to the links.

Pure code: ``step(params, state, inputs, dt) -> (outputs, state)``, no clock, no I/O.

Model (the PPC paper uses "the two DOF near the end-effector" of a 3-DOF cable-driven upper-limb robot with
a joint-torque interface at 500 Hz and no force sensor; it gives no robot model, so this one is ours):

- The patient's shoulder and elbow are taken coincident with the robot's two joints, the robot's links set
  to the patient's segment lengths (l1 = upper arm, l2 = elbow → handle). The person–robot closed chain is
  then one serial two-link arm and the patient's joint torques τ_h act on the same joints.
- Links (``dynamics``): robot link + the patient's segment as one rigid body each. Robot links (our
  choice, light because the motors sit at the base): upper link 1.5 kg, centre of mass at mid-length,
  uniform-rod inertia; forearm link with handle 1.0 kg at 0.6 l2, uniform-rod inertia.
- Joints: M(q) q̈ + C(q, q̇) q̇ + g(q) = τ_c + τ_h + τ_stop − B q̇, τ_c the cable torque, B bearing damping
  0.02 N·m·s/rad. Range shoulder −30° … 120°, elbow 0° … 140°; beyond it a hard stop pushes back
  (10⁴ N·m/rad, 50 N·m·s/rad only while penetrating and never pulling: the full elbow torque holds it
  0.1° deep).
- Motors (joint side): J_m θ̈_m = τ_m − τ_c − B_m θ̇_m − τ_f sgn(θ̇_m), τ_m the commanded torque saturated at
  ``torque_max`` (40 N·m shoulder, 20 N·m elbow); τ_f the tension-dependent cable friction, which holds the
  motor still (sticks) while the other torques are smaller than it. The drive's current loop is taken as
  ideal at these rates (electrical time constant ≪ 1 ms).

Integrator: velocity Verlet (kick–drift–kick) at the physics step (1 ms), the second force evaluation
taking its velocity-dependent terms (Coriolis, damping) at the predicted end velocities so that it stays
second order. Coulomb friction enters each kick as an impulse that may stop the motor but never reverses
it (stick–slip without a smoothing velocity). The fastest mode is the motor on the cable, ≈ 250 rad/s
(ω·dt ≈ 0.25, stable below 2); on a stop the elbow link rings at ≈ 260 rad/s. Without damping, friction and actuation the
energy stays within ≈ 10⁻⁵ of its value away from the stops (tests); a plain semi-implicit Euler step
would cost half as much but lets the energy of the swinging arm drift by ≈ 0.3 %/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

from devices.sim.cable_arm import cable as cb
from devices.sim.cable_arm.anthropometry import Segment, Subject, combine
from devices.sim.cable_arm.dynamics import ArmParams, G0, kinetic_energy, potential_energy

ROBOT_UPPER_LINK_MASS = 1.5  # kg, centre of mass at mid-length
ROBOT_FORE_LINK_MASS = 1.0  # kg with the handle, centre of mass at 0.6 l2
ROBOT_FORE_LINK_COM = 0.6  # × l2


def robot_links(l1: float, l2: float) -> tuple[Segment, Segment]:
    """The robot's own links as uniform rods (inertia m·L²/12 about the centre of mass)."""
    return (Segment(ROBOT_UPPER_LINK_MASS, 0.5 * l1, ROBOT_UPPER_LINK_MASS * l1 * l1 / 12.0),
            Segment(ROBOT_FORE_LINK_MASS, ROBOT_FORE_LINK_COM * l2, ROBOT_FORE_LINK_MASS * l2 * l2 / 12.0))


def robot_arm(subject: Subject, g0: float = G0) -> ArmParams:
    """The robot's links alone (what its maker's model would hold)."""
    l1, l2 = subject.upper_arm_length, subject.grip_distance
    link1, link2 = robot_links(l1, l2)
    return ArmParams.from_segments(l1, l2, link1, link2, g0)


def patient_arm(subject: Subject, g0: float = G0) -> ArmParams:
    """The patient's upper arm and forearm-and-hand alone (anthropometry)."""
    return ArmParams.from_segments(subject.upper_arm_length, subject.grip_distance, subject.upper_arm(),
                                   subject.forearm_hand(), g0)


def coupled_arm(subject: Subject, g0: float = G0) -> ArmParams:
    """Robot links with the patient's segments strapped on: the bodies the joints move."""
    l1, l2 = subject.upper_arm_length, subject.grip_distance
    link1, link2 = robot_links(l1, l2)
    return ArmParams.from_segments(l1, l2, combine(link1, subject.upper_arm()),
                                   combine(link2, subject.forearm_hand()), g0)


@dataclass(frozen=True)
class PlantParams:
    """arm: the coupled links (``coupled_arm``); drives: shoulder and elbow cable drives; joint_damping
    (N·m·s/rad); joint_min / joint_max (rad); stop_stiffness (N·m/rad), stop_damping (N·m·s/rad);
    torque_max: motor torque limits at the joint side (N·m)."""

    arm: ArmParams = field(default_factory=lambda: coupled_arm(Subject()))
    drives: tuple[cb.CableDrive, cb.CableDrive] = (cb.SHOULDER_DRIVE, cb.ELBOW_DRIVE)
    joint_damping: tuple[float, float] = (0.02, 0.02)
    joint_min: tuple[float, float] = (math.radians(-30.0), 0.0)
    joint_max: tuple[float, float] = (math.radians(120.0), math.radians(140.0))
    stop_stiffness: float = 10000.0
    stop_damping: float = 50.0
    torque_max: tuple[float, float] = (40.0, 20.0)

    @cached_property
    def _constants(self) -> tuple[float, ...]:
        """Products the step uses every tick, computed once: the mass-matrix and gravity constants, then per
        drive K/2r, D/2r, T0, r, B_m, c0, μ·r."""
        a = self.arm
        m22 = a.I2 + a.m2 * a.lc2 * a.lc2
        m11_0 = a.I1 + a.m1 * a.lc1 * a.lc1 + a.m2 * a.l1 * a.l1 + m22
        h = a.m2 * a.l1 * a.lc2
        values = [m11_0, m22, h, (a.m1 * a.lc1 + a.m2 * a.l1) * a.g0, a.m2 * a.lc2 * a.g0]
        for d in self.drives:
            r = d.pulley_radius
            values += [d.stiffness / (2.0 * r), d.damping / (2.0 * r), d.pretension, r, d.motor_damping,
                       d.coulomb, d.tension_friction * r]
        return tuple(values)

    @cached_property
    def _limits(self) -> tuple[float, ...]:
        """Joint damping, range and motor limits as one tuple for the step: B1, B2, min1, max1, min2, max2,
        1/J_m1, 1/J_m2, τ_max1, τ_max2."""
        d1, d2 = self.drives
        return (*self.joint_damping, self.joint_min[0], self.joint_max[0], self.joint_min[1], self.joint_max[1],
                1.0 / d1.motor_inertia, 1.0 / d2.motor_inertia, *self.torque_max)


@dataclass(frozen=True)
class PlantState:
    """q: joint angles (rad), qd: joint velocities (rad/s), motor_q / motor_qd: motor angles (rad) and
    velocities (rad/s) at the joint side; each (shoulder, elbow)."""

    q: tuple[float, float] = (0.0, 0.0)
    qd: tuple[float, float] = (0.0, 0.0)
    motor_q: tuple[float, float] = (0.0, 0.0)
    motor_qd: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PlantInputs:
    """motor_torque: commanded (N·m, saturated at torque_max); human_torque: the patient's torques on the
    joints (N·m); both (shoulder, elbow), held over the step."""

    motor_torque: tuple[float, float] = (0.0, 0.0)
    human_torque: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class PlantOutputs:
    """Of the state a step ends in: cable_torque τ_c on each joint (N·m), strand tensions tension_flex /
    tension_ext (N, ≥ 0), the saturated motor torque applied (N·m), hard-stop torque (N·m)."""

    cable_torque: tuple[float, float]
    tension_flex: tuple[float, float]
    tension_ext: tuple[float, float]
    motor_torque: tuple[float, float]
    stop_torque: tuple[float, float]


def initial_state(params: PlantParams, q: tuple[float, float], hold: tuple[float, float] = (0.0, 0.0)) -> PlantState:
    """At rest at ``q`` with each cable deflected to transmit ``hold`` (N·m) to its joint."""
    d1, d2 = params.drives
    return PlantState(q=tuple(q), qd=(0.0, 0.0),
                      motor_q=(q[0] + cb.deflection_for(d1, hold[0]), q[1] + cb.deflection_for(d2, hold[1])),
                      motor_qd=(0.0, 0.0))


def saturate(params: PlantParams, motor_torque: tuple[float, float]) -> tuple[float, float]:
    l1, l2 = params.torque_max
    return min(max(motor_torque[0], -l1), l1), min(max(motor_torque[1], -l2), l2)


def stop_torque(params: PlantParams, i: int, q: float, qd: float) -> float:
    """Hard-stop torque (N·m) on joint i beyond its range: a spring-damper that pushes, never pulls."""
    if q > params.joint_max[i]:
        return min(0.0, -params.stop_stiffness * (q - params.joint_max[i]) - params.stop_damping * qd)
    if q < params.joint_min[i]:
        return max(0.0, params.stop_stiffness * (params.joint_min[i] - q) - params.stop_damping * qd)
    return 0.0


def _motor_kick(w: float, net: float, friction: float, dt_over_inertia: float) -> float:
    """Motor velocity (rad/s) after a kick under the net torque ``net`` (N·m) and Coulomb friction
    ``friction`` (N·m), dt_over_inertia = dt / J_m: the friction impulse stops the motor if it can, else it
    slows it (never reverses it). Stick–slip without a smoothing velocity."""
    free = w + dt_over_inertia * net
    impulse = dt_over_inertia * friction
    if -impulse <= free <= impulse:
        return 0.0
    return free - impulse if free > 0 else free + impulse


def _forces(params: PlantParams, q1: float, q2: float, v1: float, v2: float, p1: float, p2: float,
            w1: float, w2: float, tm1: float, tm2: float, th1: float,
            th2: float) -> tuple[float, float, float, float, float, float]:
    """Joint accelerations (rad/s²), the motors' net torques without Coulomb friction (N·m) and their
    Coulomb friction levels (N·m) at one state. Written out with locals (``cable.tensions``,
    ``cable.friction_level`` and ``stop_torque``'s test inlined): it runs twice per physics step and
    CPython pays for every call and attribute lookup; ``dynamics.forward_dynamics`` is the readable form
    of the joint part and the tests check the two agree."""
    (m11_0, m22, h, g1c, g2c, k1, c1, t01, r1_, bm1, cf1, mu1,
     k2, c2, t02, r2_, bm2, cf2, mu2) = params._constants
    b1, b2, lo1, hi1, lo2, hi2 = params._limits[:6]
    s = k1 * (p1 - q1) + c1 * (w1 - v1)
    f1 = t01 + s if t01 + s > 0.0 else 0.0
    e1 = t01 - s if t01 - s > 0.0 else 0.0
    s = k2 * (p2 - q2) + c2 * (w2 - v2)
    f2 = t02 + s if t02 + s > 0.0 else 0.0
    e2 = t02 - s if t02 - s > 0.0 else 0.0
    tc1 = r1_ * (f1 - e1)
    tc2 = r2_ * (f2 - e2)

    u1 = tc1 + th1 - b1 * v1
    u2 = tc2 + th2 - b2 * v2
    if q1 < lo1 or q1 > hi1:
        u1 += stop_torque(params, 0, q1, v1)
    if q2 < lo2 or q2 > hi2:
        u2 += stop_torque(params, 1, q2, v2)

    cq, sq = math.cos(q2), math.sin(q2)
    m11 = m11_0 + 2.0 * h * cq
    m12 = m22 + h * cq
    hs = h * sq  # C = −hs·[[v2, v1 + v2], [−v1, 0]]
    g12 = g2c * math.sin(q1 + q2)
    r1 = u1 + hs * v2 * (v1 + v1 + v2) - g1c * math.sin(q1) - g12
    r2 = u2 - hs * v1 * v1 - g12
    det = m11 * m22 - m12 * m12
    return ((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det,
            tm1 - tc1 - bm1 * w1, tm2 - tc2 - bm2 * w2, cf1 + mu1 * (f1 + e1), cf2 + mu2 * (f2 + e2))


def advance(params: PlantParams, state: PlantState, motor_torque: tuple[float, float],
            human_torque: tuple[float, float], dt: float) -> PlantState:
    """The state after ``dt`` s: velocity Verlet (kick–drift–kick). The second force evaluation takes its
    velocity-dependent terms (Coriolis, damping) at the Euler-predicted end velocities, which keeps the
    scheme second order with velocity-dependent forces."""
    inv_j1, inv_j2, lim1, lim2 = params._limits[6:]
    q1, q2 = state.q
    v1, v2 = state.qd
    p1, p2 = state.motor_q
    w1, w2 = state.motor_qd
    tm1, tm2 = motor_torque
    tm1 = -lim1 if tm1 < -lim1 else (lim1 if tm1 > lim1 else tm1)
    tm2 = -lim2 if tm2 < -lim2 else (lim2 if tm2 > lim2 else tm2)
    th1, th2 = human_torque
    half = 0.5 * dt
    hj1, hj2 = half * inv_j1, half * inv_j2

    a1, a2, n1, n2, fr1, fr2 = _forces(params, q1, q2, v1, v2, p1, p2, w1, w2, tm1, tm2, th1, th2)
    v1h, v2h = v1 + half * a1, v2 + half * a2
    w1h, w2h = _motor_kick(w1, n1, fr1, hj1), _motor_kick(w2, n2, fr2, hj2)
    q1, q2 = q1 + dt * v1h, q2 + dt * v2h
    p1, p2 = p1 + dt * w1h, p2 + dt * w2h
    # velocity-dependent terms at the predicted end velocities 2·v_half − v (= v + dt·a)
    a1, a2, n1, n2, fr1, fr2 = _forces(params, q1, q2, v1h + v1h - v1, v2h + v2h - v2, p1, p2,
                                       w1h + w1h - w1, w2h + w2h - w2, tm1, tm2, th1, th2)
    return PlantState((q1, q2), (v1h + half * a1, v2h + half * a2), (p1, p2),
                      (_motor_kick(w1h, n1, fr1, hj1), _motor_kick(w2h, n2, fr2, hj2)))


def outputs(params: PlantParams, state: PlantState, motor_torque: tuple[float, float] = (0.0, 0.0)) -> PlantOutputs:
    """Cable torques, tensions and stop torques of ``state``; ``motor_torque`` is the command (saturated)."""
    tf, te, tc = [], [], []
    for i, d in enumerate(params.drives):
        f, e = cb.tensions(d, state.motor_q[i] - state.q[i], state.motor_qd[i] - state.qd[i])
        tf.append(f)
        te.append(e)
        tc.append(cb.torque(d, f, e))
    return PlantOutputs(cable_torque=(tc[0], tc[1]), tension_flex=(tf[0], tf[1]), tension_ext=(te[0], te[1]),
                        motor_torque=saturate(params, motor_torque),
                        stop_torque=(stop_torque(params, 0, state.q[0], state.qd[0]),
                                     stop_torque(params, 1, state.q[1], state.qd[1])))


def step(params: PlantParams, state: PlantState, inputs: PlantInputs, dt: float) -> tuple[PlantOutputs, PlantState]:
    """Advance by ``dt`` s. Returns ``(outputs, new_state)`` (the project's step convention)."""
    new = advance(params, state, inputs.motor_torque, inputs.human_torque, dt)
    return outputs(params, new, inputs.motor_torque), new


def energy(params: PlantParams, state: PlantState) -> float:
    """Mechanical energy (J): links' kinetic and gravitational (zero hanging), motors' kinetic, the cables'
    strain energy (with the pretension's) and the hard stops' springs."""
    a = params.arm
    q1, q2 = state.q
    e = kinetic_energy(a, q2, *state.qd) + potential_energy(a, q1, q2)
    for i, d in enumerate(params.drives):
        e += 0.5 * d.motor_inertia * state.motor_qd[i] ** 2 + cb.strain_energy(d, state.motor_q[i] - state.q[i])
        over = max(0.0, state.q[i] - params.joint_max[i]) + max(0.0, params.joint_min[i] - state.q[i])
        e += 0.5 * params.stop_stiffness * over * over
    return e


def model_dict(params: PlantParams, robot: ArmParams | None = None) -> dict[str, float]:
    """The parameters a model-based controller may use (DeviceInfo.model, SI): the coupled links, the robot's
    links alone (``robot_`` prefix), joint damping and the cable drives (``cable_`` / ``motor_`` per joint)."""
    model = params.arm.as_model()
    if robot is not None:
        model.update(robot.as_model("robot_"))
    for i, d in enumerate(params.drives, start=1):
        model[f"B{i}"] = params.joint_damping[i - 1]
        model[f"cable_K{i}"] = d.stiffness
        model[f"cable_D{i}"] = d.damping
        model[f"cable_radius{i}"] = d.pulley_radius
        model[f"cable_pretension{i}"] = d.pretension
        model[f"motor_J{i}"] = d.motor_inertia
        model[f"motor_B{i}"] = d.motor_damping
        model[f"motor_coulomb{i}"] = d.coulomb
        model[f"cable_tension_friction{i}"] = d.tension_friction
    return model
