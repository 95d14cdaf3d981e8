"""Backstepping position control of the PVSED (TPI eq. 28-31), derived from the plant in plant.py.

States z1 = th_j, z2 = th_j', z3 = th_1, z4 = th_1'; reference z1d with derivatives r0..r4.
    e = z1d - z1,          z2d = z1d' + k1 e,                         delta = z2d - z2
    z3d = z1 + [J_j (e + z2d' + k2 delta) + B_j z2 + G_j] / K        (eq. 28)
    Ups = z3d - z3,        z4d = z3d' + k3 Ups + K / (J_j w) delta,     Gam = z4d - z4
    tau_1 = J_1 (z4d' + k4 Gam + Ups) + B_1 z4 + K (z3 - z1)          (eq. 30, gamma_1 = 1)
With tau_h = 0 the errors obey
    e' = -k1 e + delta,  delta' = -e - k2 delta + (K/J_j) Ups,  Ups' = -K/(J_j w) delta - k3 Ups + Gam,
    Gam' = -Ups - k4 Gam,
so V = (e^2 + delta^2 + w Ups^2 + w Gam^2) / 2 has V' = -k1 e^2 - k2 delta^2 - w k3 Ups^2 - w k4 Gam^2 <= 0
for any constant weight w > 0 (also with a time-varying K). The paper's V is w = 1 (its V adds rad^2 and
rad^2/s^2, so w carries the unit 1/s^2 and is a free design choice). Erratum: the printed eq. 31
(z4d = z3d' + k3 Ups) lacks the cross term; without it V' keeps an indefinite delta*Ups term.

Why w matters on the device: z4d' contains (K / (J_j w)) delta' and delta' contains the measured spring
torque, so tau_1 feeds the motor position back with a stiffness J_1 K^2 / (J_j^2 w). For w = 1 and
K = 119.49 that is ~260 N m/rad against the physical 119 N m/rad, a ~44 Hz motor mode; with the command
arriving one or two control periods late it loses its damping (limit cycle at the torque limit). A larger
w makes that term small while V' <= 0 still holds.

The virtual-control derivatives z2d', z3d', z4d' are computed analytically from the model (not by
numerical differentiation), including a time-varying K through dK, ddK. Device limits
(:class:`BacksteppingLimits`) clip the demanded spring torque and deflection smoothly, derivatives by the
chain rule, and saturate tau_1. Units: rad, rad/s, N m/rad, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .plant import PvsedPlant


@dataclass(frozen=True)
class BacksteppingGains:
    """k1, k2 (outer, 1/s), k3, k4 (inner, 1/s); w (1/s^2), the Lyapunov weight of the motor errors; all > 0.
    The paper's values are 0.68, 0.42, 100, 50 and w = 1."""

    k1: float = 0.68
    k2: float = 0.42
    k3: float = 100.0
    k4: float = 50.0
    w: float = 1.0


@dataclass(frozen=True)
class BacksteppingLimits:
    """What the device can deliver (inf: unlimited, the paper's law).

    spring_torque: largest spring torque the virtual control N may demand (N m); the motor has to hold it.
    deflection: largest spring deflection z3d - z1 it may demand (rad), inside the VSA's end stops.
    motor_torque: saturation of the returned tau_1 (N m).
    sharpness: b L of the smooth clip (:func:`soft_clip`): identity to within 1 % up to ~0.6 L.
    """

    spring_torque: float = math.inf
    deflection: float = math.inf
    motor_torque: float = math.inf
    sharpness: float = 5.0


_LOG_2 = math.log(2.0)


def _logcosh(y: float) -> float:
    """ln cosh y without overflow."""
    a = abs(y)
    return a + math.log1p(math.exp(-2.0 * a)) - _LOG_2


def soft_clip(x: float, limit: float, sharpness: float = 5.0) -> tuple[float, float, float]:
    """Smooth saturation s(x) = ln(cosh b(x + L) / cosh b(x - L)) / (2b), b = sharpness / L, and s', s''.

    s(x) ~ x for |x| well below L, tends to +-L (never beyond), is odd and C-infinity, so the analytic
    derivatives of a clipped virtual control stay exact. limit = inf returns (x, 1, 0).
    """
    if not math.isfinite(limit):
        return x, 1.0, 0.0
    b = sharpness / limit
    yp, ym = b * (x + limit), b * (x - limit)
    tp, tm = math.tanh(yp), math.tanh(ym)
    value = (_logcosh(yp) - _logcosh(ym)) / (2.0 * b)
    return value, 0.5 * (tp - tm), 0.5 * b * ((1.0 - tp * tp) - (1.0 - tm * tm))


class BacksteppingResult(NamedTuple):
    """Motor torque tau_1 (N m, saturated), the errors e, delta, Ups, Gam, the virtual motor position z3d
    (rad), the demanded spring torque N before its clip (N m) and tau_1 before saturation (N m)."""

    tau_1: float
    e: float
    delta: float
    upsilon: float
    gamma: float
    theta_1_desired: float
    spring_torque_demand: float = 0.0
    tau_1_unsaturated: float = 0.0

    @property
    def lyapunov(self) -> float:
        """V = (e^2 + delta^2 + Ups^2 + Gam^2) / 2 (the paper's weight w = 1)."""
        return self.lyapunov_weighted(1.0)

    def lyapunov_weighted(self, w: float) -> float:
        """V = (e^2 + delta^2 + w Ups^2 + w Gam^2) / 2, non-increasing for the law with weight w."""
        return 0.5 * (self.e ** 2 + self.delta ** 2 + w * (self.upsilon ** 2 + self.gamma ** 2))

    @property
    def saturated(self) -> bool:
        return self.tau_1 != self.tau_1_unsaturated


def backstepping_control(plant: PvsedPlant, gains: BacksteppingGains, K: float, z, ref,
                         dK: float = 0.0, ddK: float = 0.0, tau_j: float | None = None,
                         limits: BacksteppingLimits | None = None, tau_h: float = 0.0) -> BacksteppingResult:
    """Motor torque for state z = (th_j, th_j', th_1, th_1') and reference ref = (r0, r1, r2, r3, r4).

    K: current VSA stiffness (N m/rad, > 0); dK, ddK its first two time derivatives (exact V' <= 0 needs
    them; zero for a constant stiffness). tau_j: measured spring torque (N m); it replaces K (z3 - z1) in
    the link's model acceleration and in the cancellation of the spring's reaction on the motor, so an
    end-stop contact is seen for what it is. limits: the device's capabilities; the demanded spring torque
    N and deflection N / K are smoothly clipped (:func:`soft_clip`, derivatives by the chain rule), so the
    motor never chases a deflection beyond the end stops or a torque it cannot hold, and tau_1 is
    saturated. Inside the limits (and tau_j = K (z3 - z1)) the law is exactly the one above.
    """
    z1, z2, z3, z4 = z
    r0, r1, r2, r3, r4 = ref
    k1, k2, k3, k4 = gains.k1, gains.k2, gains.k3, gains.k4
    Jj, Bj, J1, B1 = plant.J_j, plant.B_j, plant.J_1, plant.B_1
    lim = limits or BacksteppingLimits()
    mgl = plant.m_f * plant.g * plant.l_f
    s, c = math.sin(z1), math.cos(z1)
    G, dG, ddG = mgl * s, mgl * c, -mgl * s  # G and its derivatives w.r.t. th_j
    spring = K * (z3 - z1) if tau_j is None or not math.isfinite(tau_j) else float(tau_j)

    # model accelerations of the link: a2 = z2', a2d = z2'' (tau_h: the estimated human torque, held)
    a2 = (spring + tau_h - Bj * z2 - G) / Jj
    a2d = (dK * (z3 - z1) + K * (z4 - z2) - Bj * a2 - dG * z2) / Jj

    e, de = r0 - z1, r1 - z2
    dde, ddde = r2 - a2, r3 - a2d
    z2d = r1 + k1 * e
    dz2d, ddz2d, dddz2d = r2 + k1 * de, r3 + k1 * dde, r4 + k1 * ddde
    delta = z2d - z2
    ddelta = dz2d - a2
    dddelta = ddz2d - a2d

    N = Jj * (e + dz2d + k2 * delta) + Bj * z2 + G
    dN = Jj * (de + ddz2d + k2 * ddelta) + Bj * a2 + dG * z2
    ddN = Jj * (dde + dddz2d + k2 * dddelta) + Bj * a2d + ddG * z2 * z2 + dG * a2
    demand = N
    if math.isfinite(lim.spring_torque):  # the spring torque the motor can hold
        v, d1, d2 = soft_clip(N, lim.spring_torque, lim.sharpness)
        N, dN, ddN = v, d1 * dN, d2 * dN * dN + d1 * ddN

    # deflection u = N / K and its derivatives
    iK = 1.0 / K
    u = N * iK
    du = dN * iK - N * dK * iK * iK
    ddu = ddN * iK - 2.0 * dN * dK * iK * iK - N * ddK * iK * iK + 2.0 * N * dK * dK * iK ** 3
    if math.isfinite(lim.deflection):  # inside the end stops
        v, d1, d2 = soft_clip(u, lim.deflection, lim.sharpness)
        u, du, ddu = v, d1 * du, d2 * du * du + d1 * ddu
    z3d, dz3d, ddz3d = z1 + u, z2 + du, a2 + ddu

    ups = z3d - z3
    dups = dz3d - z4
    cross, dcross = K / (Jj * gains.w), dK / (Jj * gains.w)  # cancels the delta-Ups coupling K / J_j in V'
    z4d = dz3d + k3 * ups + cross * delta
    dz4d = ddz3d + k3 * dups + dcross * delta + cross * ddelta
    gam = z4d - z4

    tau_1 = J1 * (dz4d + k4 * gam + ups) + B1 * z4 + spring
    sat = min(max(tau_1, -lim.motor_torque), lim.motor_torque)
    return BacksteppingResult(sat, e, delta, ups, gam, z3d, demand, tau_1)
