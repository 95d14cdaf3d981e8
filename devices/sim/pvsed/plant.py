"""PVSED plant: the 1-DOF elbow exoskeleton with its variable stiffness actuator (SCIENCE.md §3).

Pure code: explicit state in, state out, no clock, no I/O. One call of :func:`step` advances the device by
``dt`` seconds (the simulator uses dt = 1 ms).

Coordinates (rad, flexion positive, 0 = forearm hanging):

- ``theta_j`` — output link = exoskeleton link + the patient's forearm strapped to it;
- ``theta_1`` — main frame, driven by the main motor M1 through the cable transmission. Its inertia and
  damping are given reflected to the joint side (γ_1 = 1: J_1, B_1 are the paper's joint-side values);
- ``theta_2`` — VSA pivot motor M2 (RE-13 + ball screw), 0 … 1440° (four turns of the screw).

Dynamics (paper eq. 2, 3, 5; erratum on the gravity lever arm from SCIENCE.md):

    J_j θ̈_j + B_j θ̇_j + G_j(θ_j) = τ_j + τ_h + τ_load + τ_stop
    J_1 θ̈_1 + B_1 θ̇_1 + τ_j       = τ_1
    τ_j = K(θ_2)·(θ_1 − θ_j) + τ_defl          (spring torque the VSA delivers to the link)
    G_j = gravity_torque · sin θ_j

``τ_stop`` are the link's hard stops at the joint limits, ``τ_defl`` the VSA's deflection end stops (both
one-sided stiff spring-dampers, see :class:`PvsedParams`). The motor torque τ_1 is saturated at
``torque_max``.

VSA motor (paper eq. 4): J_2, B_2, γ_2 and τ_s are open in the paper. We model M2 *with its own position
loop* as a rate-limited first-order system: the pivot moves toward the set-point derived from the
commanded stiffness with bandwidth ``pivot_bandwidth`` (1/s), never faster than ``pivot_speed_max``
(full range 0 → 1440° in 0.5 s = 2880°/s). The spring reaction on the pivot (τ_s) is assumed to be held by
that loop. So stiffness never jumps: |ΔK| per step ≤ dK/dθ_2 · pivot_speed_max · dt.

Stiffness curve (eq. 1, erratum: the square): K = 16.55·L_p² + L_p + 16.95 N·m/rad, L_p linear in θ_2
from 0 (K = 16.95) to L_P_MAX at 1440° (K = 119.49). L_P_MAX = 2.45910 is solved from K(1440°) = 119.49
exactly (the paper's rounded 2.459 gives 119.48).

Integrator: classic RK4 on (θ_j, θ̇_j, θ_1, θ̇_1) with τ_1, τ_h, τ_load and K held over the step (zero-order
hold), after the pivot update. Stability at 1 kHz: the fastest mode is the frame–link spring mode,
ω = √(K_max·(1/J_1 + 1/J_j)) ≈ 152 rad/s (24 Hz), i.e. ω·dt ≈ 0.15, far inside RK4's stability region
(|ω·dt| < 2.8); the deflection stops add at most √((K_max + k_defl)(1/J_1 + 1/J_j)) ≈ 250 rad/s and the
link's hard stops √(k_stop/J_j) ≈ 137 rad/s. Checked by :func:`linear_modes` and the tests.

Scalar floats (not numpy) keep one step at a few tens of µs in CPython.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

G = 9.81  # m/s²

# --- the VSA stiffness curve ------------------------------------------------------------------------

STIFFNESS_A = 16.55  # N·m/rad per (L_p)², paper eq. 1
STIFFNESS_B = 1.0  # N·m/rad per L_p
STIFFNESS_MIN = 16.95  # N·m/rad, σ_min, θ_2 = 0
STIFFNESS_MAX = 119.49  # N·m/rad, θ_2 = 1440°
THETA2_MAX = math.radians(1440.0)  # rad, four turns of the ball screw
L_P_MAX = (-STIFFNESS_B + math.sqrt(STIFFNESS_B**2 + 4.0 * STIFFNESS_A * (STIFFNESS_MAX - STIFFNESS_MIN))) / (
    2.0 * STIFFNESS_A
)  # ≈ 2.45910 (pivot position at θ_2 = 1440°, the paper's "2.459")


def pivot_position(theta_2: float) -> float:
    """L_p(θ_2): pivot position, linear in θ_2, 0 … L_P_MAX (clamped to the screw's travel)."""
    fraction = min(max(theta_2 / THETA2_MAX, 0.0), 1.0)
    return L_P_MAX * fraction


def stiffness_from_pivot(theta_2: float) -> float:
    """K(θ_2) in N·m/rad: 16.95 at θ_2 = 0, 119.49 at θ_2 = 1440° (= 8π rad)."""
    lp = pivot_position(theta_2)
    return STIFFNESS_A * lp * lp + STIFFNESS_B * lp + STIFFNESS_MIN


def pivot_from_stiffness(stiffness: float) -> float:
    """Inverse of :func:`stiffness_from_pivot`: θ_2 (rad) for a stiffness, clamped to [K_min, K_max]."""
    k = min(max(stiffness, STIFFNESS_MIN), STIFFNESS_MAX)
    lp = (-STIFFNESS_B + math.sqrt(STIFFNESS_B**2 + 4.0 * STIFFNESS_A * (k - STIFFNESS_MIN))) / (2.0 * STIFFNESS_A)
    return THETA2_MAX * lp / L_P_MAX


def stiffness_slope(theta_2: float) -> float:
    """dK/dθ_2 in N·m/rad per rad (largest at θ_2 = 1440°: ≈ 4.23)."""
    lp = pivot_position(theta_2)
    return (2.0 * STIFFNESS_A * lp + STIFFNESS_B) * L_P_MAX / THETA2_MAX


# --- parameters and state ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PvsedParams:
    """Plant parameters (SI). Defaults: the paper's values and the default subject (see ``patient.Subject``).

    J_j, B_j: output link inertia (kg·m²) and damping (N·m·s/rad): paper values 0.53 and 0.24
        (J_j = J_D + J_h, J_D = 0.45 exoskeleton link, J_h ≈ 0.08 forearm).
    J_1, B_1: main frame inertia and damping at the joint side: paper values 0.0052 and 0.0021 (γ_1 = 1).
    gravity_torque: m·g·l of forearm + link in N·m, G_j = gravity_torque·sin θ_j. Default 4.813 =
        forearm 1.54 kg × 9.81 × 0.2796 m (70 kg subject, 0.41 m forearm-and-hand) = 4.224 N·m plus the
        link's own share 0.5 kg × 9.81 × 0.12 m = 0.589 N·m (link mass and centre of mass are open in the
        paper: our assumption).
    joint_min/joint_max: output link range, 0 … 130° (rad); beyond it the hard stops push back with
        ``stop_stiffness`` (N·m/rad) and ``stop_damping`` (N·m·s/rad, only while penetrating, never pulling).
        10000 N·m/rad, 60 N·m·s/rad (ζ ≈ 0.4, ω = 137 rad/s): 40 N·m held penetrates 0.23°, an impact at
        9 rad/s ≈ 3°.
    deflection_max: mechanical end stops of the VSA lever, |θ_1 − θ_j| ≤ 25° (open in the paper), with
        ``deflection_stiffness`` 200 N·m/rad and ``deflection_damping`` 0.5 N·m·s/rad beyond it.
    torque_max: main motor torque limit at the joint side, 40 N·m (saturation).
    pivot_speed_max: VSA motor speed limit, 1440° / 0.5 s = 50.27 rad/s.
    pivot_bandwidth: VSA position-loop bandwidth, 60 1/s (≈ 17 ms time constant for small moves).
    """

    J_j: float = 0.53
    B_j: float = 0.24
    J_1: float = 0.0052
    B_1: float = 0.0021
    gravity_torque: float = 4.813
    joint_min: float = 0.0
    joint_max: float = math.radians(130.0)
    stop_stiffness: float = 10000.0
    stop_damping: float = 60.0
    deflection_max: float = math.radians(25.0)
    deflection_stiffness: float = 200.0
    deflection_damping: float = 0.5
    torque_max: float = 40.0
    pivot_speed_max: float = THETA2_MAX / 0.5
    pivot_bandwidth: float = 60.0

    def nominal_model(self) -> dict[str, float]:
        """The plant parameters a model-based controller may use (DeviceInfo.model), exactly these keys."""
        return {"J_j": self.J_j, "B_j": self.B_j, "J_1": self.J_1, "B_1": self.B_1,
                "gravity_torque": self.gravity_torque}


class PvsedState(NamedTuple):
    """theta_j, theta_1, theta_2 in rad; omega_j, omega_1 in rad/s. (A NamedTuple, like every record made
    at the physics rate: immutable, and about half the construction cost of a frozen dataclass.)"""

    theta_j: float = math.radians(15.0)
    omega_j: float = 0.0
    theta_1: float = math.radians(15.0)
    omega_1: float = 0.0
    theta_2: float = 0.0


class PvsedInputs(NamedTuple):
    """One step's inputs (held over the step).

    motor_torque: τ_1 commanded at the joint side, N·m (saturated at ±torque_max).
    stiffness_setpoint: N·m/rad (clamped to [16.95, 119.49]); the pivot follows it rate-limited.
    human_torque: τ_h, the patient's active torque on the link, N·m.
    load_torque: τ_load, any other external torque on the link (a push in a test), N·m.
    """

    motor_torque: float = 0.0
    stiffness_setpoint: float = STIFFNESS_MIN
    human_torque: float = 0.0
    load_torque: float = 0.0


@dataclass(frozen=True)
class PvsedOutputs:
    """What the step applied: actual K (N·m/rad), spring torque τ_j (N·m, incl. deflection stops), the
    saturated motor torque (N·m), the link hard-stop torque (N·m) and the pivot target (rad)."""

    stiffness: float
    spring_torque: float
    motor_torque: float
    stop_torque: float
    theta_2_target: float


def initial_state(params: PvsedParams, theta: float = math.radians(15.0), stiffness: float = STIFFNESS_MIN) -> PvsedState:
    """At rest at ``theta`` with the spring deflected just enough to hold the link against gravity."""
    k = stiffness_from_pivot(pivot_from_stiffness(stiffness))
    deflection = params.gravity_torque * math.sin(theta) / k
    return PvsedState(theta_j=theta, omega_j=0.0, theta_1=theta + deflection, omega_1=0.0,
                      theta_2=pivot_from_stiffness(stiffness))


# --- dynamics -----------------------------------------------------------------------------------------


def _stop_torque(p: PvsedParams, theta: float, omega: float) -> float:
    if theta > p.joint_max:
        return min(0.0, -p.stop_stiffness * (theta - p.joint_max) - p.stop_damping * omega)
    if theta < p.joint_min:
        return max(0.0, p.stop_stiffness * (p.joint_min - theta) - p.stop_damping * omega)
    return 0.0


def _deflection_torque(p: PvsedParams, deflection: float, rate: float) -> float:
    """Extra torque of the VSA end stops on the link (the frame gets the opposite)."""
    if deflection > p.deflection_max:
        return max(0.0, p.deflection_stiffness * (deflection - p.deflection_max) + p.deflection_damping * rate)
    if deflection < -p.deflection_max:
        return min(0.0, p.deflection_stiffness * (deflection + p.deflection_max) + p.deflection_damping * rate)
    return 0.0


def _derivatives(p: PvsedParams, k: float, tau_1: float, tau_ext: float,
                 th_j: float, w_j: float, th_1: float, w_1: float) -> tuple[float, float, float, float]:
    deflection = th_1 - th_j
    tau_j = k * deflection + _deflection_torque(p, deflection, w_1 - w_j)
    a_j = (tau_j + tau_ext + _stop_torque(p, th_j, w_j) - p.B_j * w_j - p.gravity_torque * math.sin(th_j)) / p.J_j
    a_1 = (tau_1 - p.B_1 * w_1 - tau_j) / p.J_1
    return w_j, a_j, w_1, a_1


def _pivot_step(p: PvsedParams, theta_2: float, target: float, dt: float) -> float:
    """Rate-limited first-order position loop of the VSA motor, exact for the linear part."""
    move = (target - theta_2) * (1.0 - math.exp(-p.pivot_bandwidth * dt))
    limit = p.pivot_speed_max * dt
    move = min(max(move, -limit), limit)
    return min(max(theta_2 + move, 0.0), THETA2_MAX)


def advance(params: PvsedParams, state: PvsedState, inputs: PvsedInputs, dt: float) -> PvsedState:
    """The state after ``dt`` s (what :func:`step` returns, without its outputs).

    The RK4 stages of :func:`_derivatives` are written out with locals: this runs at the physics rate
    and the function calls and attribute lookups cost more than the arithmetic in CPython. The test
    ``test_advance_equals_the_reference_rk4`` checks it against the plain composition of the parts.
    """
    p = params
    theta_2 = state.theta_2
    target = pivot_from_stiffness(inputs.stiffness_setpoint)
    if target != theta_2:  # the pivot rests on its set-point most of the time: no move to compute then
        theta_2 = _pivot_step(p, theta_2, target, dt)
    k = stiffness_from_pivot(theta_2)
    tau_1 = min(max(inputs.motor_torque, -p.torque_max), p.torque_max)
    tau_ext = inputs.human_torque + inputs.load_torque
    inv_jj, inv_j1, b_j, b_1, grav = 1.0 / p.J_j, 1.0 / p.J_1, p.B_j, p.B_1, p.gravity_torque
    d_max, j_min, j_max = p.deflection_max, p.joint_min, p.joint_max
    sin = math.sin

    def deriv(th_j: float, w_j: float, th_1: float, w_1: float) -> tuple[float, float]:
        deflection = th_1 - th_j
        tau_j = k * deflection
        if deflection > d_max or deflection < -d_max:
            tau_j += _deflection_torque(p, deflection, w_1 - w_j)
        tau = tau_j + tau_ext - b_j * w_j - grav * sin(th_j)
        if th_j > j_max or th_j < j_min:
            tau += _stop_torque(p, th_j, w_j)
        return tau * inv_jj, (tau_1 - b_1 * w_1 - tau_j) * inv_j1

    x0, x1, x2, x3 = state.theta_j, state.omega_j, state.theta_1, state.omega_1
    h, hh = dt, 0.5 * dt
    a1, c1 = deriv(x0, x1, x2, x3)
    a2, c2 = deriv(x0 + hh * x1, x1 + hh * a1, x2 + hh * x3, x3 + hh * c1)
    v2j, v21 = x1 + hh * a1, x3 + hh * c1
    a3, c3 = deriv(x0 + hh * v2j, x1 + hh * a2, x2 + hh * v21, x3 + hh * c2)
    v3j, v31 = x1 + hh * a2, x3 + hh * c2
    a4, c4 = deriv(x0 + h * v3j, x1 + h * a3, x2 + h * v31, x3 + h * c3)
    v4j, v41 = x1 + h * a3, x3 + h * c3
    s = h / 6.0
    return PvsedState(
        theta_j=x0 + s * (x1 + 2.0 * v2j + 2.0 * v3j + v4j),
        omega_j=x1 + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        theta_1=x2 + s * (x3 + 2.0 * v21 + 2.0 * v31 + v41),
        omega_1=x3 + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
        theta_2=theta_2,
    )


def step(params: PvsedParams, state: PvsedState, inputs: PvsedInputs, dt: float) -> tuple[PvsedOutputs, PvsedState]:
    """Advance the plant by ``dt`` s. Returns ``(outputs, new_state)`` (the project's step convention)."""
    p = params
    new = advance(p, state, inputs, dt)
    outputs = PvsedOutputs(
        stiffness=stiffness_from_pivot(new.theta_2),
        spring_torque=spring_torque(p, new),
        motor_torque=min(max(inputs.motor_torque, -p.torque_max), p.torque_max),
        stop_torque=_stop_torque(p, new.theta_j, new.omega_j),
        theta_2_target=pivot_from_stiffness(inputs.stiffness_setpoint),
    )
    return outputs, new


def reference_step(params: PvsedParams, state: PvsedState, inputs: PvsedInputs, dt: float) -> PvsedState:
    """Textbook RK4 over :func:`_derivatives` (slow, clear): the reference :func:`advance` is tested against."""
    p = params
    theta_2 = _pivot_step(p, state.theta_2, pivot_from_stiffness(inputs.stiffness_setpoint), dt)
    k = stiffness_from_pivot(theta_2)
    tau_1 = min(max(inputs.motor_torque, -p.torque_max), p.torque_max)
    tau_ext = inputs.human_torque + inputs.load_torque
    x = (state.theta_j, state.omega_j, state.theta_1, state.omega_1)

    def f(y):
        return _derivatives(p, k, tau_1, tau_ext, *y)

    k1 = f(x)
    k2 = f([xi + 0.5 * dt * ki for xi, ki in zip(x, k1)])
    k3 = f([xi + 0.5 * dt * ki for xi, ki in zip(x, k2)])
    k4 = f([xi + dt * ki for xi, ki in zip(x, k3)])
    y = [xi + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
    return PvsedState(theta_j=y[0], omega_j=y[1], theta_1=y[2], omega_1=y[3], theta_2=theta_2)


def spring_torque(params: PvsedParams, state: PvsedState) -> float:
    """τ_j (N·m): what the VSA transmits to the link, K(θ_2)(θ_1 − θ_j) plus the deflection end stops."""
    deflection = state.theta_1 - state.theta_j
    return (stiffness_from_pivot(state.theta_2) * deflection
            + _deflection_torque(params, deflection, state.omega_1 - state.omega_j))


def energy(params: PvsedParams, state: PvsedState) -> float:
    """Mechanical energy in J: kinetic + spring + gravity (0 hanging) + end-stop springs."""
    p = params
    k = stiffness_from_pivot(state.theta_2)
    deflection = state.theta_1 - state.theta_j
    e = 0.5 * p.J_j * state.omega_j**2 + 0.5 * p.J_1 * state.omega_1**2 + 0.5 * k * deflection**2
    e += p.gravity_torque * (1.0 - math.cos(state.theta_j))
    over = max(0.0, abs(deflection) - p.deflection_max)
    e += 0.5 * p.deflection_stiffness * over**2
    pen = max(0.0, state.theta_j - p.joint_max) + max(0.0, p.joint_min - state.theta_j)
    e += 0.5 * p.stop_stiffness * pen**2
    return e


def linear_modes(params: PvsedParams, stiffness: float, theta: float = 0.0, in_stops: bool = False) -> list[complex]:
    """Eigenvalues (1/s) of the plant linearised at rest at ``theta`` with stiffness ``stiffness``.

    With ``in_stops`` the link and deflection end-stop springs are added (worst case for step size).
    """
    import numpy as np

    p = params
    k = stiffness + (p.deflection_stiffness if in_stops else 0.0)
    k_stop = p.stop_stiffness if in_stops else 0.0
    g = p.gravity_torque * math.cos(theta)
    a = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [(-k - g - k_stop) / p.J_j, -p.B_j / p.J_j, k / p.J_j, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [k / p.J_1, 0.0, -k / p.J_1, -p.B_1 / p.J_1],
    ])
    return [complex(v) for v in np.linalg.eigvals(a)]


def with_changes(params: PvsedParams, **changes: float) -> PvsedParams:
    """``dataclasses.replace`` re-exported for callers building variants (e.g. B_j = 0 in tests)."""
    return replace(params, **changes)
