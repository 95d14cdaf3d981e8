"""Kinematics and rigid-body dynamics of a 2-DOF planar arm (Mapping paper eq. 4-5 and Table 1).

Frames: origin at the shoulder joint axis, x and y in the horizontal plane (m). q1 is the angle of the upper
link from the x axis, q2 the angle of the forearm link relative to the upper link, counter-clockwise (rad).
The arm works in the "elbow positive" branch, 0 < q2 < pi.

    X = (L1 c1 + L2 c12, L1 s1 + L2 s12),   J = [[-L1 s1 - L2 s12, -L2 s12], [L1 c1 + L2 c12, L2 c12]]

(the paper's eq. 5 prints J^T). Dynamics in the horizontal plane (no gravity), standard two-link form
(SCIENCE.md section 4 erratum: not the paper's eq. 6-8):

    M(q) q'' + C(q, q') q' = tau + J^T F
    M11 = I1 + I2 + m1 lc1^2 + m2 (L1^2 + lc2^2 + 2 L1 lc2 c2),  M12 = I2 + m2 (lc2^2 + L1 lc2 c2),
    M22 = I2 + m2 lc2^2,    C = h [[-q2', -(q1' + q2')], [q1', 0]],  h = m2 L1 lc2 s2

plus an endpoint mass M_e = diag(m_x, m_y) at the tip (handle, and the hand that moves with it):
J^T M_e J in M and J^T M_e J' in C. M is symmetric positive definite and M' - 2C is skew-symmetric.
Scalar ``math`` on tuples: this runs every control period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ELBOW_MARGIN = 0.05  # rad: the inverse kinematics keeps q2 in [margin, pi - margin], J stays invertible


@dataclass(frozen=True)
class ArmModel:
    """Lengths (m), masses (kg), centres of mass (m from the proximal joint), inertias about the centre of
    mass (kg m^2), endpoint mass per axis (kg)."""

    L1: float = 0.22815
    L2: float = 0.180
    m1: float = 0.76
    m2: float = 0.148
    lc1: float = 0.22815 / 2.0
    lc2: float = 0.180 / 2.0
    I1: float = 0.76 * 0.22815 ** 2 / 12.0
    I2: float = 0.148 * 0.180 ** 2 / 12.0
    endpoint_mass_x: float = 0.25
    endpoint_mass_y: float = 0.25


def forward(arm: ArmModel, q1: float, q2: float) -> tuple[float, float]:
    """Endpoint position (x, y) in m."""
    q12 = q1 + q2
    return arm.L1 * math.cos(q1) + arm.L2 * math.cos(q12), arm.L1 * math.sin(q1) + arm.L2 * math.sin(q12)


def jacobian(arm: ArmModel, q1: float, q2: float) -> tuple[float, float, float, float]:
    """J row-major (J11, J12, J21, J22) in m/rad: X' = J q'."""
    q12 = q1 + q2
    s12, c12 = math.sin(q12), math.cos(q12)
    return (-arm.L1 * math.sin(q1) - arm.L2 * s12, -arm.L2 * s12,
            arm.L1 * math.cos(q1) + arm.L2 * c12, arm.L2 * c12)


def jacobian_rate(arm: ArmModel, q1: float, q2: float, w1: float, w2: float) -> tuple[float, float, float, float]:
    """dJ/dt row-major (m/(rad s)) at joint speeds (w1, w2) rad/s."""
    q12, w12 = q1 + q2, w1 + w2
    s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q12), math.cos(q12)
    return (-arm.L1 * c1 * w1 - arm.L2 * c12 * w12, -arm.L2 * c12 * w12,
            -arm.L1 * s1 * w1 - arm.L2 * s12 * w12, -arm.L2 * s12 * w12)


def inverse(arm: ArmModel, x: float, y: float) -> tuple[float, float]:
    """(q1, q2) reaching (x, y) in the elbow-positive branch. A point outside [margin, pi - margin] of the
    elbow (out of reach, or at the straight/folded singularity) is pulled onto that boundary: a reference
    never becomes NaN and J stays invertible."""
    l1, l2 = arm.L1, arm.L2
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    q2 = math.acos(min(max(c2, -1.0), 1.0))
    q2 = min(max(q2, ELBOW_MARGIN), math.pi - ELBOW_MARGIN)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    if q1 <= -math.pi:
        q1 += 2.0 * math.pi
    elif q1 > math.pi:
        q1 -= 2.0 * math.pi
    return q1, q2


def solve2(j: tuple[float, float, float, float], b1: float, b2: float) -> tuple[float, float]:
    """x with J x = b for a row-major 2x2 J."""
    j11, j12, j21, j22 = j
    det = j11 * j22 - j12 * j21
    return (j22 * b1 - j12 * b2) / det, (j11 * b2 - j21 * b1) / det


def joint_torque(arm: ArmModel, q1: float, q2: float, fx: float, fy: float) -> tuple[float, float]:
    """tau = J^T(q) F (N m) of an endpoint force F (N), paper eq. 4."""
    j11, j12, j21, j22 = jacobian(arm, q1, q2)
    return j11 * fx + j21 * fy, j12 * fx + j22 * fy


def mass_matrix(arm: ArmModel, q1: float, q2: float) -> tuple[float, float, float]:
    """(M11, M12, M22) in kg m^2, links plus endpoint mass."""
    c2 = math.cos(q2)
    a = arm.m2 * arm.L1 * arm.lc2
    m22 = arm.I2 + arm.m2 * arm.lc2 ** 2
    m12 = m22 + a * c2
    m11 = arm.I1 + arm.m1 * arm.lc1 ** 2 + arm.I2 + arm.m2 * (arm.L1 ** 2 + arm.lc2 ** 2) + 2.0 * a * c2
    ja, jb, jc, jd = jacobian(arm, q1, q2)
    mx, my = arm.endpoint_mass_x, arm.endpoint_mass_y
    return m11 + mx * ja * ja + my * jc * jc, m12 + mx * ja * jb + my * jc * jd, m22 + mx * jb * jb + my * jd * jd


def coriolis_matrix(arm: ArmModel, q1: float, q2: float, w1: float, w2: float) -> tuple[float, float, float, float]:
    """C(q, q') row-major (N m s/rad): links (Christoffel form) + J^T M_e J'."""
    h = arm.m2 * arm.L1 * arm.lc2 * math.sin(q2)
    ja, jb, jc, jd = jacobian(arm, q1, q2)
    da, db, dc, dd = jacobian_rate(arm, q1, q2, w1, w2)
    mx, my = arm.endpoint_mass_x, arm.endpoint_mass_y
    return (-h * w2 + ja * mx * da + jc * my * dc, -h * (w1 + w2) + ja * mx * db + jc * my * dd,
            h * w1 + jb * mx * da + jd * my * dc, jb * mx * db + jd * my * dd)


def inverse_dynamics(arm: ArmModel, q: tuple[float, float], qd: tuple[float, float],
                     qdd: tuple[float, float]) -> tuple[float, float]:
    """M(q) q'' + C(q, q') q' (N m)."""
    m11, m12, m22 = mass_matrix(arm, q[0], q[1])
    c11, c12, c21, c22 = coriolis_matrix(arm, q[0], q[1], qd[0], qd[1])
    return (m11 * qdd[0] + m12 * qdd[1] + c11 * qd[0] + c12 * qd[1],
            m12 * qdd[0] + m22 * qdd[1] + c21 * qd[0] + c22 * qd[1])


def joint_reference(arm: ArmModel, x: tuple[float, float], xd: tuple[float, float],
                    xdd: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """Task-space reference (m, m/s, m/s^2) -> joint reference (rad, rad/s, rad/s^2):
    q = IK(x), q' = J^-1 x', q'' = J^-1 (x'' - J' q')."""
    q1, q2 = inverse(arm, x[0], x[1])
    j = jacobian(arm, q1, q2)
    w1, w2 = solve2(j, xd[0], xd[1])
    da, db, dc, dd = jacobian_rate(arm, q1, q2, w1, w2)
    a1, a2 = solve2(j, xdd[0] - da * w1 - db * w2, xdd[1] - dc * w1 - dd * w2)
    return (q1, q2), (w1, w2), (a1, a2)
