"""PVSED plant model (TPI eq. 2-6), sensorless human torque and the filtered differentiator it needs.

Plant, joint side (gamma_1 = 1: J_1, B_1 are already reflected to the joint):
    J_j th_j'' + B_j th_j' + G_j(th_j) = K (th_1 - th_j) + tau_h,   G_j = m_f g l_f sin(th_j)
    J_1 th_1'' + B_1 th_1' + K (th_1 - th_j) = tau_1
Units: rad, rad/s, kg m^2, N m s/rad, N m/rad, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

GRAVITY = 9.81


@dataclass(frozen=True)
class PvsedPlant:
    """Nominal model: J_j (kg m^2), B_j (N m s/rad), J_1 (kg m^2), B_1 (N m s/rad), m_f (kg), l_f (m).

    Defaults: the paper's experiment (J_j = J_D + J_h = 0.53, B_j = 0.24, J_1 = 0.0052, B_1 = 0.0021) and a
    70 kg adult with a 0.45 m forearm-and-hand (m_f = 0.022 x 70, l_f = 0.682 x 0.45).
    """

    J_j: float = 0.53
    B_j: float = 0.24
    J_1: float = 0.0052
    B_1: float = 0.0021
    m_f: float = 0.022 * 70.0
    l_f: float = 0.682 * 0.45
    g: float = GRAVITY

    def gravity(self, theta_j: float) -> float:
        """G_j = m_f g l_f sin(theta_j) (N m); zero with the forearm hanging (SCIENCE.md erratum: lever arm)."""
        return self.m_f * self.g * self.l_f * math.sin(theta_j)

    def derivatives(self, x, tau_1: float, tau_h: float, K: float) -> tuple[float, float, float, float]:
        """State derivative of x = (th_j, th_j', th_1, th_1') for motor torque tau_1, human torque tau_h (N m)."""
        th_j, w_j, th_1, w_1 = x
        tau_j = K * (th_1 - th_j)
        a_j = (tau_j + tau_h - self.B_j * w_j - self.gravity(th_j)) / self.J_j
        a_1 = (tau_1 - self.B_1 * w_1 - tau_j) / self.J_1
        return w_j, a_j, w_1, a_1


def human_torque_estimate(plant: PvsedPlant, theta_j: float, dtheta_j: float, ddtheta_j: float, theta_1: float, K: float) -> float:
    """tau_h_hat = J_j th_j'' + B_j th_j' + G_j - K (th_1 - th_j) (N m), eq. 6 with the sign matching eq. 2 and 5."""
    return plant.J_j * ddtheta_j + plant.B_j * dtheta_j + plant.gravity(theta_j) - K * (theta_1 - theta_j)


class FilterState(NamedTuple):
    """Second-order low-pass state: filtered value y and its rate y' (units of the input, and per second)."""

    value: float = 0.0
    rate: float = 0.0


def lowpass2_step(state: FilterState, x: float, dt: float, omega: float, zeta: float = math.sqrt(0.5)) -> FilterState:
    """Advance y'' = omega^2 (x - y) - 2 zeta omega y' by dt (RK4, x held over the step).

    y = H x with H = omega^2 / (s^2 + 2 zeta omega s + omega^2) (Butterworth for zeta = 1/sqrt 2), and
    y' = s H x: the rate state is a filtered derivative of x. omega in rad/s.
    """
    w2, c = omega * omega, 2.0 * zeta * omega
    # RK4 on (y, y') written out on floats (the per-step cost)
    y0, v0 = state.value, state.rate
    a1 = w2 * (x - y0) - c * v0
    y2, v2 = y0 + 0.5 * dt * v0, v0 + 0.5 * dt * a1
    a2 = w2 * (x - y2) - c * v2
    y3, v3 = y0 + 0.5 * dt * v2, v0 + 0.5 * dt * a2
    a3 = w2 * (x - y3) - c * v3
    y4, v4 = y0 + dt * v3, v0 + dt * a3
    a4 = w2 * (x - y4) - c * v4
    return FilterState(y0 + dt / 6.0 * (v0 + 2 * v2 + 2 * v3 + v4),
                       v0 + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4))


class TorqueObserverState(NamedTuple):
    """Filters of the sensorless estimate: momentum J_j th_j' (its rate is the inertial torque) and the
    remaining terms B_j th_j' + G_j - K (th_1 - th_j)."""

    momentum: FilterState = FilterState()
    rest: FilterState = FilterState()


def spring_torque(K: float, theta_1: float, theta_j: float, measured: float | None = None) -> float:
    """Torque the VSA delivers to the link (N m): the measured one when the device reports it (it includes
    the deflection end stops, which K (th_1 - th_j) misses), else the linear spring K (th_1 - th_j)."""
    if measured is not None and math.isfinite(measured):
        return float(measured)
    return K * (theta_1 - theta_j)


def torque_observer_seed(plant: PvsedPlant, theta_j: float, dtheta_j: float, theta_1: float, K: float,
                         tau_j: float | None = None) -> TorqueObserverState:
    """Filters at rest on the first sample (no start-up transient); tau_j: measured spring torque (N m)."""
    rest = plant.B_j * dtheta_j + plant.gravity(theta_j) - spring_torque(K, theta_1, theta_j, tau_j)
    return TorqueObserverState(FilterState(plant.J_j * dtheta_j, 0.0), FilterState(rest, 0.0))


def torque_observer_step(plant: PvsedPlant, state: TorqueObserverState, theta_j: float, dtheta_j: float,
                         theta_1: float, K: float, dt: float, omega: float,
                         tau_j: float | None = None) -> tuple[float, TorqueObserverState]:
    """Sensorless human torque (eq. 6) with theta_j'' from filtered differentiation of the measured rate.

    Every term of eq. 6 passes through the same low-pass H (the inertial term as the rate state of H applied
    to J_j th_j'), so the estimate is H tau_h: low-passed but free of the spurious lag terms that filtering
    only the acceleration would add while the spring torque moves fast. tau_j: the measured spring torque
    (N m, incl. the deflection end stops); None uses K (th_1 - th_j), which reads an end-stop contact as a
    human push of the same size. Returns (tau_h_hat in N m, state).
    """
    mom = lowpass2_step(state.momentum, plant.J_j * dtheta_j, dt, omega)
    rest = lowpass2_step(state.rest, plant.B_j * dtheta_j + plant.gravity(theta_j)
                         - spring_torque(K, theta_1, theta_j, tau_j), dt, omega)
    return mom.rate + rest.value, TorqueObserverState(mom, rest)
