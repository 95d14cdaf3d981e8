"""Backstepping position control of the PVSED (TPI eq. 28-31), derived from the plant in plant.py.

States z1 = th_j, z2 = th_j', z3 = th_1, z4 = th_1'; reference z1d with derivatives r0..r4.
    e = z1d - z1,          z2d = z1d' + k1 e,                         delta = z2d - z2
    z3d = z1 + [J_j (e + z2d' + k2 delta) + B_j z2 + G_j] / K        (eq. 28)
    Ups = z3d - z3,        z4d = z3d' + k3 Ups + (K / J_j) delta,       Gam = z4d - z4
    tau_1 = J_1 (z4d' + k4 Gam + Ups) + B_1 z4 + K (z3 - z1)          (eq. 30, gamma_1 = 1)
With tau_h = 0 the errors obey
    e' = -k1 e + delta,  delta' = -e - k2 delta + (K/J_j) Ups,  Ups' = -(K/J_j) delta - k3 Ups + Gam,
    Gam' = -Ups - k4 Gam,
so V = (e^2 + delta^2 + Ups^2 + Gam^2) / 2 has V' = -k1 e^2 - k2 delta^2 - k3 Ups^2 - k4 Gam^2 <= 0.
Erratum: the printed eq. 31 (z4d = z3d' + k3 Ups) lacks the cross term (K/J_j) delta; without it V' keeps
an indefinite delta*Ups term. The virtual-control derivatives z2d', z3d', z4d' are computed analytically
from the model (not by numerical differentiation), including a time-varying K through dK, ddK.
Units: rad, rad/s, N m/rad, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .plant import PvsedPlant


@dataclass(frozen=True)
class BacksteppingGains:
    """k1, k2 (outer, 1/s), k3, k4 (inner, 1/s); all > 0. The paper's values are 0.68, 0.42, 100, 50."""

    k1: float = 0.68
    k2: float = 0.42
    k3: float = 100.0
    k4: float = 50.0


@dataclass(frozen=True)
class BacksteppingResult:
    """Motor torque tau_1 (N m), the errors e, delta, Ups, Gam and the virtual motor position z3d (rad)."""

    tau_1: float
    e: float
    delta: float
    upsilon: float
    gamma: float
    theta_1_desired: float

    @property
    def lyapunov(self) -> float:
        """V = (e^2 + delta^2 + Ups^2 + Gam^2) / 2."""
        return 0.5 * (self.e ** 2 + self.delta ** 2 + self.upsilon ** 2 + self.gamma ** 2)


def backstepping_control(plant: PvsedPlant, gains: BacksteppingGains, K: float, z, ref,
                         dK: float = 0.0, ddK: float = 0.0) -> BacksteppingResult:
    """Motor torque for state z = (th_j, th_j', th_1, th_1') and reference ref = (r0, r1, r2, r3, r4).

    K: current VSA stiffness (N m/rad, > 0); dK, ddK its first two time derivatives (exact V' <= 0 needs
    them; zero for a constant stiffness).
    """
    z1, z2, z3, z4 = z
    r0, r1, r2, r3, r4 = ref
    k1, k2, k3, k4 = gains.k1, gains.k2, gains.k3, gains.k4
    Jj, Bj, J1, B1 = plant.J_j, plant.B_j, plant.J_1, plant.B_1
    mgl = plant.m_f * plant.g * plant.l_f
    s, c = math.sin(z1), math.cos(z1)
    G, dG, ddG = mgl * s, mgl * c, -mgl * s  # G and its derivatives w.r.t. th_j

    # model accelerations of the link (tau_h = 0): a2 = z2', a2d = z2''
    a2 = (K * (z3 - z1) - Bj * z2 - G) / Jj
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

    iK = 1.0 / K
    z3d = z1 + N * iK
    dz3d = z2 + dN * iK - N * dK * iK * iK
    ddz3d = a2 + ddN * iK - 2.0 * dN * dK * iK * iK - N * ddK * iK * iK + 2.0 * N * dK * dK * iK ** 3

    ups = z3d - z3
    dups = dz3d - z4
    z4d = dz3d + k3 * ups + K / Jj * delta
    dz4d = ddz3d + k3 * dups + dK / Jj * delta + K / Jj * ddelta
    gam = z4d - z4

    tau_1 = J1 * (dz4d + k4 * gam + ups) + B1 * z4 + K * (z3 - z1)
    return BacksteppingResult(tau_1, e, delta, ups, gam, z3d)
