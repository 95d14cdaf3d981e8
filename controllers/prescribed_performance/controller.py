"""JSI adaptive impedance with flexible prescribed performance (PPC paper, SCIENCE.md §5), one pure step.

Per step (task space, axes x forward and y up, handle position in m):

1. φ (joint strength index, one value for both axes as in the paper): a forced mode's value, else
   ``phi_fixed``, else the given ``PpcInputs.phi``, else from the (biceps, triceps) activations through the
   elbow model (``jsi``), else the last value.
2. Flexible bound (eq. 22) ρ_∞ = δ_0 + (δ_1 − δ_0) φ, moved toward its target at most
   ``bound_rate_limit`` m/s (a sudden drop of φ must not put the error outside a bound that jumped in);
   ρ(t) = (ρ_0 − ρ_∞) e^{−k t} + ρ_∞ (eq. 3), t from the controller's first step; ξ = μ ρ.
3. e = x − x_d; transform z = atanh(e/ξ) with ψ, ω (eq. 4-5; ``transform``: erratum and guard). If
   |e| ≥ (1 − guard_margin) ξ on an axis, the transform is evaluated at the margin (a large, finite
   restoring command that the torque limits saturate), ``bound_violation`` is set and adaptation is held.
4. Transformed dynamics M_z = Ψ M_x Ψ, C_z = Ψ M_x Ψ̇ + Ψ C_x Ψ, g_z = Ψ g_x (eq. 6); F_ω = M_z ω̇ + C_z ω −
   Ψ (M_x ẍ_d + C_x ẋ_d), computed as Ψ [M_x (ω̇_ψ − ẍ_d) + C_x (ω_ψ − ẋ_d)] (the same thing: Ψ ω = ω_ψ).
5. Command (eq. 8 with the adaptive K, D of eq. 23-24 and the tank of eq. 27-29):
   F_z = −D σ_z − (−M_z λ_z λ_z + C_z λ_z + K) z − F_ω + g_z, σ_z = ż + λ_z z; F_τ = Ψ⁻¹ F_z (Ψ diagonal,
   ψ > 0 by the guard); τ = Jᵀ F_τ, clipped to ±torque_max per joint.
   λ_z (open) is capped every step so that the passivity condition (eq. 9 / 30)
   λ_min((1 − Γ) D − M_z λ_z) > 0 holds with the factor ``passivity_margin``: M_z = Ψ M_x Ψ grows with ξ²,
   so with the paper's D_d = 0.5 a wide bound (ξ ~ 0.7 m, or ρ_0 = 2 m at the start) allows only a small
   λ_z. The λ_z used is an output.
6. Adaptation (eq. 23-24), diagonal: K̇_a,i = (1 − φ) ς_K,i σ_i z_i − φ v_K,i K_a,i, Ḋ_a,i = (1 − φ) ς_D,i σ_i ż_i
   − φ v_D,i D_a,i (explicit Euler). Reading: the printed σ_z zᵀ is an outer product whose off-diagonal
   terms make K non-symmetric, i.e. a non-conservative force field that no tank can account for; the
   diagonal keeps K, D symmetric. Lemma 2 (K_a, D_a stay positive definite) assumes bounded z and does not
   hold when z starts large (∫ σ z dt then starts negative), so K_a, D_a are projected onto
   [K_a_min, K_a_max], [D_a_min, D_a_max]; the floors are positive, which keeps them positive definite.
7. Energy tank (eq. 27-29), as a scalar energy T = ½ z_tᵀ z_t (z-space units, N·m): it is charged with
   Γ σ_zᵀ D σ_z and pays the power −σ_zᵀ K_a z that the variable stiffness puts into the closed loop. While
   T ≥ T̄ (and the step would not empty the tank) K = K_d + K_a; otherwise K = K_d (κ = 0: the stiffness
   variation is off) and the tank only charges. T is capped at ``tank_max`` (an unbounded tank could later
   release any amount of energy), so 0 ≤ T ≤ tank_max always.
8. Mode for the dashboard: forced, or from φ (> patient_threshold: patient_in_charge, < robot_threshold:
   robot_in_charge, else cooperation). A forced mode also fixes φ (phi_patient, phi_cooperation,
   phi_robot), which sets the bound and the adaptation as the paper's fixed-Φ trials do.

Units: SI throughout. The paper's ρ_0 = 2, ρ_∞ = 0.1 … 0.7 are read as metres (μ = 1): the paper gives
K_d in N·m, which is the unit of F_z = Ψᵀ F_τ (N) only when Ψ, like ξ, is in m and z is dimensionless.
Near the bound's centre the handle then feels a stiffness ≈ K/ξ² (N/m) and a damping ≈ D/ξ² (N·s/m):
3500 / 1000 N/m along x / y for ρ_∞ = 0.1 m with K_d = (35, 10), 71 / 20 N/m for ρ_∞ = 0.7 m. With the bound
in cm (ρ_∞ = 1 … 7 mm) the same K_d would ask for ~10⁷ N/m, which no 500 Hz torque loop renders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..modes import MODES
from ..musculoskeletal.elbow import ElbowModel
from .arm import ArmModel, forward_and_jacobian, jacobian_rate, task_terms
from .jsi import joint_strength_index
from .transform import bound, flexible_rho_inf, transform

AXES = ("x", "y")


@dataclass(frozen=True)
class PpcParams:
    """Parameters (SI). Units, bounds and one-line descriptions: ``schema.py``; the law: module docstring.

    Per-axis values are (x, y) pairs of fields ``*_x``, ``*_y`` (the schema keeps parameters scalar).
    """

    # prescribed performance (eq. 3, 22); the paper's fixed-assistance trials: rho_0 = 2, k = 1
    rho_0: float = 2.0
    k: float = 1.0  # decay rate of the bound (1/s)
    rho_inf: float | None = None  # a fixed final bound (m); None: the flexible one of eq. 22
    delta_0: float = 0.1
    delta_1: float = 0.7
    mu: float = 1.0
    bound_rate_limit: float = 0.1
    guard_margin: float = 0.02
    # impedance (eq. 7-9): K_d = diag(35, 10), D_d = diag(0.5, 0.5) in the paper
    K_d_x: float = 35.0
    K_d_y: float = 10.0
    D_d_x: float = 0.5
    D_d_y: float = 0.5
    lambda_z_x: float = 2.0
    lambda_z_y: float = 2.0
    passivity_margin: float = 0.5
    # adaptation (eq. 23-24): the paper's AAN trials
    varsigma_K_x: float = 400.0
    varsigma_K_y: float = 500.0
    v_K_x: float = 0.5
    v_K_y: float = 0.1
    varsigma_D_x: float = 15.0
    varsigma_D_y: float = 5.0
    v_D_x: float = 0.8
    v_D_y: float = 2.0
    K_a0: float = 1.0
    D_a0: float = 0.1
    K_a_min: float = 0.01
    K_a_max: float = 500.0
    D_a_min: float = 0.001
    D_a_max: float = 50.0
    adaptation: bool = True
    # energy tank (eq. 27-30)
    tank_gamma: float = 0.5
    tank_initial: float = 1.0
    tank_threshold: float = 0.1
    tank_max: float = 5.0
    # joint strength index (eq. 21) and modes
    phi_fixed: float | None = None
    jsi_beta: float = 3.0
    jsi_median_torque: float = 1.0
    phi_initial: float = 0.0
    forced_mode: str | None = None
    patient_threshold: float = 0.7
    robot_threshold: float = 0.3
    phi_patient: float = 0.9
    phi_cooperation: float = 0.5
    phi_robot: float = 0.1
    # device
    torque_max_1: float = 40.0
    torque_max_2: float = 20.0
    arm: ArmModel = field(default_factory=ArmModel)
    elbow: ElbowModel = field(default_factory=ElbowModel)

    def __post_init__(self) -> None:
        if self.forced_mode is not None and self.forced_mode not in MODES:
            raise ValueError(f"forced_mode must be None or one of {MODES}")
        if not 0 < self.delta_0 <= self.delta_1 < self.rho_0:
            raise ValueError("the bound needs 0 < delta_0 <= delta_1 < rho_0")
        if self.rho_inf is not None and not 0 < self.rho_inf < self.rho_0:
            raise ValueError("a fixed rho_inf needs 0 < rho_inf < rho_0")

    def pair(self, name: str) -> np.ndarray:
        return np.array([getattr(self, f"{name}_x"), getattr(self, f"{name}_y")], dtype=float)

    @property
    def torque_max(self) -> np.ndarray:
        return np.array([self.torque_max_1, self.torque_max_2])


class PpcState(NamedTuple):
    """t: time since the first step (s) the bound decays over; rho_inf (m) and its rate (m/s); K_a, D_a per
    axis (N·m, N·m·s); tank energy (N·m, z-space); xd_dot: the last desired handle velocity (m/s, for ẍ_d by
    difference); phi: last JSI; violation: on the last step; violations: onsets so far."""

    started: bool = False
    t: float = 0.0
    rho_inf: float = 0.1
    K_a: tuple[float, float] = (1.0, 1.0)
    D_a: tuple[float, float] = (0.1, 0.1)
    tank: float = 1.0
    xd_dot: tuple[float, float] = (0.0, 0.0)
    phi: float = 0.0
    violation: bool = False
    violations: int = 0


class PpcInputs(NamedTuple):
    """q, qd: joint angles (rad) and velocities (rad/s), (shoulder, elbow); q_ref, qd_ref (and optionally
    qdd_ref, rad/s²): the desired joint trajectory, turned into x_d, ẋ_d, ẍ_d by the arm's kinematics
    (without qdd_ref ẍ_d is the difference of ẋ_d over one step); phi: a JSI computed elsewhere (0…1);
    activation: (biceps, triceps) activations of the affected arm (0…1) for the JSI."""

    q: tuple[float, float]
    qd: tuple[float, float]
    q_ref: tuple[float, float]
    qd_ref: tuple[float, float]
    qdd_ref: tuple[float, float] | None = None
    phi: float | None = None
    activation: tuple[float, ...] | None = None


class PpcOutputs(NamedTuple):
    """torque: joint torques (N·m), clipped to ±torque_max; saturated: whether a clip acted; e: handle error
    x − x_d (m); bound: μ ρ per axis (m); rho_inf (m); z, z_dot (-, 1/s); K, D: the applied diagonal stiffness
    and damping (N·m, N·m·s; K = K_d while the tank is off); K_a, D_a: their adaptive parts; lambda_z used
    (1/s); phi, mode; tank (N·m) and tank_active; bound_violation and violations (count of onsets)."""

    torque: tuple[float, float]
    saturated: bool
    e: tuple[float, float]
    bound: tuple[float, float]
    rho_inf: float
    z: tuple[float, float]
    z_dot: tuple[float, float]
    K: tuple[float, float]
    D: tuple[float, float]
    K_a: tuple[float, float]
    D_a: tuple[float, float]
    lambda_z: tuple[float, float]
    phi: float
    mode: str
    tank: float
    tank_active: bool
    bound_violation: bool
    violations: int
    x: tuple[float, float]
    x_d: tuple[float, float]


def final_bound(params: PpcParams, phi: float) -> float:
    """ρ_∞ (m): the fixed one if set, else the flexible bound of eq. 22 at JSI φ."""
    return params.rho_inf if params.rho_inf is not None else flexible_rho_inf(params.delta_0, params.delta_1, phi)


FORCED_PHI = {"patient_in_charge": "phi_patient", "cooperation": "phi_cooperation", "robot_in_charge": "phi_robot"}


def initial_state(params: PpcParams) -> PpcState:
    """Before the first sample: K_a(0), D_a(0) positive definite, the tank at tank_initial, ρ_∞ at the value
    of phi_initial (the first step sets it from its own φ)."""
    phi = params.phi_initial if params.phi_fixed is None else params.phi_fixed
    return PpcState(rho_inf=final_bound(params, phi),
                    K_a=(params.K_a0, params.K_a0), D_a=(params.D_a0, params.D_a0), tank=params.tank_initial,
                    phi=phi)


def derived_mode(phi: float, patient_threshold: float, robot_threshold: float) -> str:
    if phi > patient_threshold:
        return "patient_in_charge"
    if phi < robot_threshold:
        return "robot_in_charge"
    return "cooperation"


def strength_index(params: PpcParams, state: PpcState, inputs: PpcInputs) -> float:
    """φ for this step (module docstring, step 1), in [0, 1]."""
    if params.forced_mode is not None:
        return getattr(params, FORCED_PHI[params.forced_mode])
    if params.phi_fixed is not None:
        return params.phi_fixed
    if inputs.phi is not None and math.isfinite(inputs.phi):
        return min(max(float(inputs.phi), 0.0), 1.0)
    if inputs.activation is not None and len(inputs.activation) >= 2:
        phi = joint_strength_index(params.elbow, inputs.activation, float(inputs.q[1]),
                                   params.jsi_median_torque, params.jsi_beta)
        if phi is not None:
            return phi
    return state.phi


def _finite(name: str, values) -> tuple[float, float]:
    try:
        a, b = float(values[0]), float(values[1])
        if len(values) != 2:
            raise ValueError
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"{name} must be two finite numbers, got {values!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} must be two finite numbers, got {values!r}")
    return a, b


def step(params: PpcParams, state: PpcState, inputs: PpcInputs, dt: float) -> tuple[PpcOutputs, PpcState]:
    """One control period of length dt (s). Pure: returns (outputs, new state).

    Written out in scalars (2 × 2 matrices as their entries: numpy's per-call cost on such small arrays is
    most of a tick); ``tests/controllers/prescribed_performance/reference.py`` is the same step with numpy
    matrices, line for line as the module docstring states it, and the tests hold the two equal."""
    if not dt > 0:
        raise ValueError("dt must be positive")
    q, qd = _finite("q", inputs.q), _finite("qd", inputs.qd)
    q_ref, qd_ref = _finite("q_ref", inputs.q_ref), _finite("qd_ref", inputs.qd_ref)
    arm = params.arm

    # 1-2. strength index and the flexible bound
    phi = strength_index(params, state, inputs)
    target = final_bound(params, phi)
    if not state.started:
        rho_inf, rho_inf_rate = target, 0.0
    else:
        step_max = params.bound_rate_limit * dt
        rho_inf = state.rho_inf + min(max(target - state.rho_inf, -step_max), step_max)
        rho_inf_rate = (rho_inf - state.rho_inf) / dt
    rho, rho_d, rho_dd = bound(params.rho_0, rho_inf, params.k, state.t, rho_inf_rate)
    xi, xi_d, xi_dd = params.mu * rho, params.mu * rho_d, params.mu * rho_dd

    # 3. errors and their transform
    tm = task_terms(arm, q, qd)
    (j11, j12, j21, j22) = tm.J
    x = tm.x
    xdot = (j11 * qd[0] + j12 * qd[1], j21 * qd[0] + j22 * qd[1])
    x_d, (r11, r12, r21, r22) = forward_and_jacobian(arm, q_ref)
    xd_dot = (r11 * qd_ref[0] + r12 * qd_ref[1], r21 * qd_ref[0] + r22 * qd_ref[1])
    if inputs.qdd_ref is not None:
        qdd = _finite("qdd_ref", inputs.qdd_ref)
        d11, d12, d21, d22 = jacobian_rate(arm, q_ref, qd_ref)
        xd_ddot = (r11 * qdd[0] + r12 * qdd[1] + d11 * qd_ref[0] + d12 * qd_ref[1],
                   r21 * qdd[0] + r22 * qdd[1] + d21 * qd_ref[0] + d22 * qd_ref[1])
    elif state.started:
        xd_ddot = ((xd_dot[0] - state.xd_dot[0]) / dt, (xd_dot[1] - state.xd_dot[1]) / dt)
    else:
        xd_ddot = (0.0, 0.0)
    e = (x[0] - x_d[0], x[1] - x_d[1])
    e_dot = (xdot[0] - xd_dot[0], xdot[1] - xd_dot[1])
    t0 = transform(e[0], e_dot[0], xi, xi_d, xi_dd, params.guard_margin)
    t1 = transform(e[1], e_dot[1], xi, xi_d, xi_dd, params.guard_margin)
    violation = t0.clipped or t1.clipped
    z, z_dot = (t0.z, t1.z), (t0.z_dot, t1.z_dot)
    p0, p1 = t0.psi, t1.psi

    # 4. transformed dynamics: M_z = Ψ M_x Ψ, C_z = Ψ M_x Ψ̇ + Ψ C_x Ψ, g_z = Ψ g_x, F_ω
    (mx11, mx12, mx21, mx22), (cx11, cx12, cx21, cx22), (gx0, gx1) = tm.M_x, tm.C_x, tm.g_x
    mz11, mz12, mz21, mz22 = p0 * mx11 * p0, p0 * mx12 * p1, p1 * mx21 * p0, p1 * mx22 * p1
    pd0, pd1 = t0.psi_dot, t1.psi_dot
    cz11 = p0 * mx11 * pd0 + p0 * cx11 * p0
    cz12 = p0 * mx12 * pd1 + p0 * cx12 * p1
    cz21 = p1 * mx21 * pd0 + p1 * cx21 * p0
    cz22 = p1 * mx22 * pd1 + p1 * cx22 * p1
    a0, a1 = t0.omega_psi_dot - xd_ddot[0], t1.omega_psi_dot - xd_ddot[1]
    b0, b1 = t0.omega_psi - xd_dot[0], t1.omega_psi - xd_dot[1]
    F_w0 = p0 * (mx11 * a0 + mx12 * a1 + cx11 * b0 + cx12 * b1)
    F_w1 = p1 * (mx21 * a0 + mx22 * a1 + cx21 * b0 + cx22 * b1)

    # 5. impedance with the tank's stiffness switch
    K_a, D_a = state.K_a, state.D_a
    D = (params.D_d_x + D_a[0], params.D_d_y + D_a[1])
    gamma = params.tank_gamma
    half_trace, half_gap = 0.5 * (mz11 + mz22), 0.5 * (mz11 - mz22)
    m_max = half_trace + math.sqrt(half_gap * half_gap + mz12 * mz21)  # the larger eigenvalue (M_z symmetric)
    lam_cap = params.passivity_margin * (1.0 - gamma) * min(D) / m_max if m_max > 0 else math.inf
    lam = (min(params.lambda_z_x, lam_cap), min(params.lambda_z_y, lam_cap))
    sigma = (z_dot[0] + lam[0] * z[0], z_dot[1] + lam[1] * z[1])
    charge = gamma * (sigma[0] * D[0] * sigma[0] + sigma[1] * D[1] * sigma[1])
    injected = -(sigma[0] * K_a[0] * z[0] + sigma[1] * K_a[1] * z[1])  # power the K_a z term puts in
    tank_active = state.tank >= params.tank_threshold and state.tank + dt * (charge - injected) >= 0.0
    K = (params.K_d_x + K_a[0], params.K_d_y + K_a[1]) if tank_active else (params.K_d_x, params.K_d_y)
    # F_z = −D σ − (−M_z Λ² + C_z Λ + K) z − F_ω + g_z
    l0, l1 = lam
    F_z0 = (-D[0] * sigma[0] - ((-mz11 * l0 * l0 + cz11 * l0 + K[0]) * z[0] + (-mz12 * l1 * l1 + cz12 * l1) * z[1])
            - F_w0 + p0 * gx0)
    F_z1 = (-D[1] * sigma[1] - ((-mz21 * l0 * l0 + cz21 * l0) * z[0] + (-mz22 * l1 * l1 + cz22 * l1 + K[1]) * z[1])
            - F_w1 + p1 * gx1)
    F_t0, F_t1 = F_z0 / p0, F_z1 / p1
    raw = (j11 * F_t0 + j21 * F_t1, j12 * F_t0 + j22 * F_t1)  # τ = Jᵀ F_τ
    limits = (params.torque_max_1, params.torque_max_2)
    tau = (min(max(raw[0], -limits[0]), limits[0]), min(max(raw[1], -limits[1]), limits[1]))
    saturated = abs(raw[0]) > limits[0] or abs(raw[1]) > limits[1]
    tank = state.tank + dt * (charge - (injected if tank_active else 0.0))
    tank = min(max(tank, 0.0), params.tank_max)

    # 6. adaptation (held while the bound is violated)
    if params.adaptation and not violation:
        w = 1.0 - phi
        kd0 = w * params.varsigma_K_x * sigma[0] * z[0] - phi * params.v_K_x * K_a[0]
        kd1 = w * params.varsigma_K_y * sigma[1] * z[1] - phi * params.v_K_y * K_a[1]
        dd0 = w * params.varsigma_D_x * sigma[0] * z_dot[0] - phi * params.v_D_x * D_a[0]
        dd1 = w * params.varsigma_D_y * sigma[1] * z_dot[1] - phi * params.v_D_y * D_a[1]
        K_a_new = (min(max(K_a[0] + dt * kd0, params.K_a_min), params.K_a_max),
                   min(max(K_a[1] + dt * kd1, params.K_a_min), params.K_a_max))
        D_a_new = (min(max(D_a[0] + dt * dd0, params.D_a_min), params.D_a_max),
                   min(max(D_a[1] + dt * dd1, params.D_a_min), params.D_a_max))
    else:
        K_a_new, D_a_new = tuple(K_a), tuple(D_a)

    mode = params.forced_mode or derived_mode(phi, params.patient_threshold, params.robot_threshold)
    violations = state.violations + (1 if violation and not state.violation else 0)
    new_state = PpcState(started=True, t=state.t + dt, rho_inf=rho_inf, K_a=K_a_new, D_a=D_a_new,
                         tank=tank, xd_dot=xd_dot, phi=phi, violation=violation, violations=violations)
    out = PpcOutputs(torque=tau, saturated=saturated, e=e, bound=(xi, xi), rho_inf=rho_inf,
                     z=z, z_dot=z_dot, K=K, D=D, K_a=tuple(K_a), D_a=tuple(D_a),
                     lambda_z=lam, phi=phi, mode=mode, tank=tank, tank_active=tank_active,
                     bound_violation=violation, violations=violations, x=x, x_d=x_d)
    return out, new_state


def _pair(a) -> tuple[float, float]:
    return float(a[0]), float(a[1])
