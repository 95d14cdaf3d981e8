"""Pneumatic swing (vane) cylinder of one joint, driven by a pair of proportional pressure valves.

The command interface is a torque (N·m, ``motor_torque``); the valve pair turns it into a set-point for
the pressure difference of the two chambers, Δp* = τ_cmd / k_τ, clipped to the supply (the chambers are
held at p_0 ± Δp/2 around the back pressure p_0 = p_s/2, so |Δp| ≤ p_s = 0.6 MPa, the paper's supply).
The cylinder's torque is k_τ·Δp (vane: torque ∝ pressure difference; the paper's K_τ = 0.06 maps its
valve voltage to torque and has no place behind a torque interface).

Pressure dynamics — the valve's pressure loop plus the chamber's compressibility, first order:

    dΔp/dt = (Δp* − Δp) / T_p − γ·q̇

T_p is the time constant of the pressure response (valve + line + chamber filling). γ (MPa/rad) is the
polytropic compression of the chambers as the vane turns: dp = −n p dV/V on each side, with chamber
volume V ≈ D·θ_half (D the vane displacement, θ_half ≈ 135° of the 270° stroke), n = 1.2 and 0.4 MPa
absolute in the chambers: γ = 2 n p_abs / θ_half ≈ 0.4 MPa/rad. It makes the cylinder a spring (k_τ·γ per
rad) that the valve relaxes with T_p: the pneumatic compliance the paper mentions, passive, no energy made.

Integrated exactly for q̇ and Δp* held over a step, then clipped to ±p_s.

Numbers (our choice; the paper names the parts, SMC CRB1BW100-270S and CRB2BW40-270S, FESTO VPPE valves,
but gives no dynamics):

| joint    | k_τ (N·m/MPa) | τ_max at 0.6 MPa | T_p     | γ          |
|----------|---------------|------------------|---------|------------|
| shoulder | 20            | 12 N·m           | 0.030 s | 0.4 MPa/rad |
| elbow    | 8             | 4.8 N·m          | 0.020 s | 0.4 MPa/rad |

chosen so that the paper's passive-training torques (about 3 N·m and 1.5 N·m) sit well inside the range;
the larger shoulder cylinder fills more slowly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True)
class CylinderParams:
    torque_per_mpa: float = 20.0  # k_τ, N·m per MPa of pressure difference
    time_constant: float = 0.030  # T_p, s
    compressibility: float = 0.4  # γ, MPa per rad of vane motion
    supply_mpa: float = 0.6  # p_s, gauge

    def __post_init__(self) -> None:
        if self.torque_per_mpa <= 0 or self.time_constant <= 0 or self.supply_mpa <= 0:
            raise ValueError("torque_per_mpa, time_constant and supply_mpa must be positive")
        if self.compressibility < 0:
            raise ValueError("compressibility must be ≥ 0")

    @property
    def torque_max(self) -> float:
        """k_τ·p_s (N·m): the torque at full supply pressure difference."""
        return self.torque_per_mpa * self.supply_mpa


SHOULDER = CylinderParams(torque_per_mpa=20.0, time_constant=0.030)
ELBOW = CylinderParams(torque_per_mpa=8.0, time_constant=0.020)


class CylinderState(NamedTuple):
    """dp: chamber pressure difference Δp (MPa)."""

    dp: float = 0.0


def pressure_setpoint(p: CylinderParams, torque_command: float) -> float:
    """Δp* (MPa) for a torque command (N·m), clipped to the supply."""
    dp = torque_command / p.torque_per_mpa
    return min(max(dp, -p.supply_mpa), p.supply_mpa)


def advance(p: CylinderParams, state: CylinderState, torque_command: float, joint_velocity: float,
            dt: float) -> CylinderState:
    """Δp after dt with the command and the joint velocity (rad/s) held (exact solution, then clipped)."""
    target = pressure_setpoint(p, torque_command) - p.compressibility * p.time_constant * joint_velocity
    dp = target + (state.dp - target) * math.exp(-dt / p.time_constant)
    return CylinderState(min(max(dp, -p.supply_mpa), p.supply_mpa))


def torque(p: CylinderParams, state: CylinderState) -> float:
    """Cylinder torque k_τ·Δp (N·m)."""
    return p.torque_per_mpa * state.dp


def chamber_pressures(p: CylinderParams, state: CylinderState) -> tuple[float, float]:
    """(p_a, p_b) gauge, MPa: back pressure p_s/2 ± Δp/2 (what the chamber pressure sensors read)."""
    p0 = 0.5 * p.supply_mpa
    return p0 + 0.5 * state.dp, p0 - 0.5 * state.dp
