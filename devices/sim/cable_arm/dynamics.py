"""Rigid-body dynamics of the two-link arm in the vertical (sagittal) plane (angles: ``kinematics``).

    M(q) q̈ + C(q, q̇) q̇ + g(q) = τ

Each link is one rigid body on its joint (robot link + the patient's segment strapped to it, combined with
``anthropometry.combine``): mass m_i (kg), centre of mass at lc_i (m) from its proximal joint along the
link, inertia I_i (kg·m²) about that centre of mass. With h = m2 l1 lc2:

    M11 = I1 + I2 + m1 lc1² + m2 (l1² + lc2²) + 2 h cos q2     M12 = I2 + m2 lc2² + h cos q2
    M22 = I2 + m2 lc2²
    C   = −h sin q2 · [[q̇2, q̇1 + q̇2], [−q̇1, 0]]              (Christoffel symbols: Ṁ − 2C is skew)
    g1  = (m1 lc1 + m2 l1) g0 sin q1 + m2 lc2 g0 sin(q1 + q2)    g2 = m2 lc2 g0 sin(q1 + q2)

g(q) = ∂V/∂q with V = (m1 lc1 + m2 l1) g0 (1 − cos q1) + m2 lc2 g0 (1 − cos(q1 + q2)), zero with the arm
hanging. Matrices are returned as flat tuples of floats (row-major): two DOF do not pay numpy's per-call
cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from devices.sim.cable_arm.anthropometry import Segment

G0 = 9.81  # m/s²


@dataclass(frozen=True)
class ArmParams:
    """l1, l2: link lengths (m; l2 to the handle). m1, m2 (kg), lc1, lc2 (m), I1, I2 (kg·m², about the
    centre of mass): the two bodies. g0: gravitational acceleration (m/s²), along −y."""

    l1: float
    l2: float
    m1: float
    lc1: float
    I1: float
    m2: float
    lc2: float
    I2: float
    g0: float = G0

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "m1", "m2", "I1", "I2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} = {getattr(self, name)} must be positive")

    @classmethod
    def from_segments(cls, l1: float, l2: float, link1: Segment, link2: Segment, g0: float = G0) -> "ArmParams":
        return cls(l1=l1, l2=l2, m1=link1.mass, lc1=link1.com, I1=link1.inertia,
                   m2=link2.mass, lc2=link2.com, I2=link2.inertia, g0=g0)

    def as_model(self, prefix: str = "") -> dict[str, float]:
        """The parameters under their names (SI), for DeviceInfo.model."""
        return {f"{prefix}{name}": float(getattr(self, name))
                for name in ("l1", "l2", "m1", "lc1", "I1", "m2", "lc2", "I2", "g0")}


def mass_matrix(p: ArmParams, q2: float) -> tuple[float, float, float]:
    """(M11, M12, M22) in kg·m²; M21 = M12. Depends on the elbow angle only."""
    h = p.m2 * p.l1 * p.lc2
    c = h * math.cos(q2)
    m22 = p.I2 + p.m2 * p.lc2 * p.lc2
    return p.I1 + p.m1 * p.lc1 * p.lc1 + p.m2 * p.l1 * p.l1 + m22 + 2.0 * c, m22 + c, m22


def coriolis_matrix(p: ArmParams, q2: float, qd1: float, qd2: float) -> tuple[float, float, float, float]:
    """(C11, C12, C21, C22) in kg·m²/s, from the Christoffel symbols of M."""
    s = -p.m2 * p.l1 * p.lc2 * math.sin(q2)
    return s * qd2, s * (qd1 + qd2), -s * qd1, 0.0


def gravity(p: ArmParams, q1: float, q2: float) -> tuple[float, float]:
    """g(q) in N·m: the torques that hold the arm still against gravity."""
    g12 = p.m2 * p.lc2 * p.g0 * math.sin(q1 + q2)
    return (p.m1 * p.lc1 + p.m2 * p.l1) * p.g0 * math.sin(q1) + g12, g12


def potential_energy(p: ArmParams, q1: float, q2: float) -> float:
    """V(q) in J, zero with the arm hanging straight down."""
    return ((p.m1 * p.lc1 + p.m2 * p.l1) * p.g0 * (1.0 - math.cos(q1))
            + p.m2 * p.lc2 * p.g0 * (1.0 - math.cos(q1 + q2)))


def kinetic_energy(p: ArmParams, q2: float, qd1: float, qd2: float) -> float:
    """½ q̇ᵀ M(q) q̇ in J."""
    m11, m12, m22 = mass_matrix(p, q2)
    return 0.5 * (m11 * qd1 * qd1 + 2.0 * m12 * qd1 * qd2 + m22 * qd2 * qd2)


def inverse_dynamics(p: ArmParams, q1: float, q2: float, qd1: float, qd2: float,
                     qdd1: float, qdd2: float) -> tuple[float, float]:
    """τ = M q̈ + C q̇ + g (N·m)."""
    m11, m12, m22 = mass_matrix(p, q2)
    c11, c12, c21, _ = coriolis_matrix(p, q2, qd1, qd2)
    g1, g2 = gravity(p, q1, q2)
    return (m11 * qdd1 + m12 * qdd2 + c11 * qd1 + c12 * qd2 + g1,
            m12 * qdd1 + m22 * qdd2 + c21 * qd1 + g2)


def forward_dynamics(p: ArmParams, q1: float, q2: float, qd1: float, qd2: float,
                     tau1: float, tau2: float) -> tuple[float, float]:
    """q̈ = M⁻¹ (τ − C q̇ − g) in rad/s²."""
    m11, m12, m22 = mass_matrix(p, q2)
    c11, c12, c21, _ = coriolis_matrix(p, q2, qd1, qd2)
    g1, g2 = gravity(p, q1, q2)
    r1 = tau1 - c11 * qd1 - c12 * qd2 - g1
    r2 = tau2 - c21 * qd1 - g2
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det
