"""Healthy-limb stiffness mapping for the 2-DOF planar end-effector robot, one pure step (SCIENCE.md section 4).

Per control period:
1. endpoint stiffness of each arm from its four muscle activities, K_end = K_end0 + T_c N_F P, through a
   first-order low-pass (``stiffness_filter_hz``: the sEMG envelope still fluctuates);
2. the mapping K_d = K_endh - K_enda, clipped to [K_d_floor, k_max], and the share of assistance
   (:func:`~.stiffness.assistance_share`) that names the mode; a forced mode replaces the target;
3. the stiffness set-point moves toward its target at most ``stiffness_rate_limit`` (never steps), and the
   admittance's force weight w (1 in the mapped modes, 0 when robot-in-charge is forced) at most
   1 / ``mode_ramp_s``; B_d = 2 eps sqrt(K_d M_d);
4. compliant reference X_r = X_d + e, e from M_d e'' + B_d e' + K_d e = w F (``impedance``: F the handle
   force of the patient on the robot, low-passed at ``force_filter_hz``; |e| <= deflection_max_m per axis);
5. inverse kinematics of X_r (and its rate and acceleration) to joint references;
6. joint control (paper eq. 9-10) u = K_p (q_r - q) + K_v (q_r' - q') + K_u (M(q_r) q_r'' + C(q_r, q_r') q_r'),
   tau = K_tau u - k_F J^T(q) F_ff  (the force Jacobian of eq. 4: the inner loop cancels the patient's force
   so that what the patient feels is the impedance, not the softness of the pneumatic position loop; F_ff
   is the handle force low-passed at ``feedforward_filter_hz``), clipped to +-torque_max.

Why the inner loop's defaults are what they are (a 5-12 Hz torque ripple, found on the end-effector
simulator by turning one thing off at a time): the joint PD loop crosses over near 9-10 Hz, above the
cylinders' pressure lag (30 / 20 ms), with the control delay and the velocity filter on top, so it has
almost no phase margin: without the cylinders' dry friction it is unstable (at the former K_p = 150 / 60
N·m/rad a friction-free arm trips over-speed within seconds, and so does an active arm with friction when
the commands arrive one period late); with friction it settles into a 9-10 Hz limit cycle that the friction
bounds rather than causes (encoder resolution and force-sensor noise change nothing). Two force paths close
a faster loop through the handle's force sensor, which sits between hand and handle and so reads the hand's
inertia (-M_0 X'') and damping: (a) the force feed-forward, at the impedance's 20 Hz bandwidth, cancelled
that reaction and with it the damping the hand lends the joint loop (at 2 Hz it about halves the passive
ripple); (b) the admittance, whose reference with M_d = 1 kg moved by M_0 / M_d = 21 % / 15 % of any handle
oscillation, in phase (positive feedback: with the admittance off, an active healthy arm's ripple is 0.17
N·m instead of 1.4). Hence K_p = (130, 52) N·m/rad (x 0.87: passive tracking stays inside the paper's
2.13 / 3.05 mm, dry friction / K_p setting most of the error; K_p <= (100, 40), stable without friction,
would cost it), the feed-forward low-passed at 2 Hz (it cancels the patient's load along the 0.125 Hz
circle, not the hand's reaction to the joint loop), and M_d = 3 kg (well above the 0.21 / 0.15 kg of hand
the sensor reads; open in the paper). The impedance's own input stays at 20 Hz: a stiff patient (K_h
~ 500 N/m) and the admittance form a 2-4 Hz mode that a slow force filter destabilises (5 Hz did at
M_d = 1 kg; at 3 kg, 3 Hz begins to). RMS above 2 Hz of the shoulder / elbow torque, before -> after:
passive 0.70 / 0.29 -> 0.24 / 0.12 N·m, active healthy arm 1.39 / 0.60 -> 0.21 / 0.09 N·m (what remains with
a tremulous arm is its tremor).

Forced modes (a therapist's choice, ramped): robot_in_charge is the paper's passive training — the
stiffness goes to k_max and the admittance's force weight to 0, so the reference returns to X_d and the
robot is a position servo; patient_in_charge takes the stiffness to K_d_floor; cooperation holds half the
healthy arm's active stiffness, K_d_floor + (K_endh - K_end0) / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from . import arm as kin
from .impedance import impedance_accel, impedance_step
from ..modes import MODES
from .stiffness import B_END0, K_END0, M_END0, T_C, T_F, assistance_share, derived_mode, stiffness_map

Pair = tuple[float, float]


@dataclass(frozen=True)
class MappingParams:
    """Parameters (SI). Bounds, units and text: ``controllers/stiffness_mapping/schema.py``.

    Paper values where the paper gives them: eps = 0.8 (eq. 2), T_F, T_c (section 5.1), K_end0 (Table 2),
    link lengths and masses (Table 1). Open in the paper, chosen here: M_d = 3 kg per axis, k_max, the floor,
    the filters and ramps (the module docstring says why M_d, the feed-forward filter and K_p). The joint gains are retuned for a torque interface in SI units (the paper's
    Table 3 K_p = (0.23, 0.4), K_d = (0.024, 0.015), K_u = (0.012, 0.04) and K_tau = 0.06 map its valve
    voltage, not N m): K_tau = 1 (u is a torque in N m), K_u = 1 (the model's own torque), and K_p, K_v
    from the closed loop with the end-effector simulator (see the package's tests).
    """

    forced_mode: str | None = None
    K_d_floor: float = 20.0
    k_max: float = 1000.0
    epsilon: float = 0.8
    M_d_x: float = 3.0
    M_d_y: float = 3.0
    stiffness_rate_limit: float = 1000.0
    mode_ramp_s: float = 1.0
    patient_threshold: float = 0.33
    robot_threshold: float = 0.67
    stiffness_filter_hz: float = 2.0
    force_filter_hz: float = 20.0
    deflection_max_m: float = 0.05
    force_feedforward: float = 1.0
    feedforward_filter_hz: float = 2.0
    Kp_1: float = 130.0
    Kp_2: float = 52.0
    Kv_1: float = 4.0
    Kv_2: float = 1.2
    Ku_1: float = 1.0
    Ku_2: float = 1.0
    K_tau: float = 1.0
    torque_max_1: float = 12.0
    torque_max_2: float = 4.8
    L1: float = kin.ArmModel.L1  # the arm model's defaults (kin.ArmModel): Table 1 and our assumptions
    L2: float = kin.ArmModel.L2
    m1: float = kin.ArmModel.m1
    m2: float = kin.ArmModel.m2
    lc1: float = kin.ArmModel.lc1
    lc2: float = kin.ArmModel.lc2
    I1: float = kin.ArmModel.I1
    I2: float = kin.ArmModel.I2
    endpoint_mass_x: float = kin.ArmModel.endpoint_mass_x
    endpoint_mass_y: float = kin.ArmModel.endpoint_mass_y
    K_end0_x: float = K_END0[0]
    K_end0_y: float = K_END0[1]
    T_F: tuple[tuple[float, ...], ...] = T_F
    T_c: tuple[tuple[float, ...], ...] = T_C

    def __post_init__(self) -> None:
        if self.forced_mode is not None and self.forced_mode not in MODES:
            raise ValueError(f"forced_mode must be None or one of {MODES}")

    @cached_property
    def arm(self) -> kin.ArmModel:
        return kin.ArmModel(self.L1, self.L2, self.m1, self.m2, self.lc1, self.lc2, self.I1, self.I2,
                            self.endpoint_mass_x, self.endpoint_mass_y)

    @cached_property
    def stiffness_matrix(self) -> np.ndarray:
        """T_c N_F (2 x 4, N/m per unit activity)."""
        return stiffness_map(self.T_F, self.T_c)

    @property
    def K_end0(self) -> Pair:
        return self.K_end0_x, self.K_end0_y

    @property
    def M_d(self) -> Pair:
        return self.M_d_x, self.M_d_y


class MappingState(NamedTuple):
    """Controller memory. e, de: deviation X_r - X_d (m) and its rate (m/s); K_set: stiffness set-point (N/m);
    weight: the admittance's force weight (0..1); K_h, K_a: filtered endpoint stiffnesses (N/m); force:
    handle force filtered for the impedance (N); force_ff: filtered for the feed-forward (N). started False
    until the first step has seeded the filters."""

    started: bool = False
    e: Pair = (0.0, 0.0)
    de: Pair = (0.0, 0.0)
    K_set: Pair = (20.0, 20.0)
    weight: float = 1.0
    K_h: Pair = K_END0
    K_a: Pair = K_END0
    force: Pair = (0.0, 0.0)
    force_ff: Pair = (0.0, 0.0)


class MappingInputs(NamedTuple):
    """q (rad), qd (rad/s): measured joints; x_d (m), xd_d (m/s), xdd_d (m/s^2): task trajectory X_d in the
    robot frame; force: handle force of the patient's hand on the robot (N, x, y, robot frame);
    activity_healthy, activity_affected: the four normalised muscle activities of each arm in [0, 1]
    (biceps long, deltoid clavicular, triceps lateral, deltoid scapular)."""

    q: Pair
    qd: Pair
    x_d: Pair
    xd_d: Pair = (0.0, 0.0)
    xdd_d: Pair = (0.0, 0.0)
    force: Pair = (0.0, 0.0)
    activity_healthy: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    activity_affected: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


class MappingOutputs(NamedTuple):
    """torque: joint torque command (N m, clipped to +-torque_max); x_r (m), xd_r (m/s): compliant reference;
    q_r (rad): its joint reference; K_d (N/m) and B_d (N s/m): impedance in use per axis (set-point);
    K_d_target (N/m): the law's target before the rate limit; K_end_healthy, K_end_affected (N/m): filtered
    endpoint stiffnesses; share: share of assistance (0..1); weight: admittance force weight (0..1);
    mode: one of MODES (the forced mode if one is set, else from the share)."""

    torque: Pair
    x_r: Pair
    xd_r: Pair
    q_r: Pair
    K_d: Pair
    B_d: Pair
    K_d_target: Pair
    K_end_healthy: Pair
    K_end_affected: Pair
    share: float
    weight: float
    mode: str


def initial_state(params: MappingParams) -> MappingState:
    """State before the first sample (the first step seeds the filters and the reference from the inputs)."""
    return MappingState(K_set=(params.K_d_floor, params.K_d_floor), K_h=params.K_end0, K_a=params.K_end0)


def _lowpass(prev: Pair, new: Pair, alpha: float) -> Pair:
    return prev[0] + alpha * (new[0] - prev[0]), prev[1] + alpha * (new[1] - prev[1])


def _toward(current: float, target: float, max_step: float) -> float:
    return current + min(max(target - current, -max_step), max_step)


def _targets(params: MappingParams, K_h: Pair, K_a: Pair) -> tuple[Pair, float, float, str]:
    """(stiffness target per axis, weight target, share, mode) from the filtered stiffnesses."""
    share = assistance_share(K_h, K_a, params.K_end0)
    lo, hi = params.K_d_floor, params.k_max
    mapped = tuple(min(max(h - a, lo), hi) for h, a in zip(K_h, K_a))
    mode = params.forced_mode
    if mode is None:
        return mapped, 1.0, share, derived_mode(share, params.patient_threshold, params.robot_threshold)
    if mode == "robot_in_charge":
        return (hi, hi), 0.0, share, mode
    if mode == "patient_in_charge":
        return (lo, lo), 1.0, share, mode
    half = tuple(min(max(lo + 0.5 * (h - k0), lo), hi) for h, k0 in zip(K_h, params.K_end0))
    return half, 1.0, share, mode


def step(params: MappingParams, state: MappingState, inputs: MappingInputs,
         dt: float) -> tuple[MappingOutputs, MappingState]:
    """One control period of length dt (s). Pure: returns (outputs, new state)."""
    if not dt > 0:
        raise ValueError("dt must be positive")
    arm = params.arm
    S = params.stiffness_matrix
    K_h_raw = tuple((np.asarray(params.K_end0) + S @ np.asarray(inputs.activity_healthy, dtype=float)).tolist())
    K_a_raw = tuple((np.asarray(params.K_end0) + S @ np.asarray(inputs.activity_affected, dtype=float)).tolist())
    F = (float(inputs.force[0]), float(inputs.force[1]))
    if not state.started:
        # bumpless start: filters at this sample, the reference where the handle is (the gap to X_d closes
        # through the impedance), the stiffness and the force weight at the mode's targets
        x, y = kin.forward(arm, inputs.q[0], inputs.q[1])
        dmax = params.deflection_max_m
        e0 = tuple(min(max(v, -dmax), dmax) for v in (x - inputs.x_d[0], y - inputs.x_d[1]))
        K0, w0, _, _ = _targets(params, K_h_raw, K_a_raw)
        state = MappingState(True, e0, (0.0, 0.0), K0, w0, K_h_raw, K_a_raw, F, F)
    a_k = -math.expm1(-2.0 * math.pi * params.stiffness_filter_hz * dt)
    a_f = -math.expm1(-2.0 * math.pi * params.force_filter_hz * dt)
    K_h = _lowpass(state.K_h, K_h_raw, a_k)
    K_a = _lowpass(state.K_a, K_a_raw, a_k)
    F_f = _lowpass(state.force, F, a_f)
    a_ff = -math.expm1(-2.0 * math.pi * params.feedforward_filter_hz * dt)
    F_ff = _lowpass(state.force_ff, F, a_ff)

    K_target, w_target, share, mode = _targets(params, K_h, K_a)
    dk = params.stiffness_rate_limit * dt
    K_set = (_toward(state.K_set[0], K_target[0], dk), _toward(state.K_set[1], K_target[1], dk))
    weight = _toward(state.weight, w_target, dt / params.mode_ramp_s)
    M_d = params.M_d
    B_d = (2.0 * params.epsilon * math.sqrt(K_set[0] * M_d[0]), 2.0 * params.epsilon * math.sqrt(K_set[1] * M_d[1]))

    # compliant reference from the impedance state at this sample
    e, de = state.e, state.de
    u_force = (weight * F_f[0], weight * F_f[1])
    dde = tuple(impedance_accel(e[i], de[i], u_force[i], M_d[i], B_d[i], K_set[i]) for i in range(2))
    x_r = (inputs.x_d[0] + e[0], inputs.x_d[1] + e[1])
    xd_r = (inputs.xd_d[0] + de[0], inputs.xd_d[1] + de[1])
    xdd_r = (inputs.xdd_d[0] + dde[0], inputs.xdd_d[1] + dde[1])
    q_r, qd_r, qdd_r = kin.joint_reference(arm, x_r, xd_r, xdd_r)

    # joint control (eq. 9-10) with the force Jacobian's feed-forward (eq. 4)
    ff = kin.inverse_dynamics(arm, q_r, qd_r, qdd_r)
    tau_ext = kin.joint_torque(arm, inputs.q[0], inputs.q[1], F_ff[0], F_ff[1])
    gains = ((params.Kp_1, params.Kv_1, params.Ku_1, params.torque_max_1),
             (params.Kp_2, params.Kv_2, params.Ku_2, params.torque_max_2))
    torque = []
    for i, (kp, kv, ku, t_max) in enumerate(gains):
        u = kp * (q_r[i] - inputs.q[i]) + kv * (qd_r[i] - inputs.qd[i]) + ku * ff[i]
        tau = params.K_tau * u - params.force_feedforward * tau_ext[i]
        torque.append(min(max(tau, -t_max), t_max))

    # advance the impedance to the next sample, deflection kept inside its bound
    new_e, new_de = [], []
    dmax = params.deflection_max_m
    for i in range(2):
        ei, vi = impedance_step(e[i], de[i], u_force[i], M_d[i], B_d[i], K_set[i], dt)
        if abs(ei) > dmax:
            ei = math.copysign(dmax, ei)
            if vi * ei > 0.0:
                vi = 0.0
        new_e.append(ei)
        new_de.append(vi)

    new_state = MappingState(True, (new_e[0], new_e[1]), (new_de[0], new_de[1]), K_set, weight, K_h, K_a, F_f, F_ff)
    out = MappingOutputs(torque=(torque[0], torque[1]), x_r=x_r, xd_r=xd_r, q_r=q_r, K_d=K_set, B_d=B_d,
                         K_d_target=K_target, K_end_healthy=K_h, K_end_affected=K_a, share=share, weight=weight,
                         mode=mode)
    return out, new_state


def task_reference(params: MappingParams, q: Pair, qd: Pair) -> tuple[Pair, Pair]:
    """X_d (m) and X_d' (m/s) from a reference in joint space (the device's healthy-arm circle): FK and J q'."""
    arm = params.arm
    x = kin.forward(arm, q[0], q[1])
    j11, j12, j21, j22 = kin.jacobian(arm, q[0], q[1])
    return x, (j11 * qd[0] + j12 * qd[1], j21 * qd[0] + j22 * qd[1])


__all__ = ["MappingParams", "MappingState", "MappingInputs", "MappingOutputs", "initial_state", "step",
           "task_reference", "MODES", "B_END0", "M_END0"]
