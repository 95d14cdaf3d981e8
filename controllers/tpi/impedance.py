"""Position-based impedance (TPI eq. 24-26) and the reference filter that feeds the backstepping law.

Reading (SCIENCE.md): the deflection Delta = theta_jd - theta_jr of the compliant reference from the
healthy-arm reference obeys  M_m Delta'' + B_m Delta' + K_m Delta = tau_h_hat,  K_m = K^TPI,
B_m = v_m sqrt(K_m). A positive (flexing) human torque gives a positive Delta: the device yields in the
direction the patient pushes, by tau_h / K_m at rest. Units: rad, N m, N m/rad, kg m^2.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class ImpedanceState(NamedTuple):
    """Deflection Delta (rad) and its rate (rad/s)."""

    delta: float = 0.0
    ddelta: float = 0.0


def impedance_accel(delta: float, ddelta: float, tau_h: float, M_m: float, K_m: float, v_m: float) -> float:
    """Delta'' from eq. 24 (rad/s^2)."""
    return (tau_h - v_m * math.sqrt(K_m) * ddelta - K_m * delta) / M_m


def impedance_step(state: ImpedanceState, tau_h: float, dt: float, M_m: float, K_m: float, v_m: float) -> ImpedanceState:
    """Advance the admittance by dt (RK4) with tau_h (N m) and K_m (N m/rad) held over the step."""
    # RK4 on (Delta, Delta') with Delta'' = impedance_accel(...), written out on floats (the per-step cost)
    b = v_m * math.sqrt(K_m)
    d0, v0 = state.delta, state.ddelta
    a1 = (tau_h - b * v0 - K_m * d0) / M_m
    d2, v2 = d0 + 0.5 * dt * v0, v0 + 0.5 * dt * a1
    a2 = (tau_h - b * v2 - K_m * d2) / M_m
    d3, v3 = d0 + 0.5 * dt * v2, v0 + 0.5 * dt * a2
    a3 = (tau_h - b * v3 - K_m * d3) / M_m
    d4, v4 = d0 + dt * v3, v0 + dt * a3
    a4 = (tau_h - b * v4 - K_m * d4) / M_m
    return ImpedanceState(
        d0 + dt / 6.0 * (v0 + 2 * v2 + 2 * v3 + v4),
        v0 + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4),
    )


class CatchUpState(NamedTuple):
    """Start-up offset of the compliant reference (rad) and its rate (rad/s); both decay to 0."""

    offset: float = 0.0
    rate: float = 0.0


def catch_up_step(s: CatchUpState, dt: float, time_constant: float, max_rate: float) -> CatchUpState:
    """Advance o'' = -2 w o' - w^2 o (critically damped, w = 1 / time_constant) by dt, |o'| <= max_rate.

    The offset starts at the gap between the link and the healthy arm (and their speed difference) and
    closes without overshoot, at most at max_rate (rad/s); exact closed form inside the rate limit.
    time_constant in s.
    """
    if s.offset == 0.0 and s.rate == 0.0:
        return s
    w = 1.0 / time_constant
    A, B = s.offset, s.rate + w * s.offset  # o(t) = (A + B t) exp(-w t)
    decay = math.exp(-w * dt)
    offset = (A + B * dt) * decay
    rate = (B - w * (A + B * dt)) * decay
    if abs(rate) > max_rate:  # at the speed limit: move at it
        rate = math.copysign(max_rate, rate)
        offset = s.offset + rate * dt
        if offset * s.offset < 0.0:  # never beyond the target
            offset, rate = 0.0, 0.0
    if abs(offset) < 1e-9 and abs(rate) < 1e-9:
        return CatchUpState()
    return CatchUpState(offset, rate)


class ReferenceFilterState(NamedTuple):
    """Smoothed reference y and its first three derivatives (rad, rad/s, rad/s^2, rad/s^3)."""

    y: float = 0.0
    y1: float = 0.0
    y2: float = 0.0
    y3: float = 0.0


def _ref_coeffs(p: float) -> tuple[float, float, float, float]:
    # (s + p)^4 = s^4 + 4p s^3 + 6p^2 s^2 + 4p^3 s + p^4
    return 4.0 * p, 6.0 * p * p, 4.0 * p ** 3, p ** 4


def reference_jerk_rate(s: ReferenceFilterState, u: float, du: float, p: float) -> float:
    """y'''' of the filter y'''' = -c3 y''' - c2 y'' - c1 (y' - u') - c0 (y - u)."""
    c3, c2, c1, c0 = _ref_coeffs(p)
    return -c3 * s.y3 - c2 * s.y2 - c1 * (s.y1 - du) - c0 * (s.y - u)


def reference_filter_step(s: ReferenceFilterState, u: float, du: float, dt: float, p: float) -> ReferenceFilterState:
    """Advance the 4th-order reference filter by dt (RK4; u extrapolated as u + du t over the step).

    Transfer (c1 s + c0) / (s + p)^4 with the reference rate fed forward: a ramp is followed without lag,
    a sinusoid of frequency w with a relative error of about 6 (w / p)^2. The states are exact
    derivatives of the filtered reference, which the backstepping law needs up to 4th order. p in rad/s.
    """
    # RK4 written out on floats (the per-step cost); the same operations as
    # k = (y1, y2, y3, reference_jerk_rate(x, u + du t, du, p)) at the four stages
    c3, c2, c1, c0 = _ref_coeffs(p)
    y, y1, y2, y3 = s.y, s.y1, s.y2, s.y3
    half = 0.5 * dt
    j1 = -c3 * y3 - c2 * y2 - c1 * (y1 - du) - c0 * (y - (u + du * 0.0))
    b0, b1, b2, b3 = y + half * y1, y1 + half * y2, y2 + half * y3, y3 + half * j1
    j2 = -c3 * b3 - c2 * b2 - c1 * (b1 - du) - c0 * (b0 - (u + du * half))
    e0, e1, e2, e3 = y + half * b1, y1 + half * b2, y2 + half * b3, y3 + half * j2
    j3 = -c3 * e3 - c2 * e2 - c1 * (e1 - du) - c0 * (e0 - (u + du * half))
    g0, g1, g2, g3 = y + dt * e1, y1 + dt * e2, y2 + dt * e3, y3 + dt * j3
    j4 = -c3 * g3 - c2 * g2 - c1 * (g1 - du) - c0 * (g0 - (u + du * dt))
    h = dt / 6.0
    return ReferenceFilterState(
        y + h * (y1 + 2 * b1 + 2 * e1 + g1),
        y1 + h * (y2 + 2 * b2 + 2 * e2 + g2),
        y2 + h * (y3 + 2 * b3 + 2 * e3 + g3),
        y3 + h * (j1 + 2 * j2 + 2 * j3 + j4),
    )
