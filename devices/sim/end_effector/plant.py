"""Rigid-body dynamics of the 2-DOF planar end-effector robot (Mapping paper §2, Table 1), horizontal plane.

Pure code: ``advance(params, state, inputs, dt) -> state`` and ``step(...) -> (outputs, state)``, no clock,
no I/O. Angles and frames as in :mod:`kinematics`.

Standard two-link planar dynamics (SCIENCE.md §4 erratum: *not* the paper's eq. 6–8, which carry a
constant gravity term and an m_1 L_1 L_2 cos q2 mass term that are not rigid-body dynamics):

    M(q) q̈ + C(q, q̇) q̇ + B q̇ = τ + Jᵀ(q) F + τ_stop        (no gravity: the links move in the horizontal plane)

    links:   M11 = I1 + I2 + m1 lc1² + m2 (L1² + lc2² + 2 L1 lc2 cos q2)
             M12 = I2 + m2 (lc2² + L1 lc2 cos q2),   M22 = I2 + m2 lc2²
             C   = h [[−q̇2, −(q̇1 + q̇2)], [q̇1, 0]],  h = m2 L1 lc2 sin q2
    handle:  an endpoint mass matrix M_e = diag(m_x, m_y) (kg) moving with the handle adds
             Jᵀ M_e J to M and Jᵀ M_e J̇ to C (its kinetic energy ½ Ẋᵀ M_e Ẋ; Ṁ − 2C stays skew).

Parameters (Table 1 where the paper gives them; the rest are our assumptions, stated here):

- L1 = 0.22815 m, m1 = 0.76 kg (upper link), L2 = 0.180 m, m2 = 0.148 kg (forearm link) — Table 1.
- centres of mass at mid-link, lc_i = L_i / 2, and link inertias of uniform rods about the centre of mass,
  I_i = m_i L_i² / 12 (I1 = 3.297e-3, I2 = 3.996e-4 kg·m²): assumed (the paper gives lengths and masses
  only, and calls m_i "concentrated masses").
- endpoint mass (m_x, m_y): the handle with its 3-axis force sensor, 0.25 kg (assumed), plus whatever the
  simulator fixes to it (the patient's arm, see ``sim.py``).
- viscous joint friction B = diag(0.10, 0.025) N·m·s/rad (assumed).
- joint range (rad): shoulder −30° … 150°, elbow 10° … 160° (the vane cylinders turn 270°; the link
  stops keep the elbow out of the straight-arm singularity and away from folding onto the upper link).
  Beyond a limit a one-sided spring–damper pushes back: 300 N·m/rad, 3 N·m·s/rad, damping only while
  penetrating and never pulling (12 N·m held penetrates 2.3°).
- dry friction (:mod:`friction`) per joint: static 1.0 / 0.40 N·m, Coulomb 0.70 / 0.28 N·m, Stribeck
  velocity 0.05 rad/s. Static friction is 0.05 MPa of pressure difference on each cylinder (a third of
  the 0.15 MPa minimum operating pressure vane cylinders of this class are rated for), Coulomb 70 % of it.

Integrator: explicit midpoint (RK2) of the smooth dynamics with τ and F held over the step (zero-order
hold), then the dry friction impulse of :mod:`friction` with the mass matrix of the step's start (operator
splitting, first order in the friction), the position corrected by ½·dt·Δv (the trapezoidal share of
the impulse) — and held exactly where a joint that was at rest stays stuck. Second order is what the
friction splitting and the zero-order hold allow anyway, at half the cost of RK4 (the simulator must run
many times faster than real time, three of them on two cores): free motion at 2–3 rad/s drifts in energy by
≈ 1e-6 relative in 5 s. Stability at dt = 1 ms: the stiffest mode is a joint in its stop,
ω = √(300 / 0.0155) ≈ 140 rad/s for the elbow (M22 ≈ 0.0155 kg·m² with the handle and the arm's
mass), ω·dt ≈ 0.14; the midpoint rule's slight growth on the imaginary axis, (ω dt)⁴/8 per step, is below
1e-3 of what the stop's damping (ζ ≈ 0.7) takes out.

Scalar ``math``: one step is about ten µs in CPython; the dynamics are evaluated with locals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

from devices.sim.end_effector.friction import friction_impulse


@dataclass(frozen=True)
class ArmParams:
    """Robot arm parameters (SI). See the module docstring for the sources of the values."""

    L1: float = 0.22815
    L2: float = 0.180
    m1: float = 0.76
    m2: float = 0.148
    lc1: float = 0.22815 / 2.0
    lc2: float = 0.180 / 2.0
    I1: float = 0.76 * 0.22815**2 / 12.0
    I2: float = 0.148 * 0.180**2 / 12.0
    endpoint_mass_x: float = 0.25  # kg, handle + force sensor (+ what the simulator attaches)
    endpoint_mass_y: float = 0.25
    viscous_1: float = 0.10  # N·m·s/rad
    viscous_2: float = 0.025
    static_1: float = 1.0  # N·m, breakaway
    static_2: float = 0.40
    coulomb_1: float = 0.70  # N·m
    coulomb_2: float = 0.28
    stribeck_velocity: float = 0.05  # rad/s
    q1_min: float = math.radians(-30.0)
    q1_max: float = math.radians(150.0)
    q2_min: float = math.radians(10.0)
    q2_max: float = math.radians(160.0)
    stop_stiffness: float = 300.0  # N·m/rad
    stop_damping: float = 3.0  # N·m·s/rad

    def __post_init__(self) -> None:
        if self.coulomb_1 > self.static_1 or self.coulomb_2 > self.static_2:
            raise ValueError("Coulomb friction must not exceed static friction")
        for name in ("L1", "L2", "m1", "m2", "stribeck_velocity"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")

    def nominal_model(self) -> dict[str, float]:
        """The parameters a model-based controller may use (DeviceInfo.model), SI units."""
        return {"L1": self.L1, "L2": self.L2, "m1": self.m1, "m2": self.m2, "lc1": self.lc1, "lc2": self.lc2,
                "I1": self.I1, "I2": self.I2, "endpoint_mass_x": self.endpoint_mass_x,
                "endpoint_mass_y": self.endpoint_mass_y, "viscous_1": self.viscous_1, "viscous_2": self.viscous_2,
                "static_friction_1": self.static_1, "static_friction_2": self.static_2,
                "coulomb_friction_1": self.coulomb_1, "coulomb_friction_2": self.coulomb_2,
                "stribeck_velocity": self.stribeck_velocity}

    @cached_property
    def has_dry_friction(self) -> bool:
        return self.static_1 > 0.0 or self.static_2 > 0.0

    @cached_property
    def dry_friction(self) -> tuple[float, float, float, float, float]:
        """(static_1, static_2, coulomb_1, coulomb_2, stribeck_velocity) for the integrator."""
        return self.static_1, self.static_2, self.coulomb_1, self.coulomb_2, self.stribeck_velocity

    @cached_property
    def constants(self) -> tuple[float, ...]:
        """Per-step constants of the integrator: L1, L2, m2 L1 lc2, M11 and M22 of the links without the
        cos q2 terms, endpoint masses, viscous, stop stiffness/damping and the joint range."""
        m22_link = self.I2 + self.m2 * self.lc2 * self.lc2
        m11_link = self.I1 + self.m1 * self.lc1 * self.lc1 + m22_link + self.m2 * self.L1 * self.L1
        return (self.L1, self.L2, self.m2 * self.L1 * self.lc2, m11_link, m22_link, self.endpoint_mass_x,
                self.endpoint_mass_y, self.viscous_1, self.viscous_2, self.stop_stiffness, self.stop_damping,
                self.q1_min, self.q1_max, self.q2_min, self.q2_max)


class ArmState(NamedTuple):
    """q1, q2 (rad), w1, w2 (rad/s). A NamedTuple: immutable and cheap to make at the physics rate."""

    q1: float
    q2: float
    w1: float = 0.0
    w2: float = 0.0


class ArmInputs(NamedTuple):
    """Held over one step: joint torques tau1, tau2 (N·m, the cylinders) and the force (fx, fy) in N that
    acts on the endpoint mass from outside (the patient's arm)."""

    tau1: float = 0.0
    tau2: float = 0.0
    fx: float = 0.0
    fy: float = 0.0


class ArmOutputs(NamedTuple):
    """What a step applied: the friction torques (N·m, impulse / dt) and the stop torques at the end state."""

    friction1: float
    friction2: float
    stop1: float
    stop2: float


# --- model terms (clear, used by tests and controllers; the integrator inlines them) ------------------


def mass_matrix(p: ArmParams, q1: float, q2: float) -> tuple[float, float, float]:
    """(M11, M12, M22) in kg·m², links plus endpoint mass."""
    c2 = math.cos(q2)
    a = p.m2 * p.L1 * p.lc2
    m22 = p.I2 + p.m2 * p.lc2 * p.lc2
    m12 = m22 + a * c2
    m11 = p.I1 + p.m1 * p.lc1 * p.lc1 + p.I2 + p.m2 * (p.L1 * p.L1 + p.lc2 * p.lc2) + 2.0 * a * c2
    q12 = q1 + q2
    s12, c12 = math.sin(q12), math.cos(q12)
    ja, jb = -p.L1 * math.sin(q1) - p.L2 * s12, -p.L2 * s12
    jc, jd = p.L1 * math.cos(q1) + p.L2 * c12, p.L2 * c12
    mx, my = p.endpoint_mass_x, p.endpoint_mass_y
    return (m11 + mx * ja * ja + my * jc * jc, m12 + mx * ja * jb + my * jc * jd, m22 + mx * jb * jb + my * jd * jd)


def coriolis_matrix(p: ArmParams, q1: float, q2: float, w1: float, w2: float) -> tuple[float, float, float, float]:
    """C(q, q̇) row-major (C11, C12, C21, C22), N·m·s/rad: links (Christoffel form) + Jᵀ M_e J̇."""
    h = p.m2 * p.L1 * p.lc2 * math.sin(q2)
    q12 = q1 + q2
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q12), math.cos(q12)
    ja, jb = -p.L1 * s1 - p.L2 * s12, -p.L2 * s12
    jc, jd = p.L1 * c1 + p.L2 * c12, p.L2 * c12
    w12 = w1 + w2
    # J̇ row-major
    da, db = -p.L1 * c1 * w1 - p.L2 * c12 * w12, -p.L2 * c12 * w12
    dc, dd = -p.L1 * s1 * w1 - p.L2 * s12 * w12, -p.L2 * s12 * w12
    mx, my = p.endpoint_mass_x, p.endpoint_mass_y
    return (-h * w2 + ja * mx * da + jc * my * dc, -h * w12 + ja * mx * db + jc * my * dd,
            h * w1 + jb * mx * da + jd * my * dc, jb * mx * db + jd * my * dd)


def kinetic_energy(p: ArmParams, state: ArmState) -> float:
    """½ q̇ᵀ M(q) q̇ (J)."""
    m11, m12, m22 = mass_matrix(p, state.q1, state.q2)
    w1, w2 = state.w1, state.w2
    return 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)


def energy(p: ArmParams, state: ArmState) -> float:
    """Kinetic energy plus the energy stored in the joint stops (J)."""
    pen1 = max(0.0, state.q1 - p.q1_max) + max(0.0, p.q1_min - state.q1)
    pen2 = max(0.0, state.q2 - p.q2_max) + max(0.0, p.q2_min - state.q2)
    return kinetic_energy(p, state) + 0.5 * p.stop_stiffness * (pen1 * pen1 + pen2 * pen2)


def stop_torque(k: float, b: float, lo: float, hi: float, q: float, w: float) -> float:
    """One-sided spring–damper of a joint stop (N·m): pushes back, never pulls."""
    if q > hi:
        return min(0.0, -k * (q - hi) - b * w)
    if q < lo:
        return max(0.0, k * (lo - q) - b * w)
    return 0.0


def accelerations(p: ArmParams, inputs: ArmInputs, q1: float, q2: float, w1: float, w2: float) -> tuple[float, float]:
    """q̈ (rad/s²) of the smooth dynamics (no dry friction): the clear form the integrator is checked against."""
    m11, m12, m22 = mass_matrix(p, q1, q2)
    c11, c12, c21, c22 = coriolis_matrix(p, q1, q2, w1, w2)
    j11, j12, j21, j22 = _jac(p, q1, q2)
    r1 = (inputs.tau1 + j11 * inputs.fx + j21 * inputs.fy - c11 * w1 - c12 * w2 - p.viscous_1 * w1
          + stop_torque(p.stop_stiffness, p.stop_damping, p.q1_min, p.q1_max, q1, w1))
    r2 = (inputs.tau2 + j12 * inputs.fx + j22 * inputs.fy - c21 * w1 - c22 * w2 - p.viscous_2 * w2
          + stop_torque(p.stop_stiffness, p.stop_damping, p.q2_min, p.q2_max, q2, w2))
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def _jac(p: ArmParams, q1: float, q2: float) -> tuple[float, float, float, float]:
    q12 = q1 + q2
    s12, c12 = math.sin(q12), math.cos(q12)
    return -p.L1 * math.sin(q1) - p.L2 * s12, -p.L2 * s12, p.L1 * math.cos(q1) + p.L2 * c12, p.L2 * c12


# --- integration --------------------------------------------------------------------------------------


def smooth_step(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> ArmState:
    """The explicit midpoint step of the smooth dynamics over dt (no dry friction). See :func:`_midpoint`."""
    return _midpoint(p, state, inputs, dt)[0]


def _midpoint(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> tuple[ArmState, float, float, float]:
    """Explicit midpoint (RK2) step of the smooth dynamics over dt, and the mass matrix (M11, M12, M22) at
    the start of the step.

    The dynamics are evaluated with locals: this runs at the physics rate, where calls and attribute
    lookups cost more than the arithmetic in CPython. ``test_smooth_step_equals_the_reference_midpoint``
    checks it against :func:`reference_smooth_step`."""
    L1, L2, a, m11_link, m22_link, mx, my, b1, b2, k_stop, b_stop, lo1, hi1, lo2, hi2 = p.constants
    tau1, tau2, fx, fy = inputs
    sin, cos = math.sin, math.cos

    def acc(q1: float, q2: float, w1: float, w2: float) -> tuple[float, float, float, float, float]:
        s1, c1, s2, c2 = sin(q1), cos(q1), sin(q2), cos(q2)
        # Jacobian [[ja, jb], [jc, jd]]: jb = −L2 s12, jd = L2 c12, ja = jb − L1 s1, jc = jd + L1 c1
        jb = -L2 * (s1 * c2 + c1 * s2)
        jd = L2 * (c1 * c2 - s1 * s2)
        ja = jb - L1 * s1
        jc = jd + L1 * c1
        ac2 = a * c2
        mxa, myc = mx * ja, my * jc
        m11 = m11_link + ac2 + ac2 + mxa * ja + myc * jc
        m12 = m22_link + ac2 + mxa * jb + myc * jd
        m22 = m22_link + mx * jb * jb + my * jd * jd
        w12 = w1 + w2
        w1s, w12s = w1 * w1, w12 * w12
        # force on the endpoint less its mass × the velocity-product acceleration J̇ q̇,
        # J̇ q̇ = (−L1 c1 w1² − L2 c12 w12², −L1 s1 w1² − L2 s12 w12²) in the Jacobian's entries
        ex = fx + mx * ((jc - jd) * w1s + jd * w12s)
        ey = fy - my * ((ja - jb) * w1s + jb * w12s)
        h = a * s2
        r1 = tau1 + h * w2 * (w1 + w12) + ja * ex + jc * ey - b1 * w1
        r2 = tau2 - h * w1s + jb * ex + jd * ey - b2 * w2
        if q1 > hi1 or q1 < lo1:
            r1 += stop_torque(k_stop, b_stop, lo1, hi1, q1, w1)
        if q2 > hi2 or q2 < lo2:
            r2 += stop_torque(k_stop, b_stop, lo2, hi2, q2, w2)
        inv = 1.0 / (m11 * m22 - m12 * m12)
        return (m22 * r1 - m12 * r2) * inv, (m11 * r2 - m12 * r1) * inv, m11, m12, m22

    q1, q2, w1, w2 = state
    hh = 0.5 * dt
    a1, b1_, m11, m12, m22 = acc(q1, q2, w1, w2)
    v1m, v2m = w1 + hh * a1, w2 + hh * b1_
    a2, b2_, _, _, _ = acc(q1 + hh * w1, q2 + hh * w2, v1m, v2m)
    return ArmState(q1 + dt * v1m, q2 + dt * v2m, w1 + dt * a2, w2 + dt * b2_), m11, m12, m22


def reference_smooth_step(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> ArmState:
    """Textbook explicit midpoint over :func:`accelerations` (slow, clear): what :func:`smooth_step` is
    tested against."""

    def f(y):
        qdd = accelerations(p, inputs, *y)
        return (y[2], y[3], qdd[0], qdd[1])

    x = tuple(state)
    k1 = f(x)
    k2 = f([xi + 0.5 * dt * ki for xi, ki in zip(x, k1)])
    return ArmState(*[xi + dt * ki for xi, ki in zip(x, k2)])


def advance(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> ArmState:
    """One step: smooth midpoint step, then the dry-friction impulse (module docstring). The new state."""
    return advance_with_friction(p, state, inputs, dt)[0]


def step(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> tuple[ArmOutputs, ArmState]:
    """:func:`advance` with its outputs: (outputs, new state)."""
    new, l1, l2 = advance_with_friction(p, state, inputs, dt)
    return ArmOutputs(l1 / dt, l2 / dt, *_stops(p, new)), new


def advance_with_friction(p: ArmParams, state: ArmState, inputs: ArmInputs, dt: float) -> tuple[ArmState, float, float]:
    """The new state and the friction impulses (N·m·s) of the step."""
    free, m11, m12, m22 = _midpoint(p, state, inputs, dt)
    if not p.has_dry_friction:
        return free, 0.0, 0.0
    q1, q2, v1, v2 = free
    w1, w2 = state.w1, state.w2
    static1, static2, coulomb1, coulomb2, vs = p.dry_friction
    # the bound of each joint from its speed at the start of the step (static at rest), friction.stribeck_bound
    # (beyond 6 Stribeck velocities the static excess is below 1e-15 of it: Coulomb)
    r = w1 / vs
    bound1 = (coulomb1 + (static1 - coulomb1) * math.exp(-r * r) if -6.0 < r < 6.0 else coulomb1) * dt
    r = w2 / vs
    bound2 = (coulomb2 + (static2 - coulomb2) * math.exp(-r * r) if -6.0 < r < 6.0 else coulomb2) * dt
    l1, l2 = friction_impulse(m11, m12, m22, v1, v2, bound1, bound2)
    inv = 1.0 / (m11 * m22 - m12 * m12)
    dv1 = (m22 * l1 - m12 * l2) * inv
    dv2 = (m11 * l2 - m12 * l1) * inv
    # a joint whose impulse is inside its bound sticks: it ends at rest exactly, and if it was at rest it
    # has not moved at all; a sliding joint's position takes the trapezoidal share of the impulse
    if -bound1 < l1 < bound1:
        w1n = 0.0
        q1n = state.q1 if w1 == 0.0 else q1 + 0.5 * dt * dv1
    else:
        w1n = v1 + dv1
        q1n = q1 + 0.5 * dt * dv1
    if -bound2 < l2 < bound2:
        w2n = 0.0
        q2n = state.q2 if w2 == 0.0 else q2 + 0.5 * dt * dv2
    else:
        w2n = v2 + dv2
        q2n = q2 + 0.5 * dt * dv2
    return ArmState(q1n, q2n, w1n, w2n), l1, l2


def _stops(p: ArmParams, s: ArmState) -> tuple[float, float]:
    return (stop_torque(p.stop_stiffness, p.stop_damping, p.q1_min, p.q1_max, s.q1, s.w1),
            stop_torque(p.stop_stiffness, p.stop_damping, p.q2_min, p.q2_max, s.q2, s.w2))
