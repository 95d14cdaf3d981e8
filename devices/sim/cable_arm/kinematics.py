"""Kinematics of the two-link arm in the sagittal plane.

Frame: origin at the shoulder joint, x forward (anterior), y up; the arm moves in the x–y plane.
Angles (rad): q1 = shoulder flexion, 0 with the upper arm hanging straight down, positive raising it
forward; q2 = elbow flexion, 0 with the elbow straight, positive bending it (the forearm turns the same
way as the upper arm). Link lengths l1 (shoulder → elbow) and l2 (elbow → end-effector, the handle) in m.

    elbow  = ( l1 sin q1,                    −l1 cos q1 )
    handle = ( l1 sin q1 + l2 sin(q1 + q2),  −l1 cos q1 − l2 cos(q1 + q2) )

Inverse kinematics takes the elbow-flexed branch (q2 ≥ 0), the only one a human elbow has. Scalar
``math`` throughout: these run at the physics rate.
"""

from __future__ import annotations

import math


def forward(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float]:
    """Handle position (x, y) in m."""
    a = q1 + q2
    return l1 * math.sin(q1) + l2 * math.sin(a), -l1 * math.cos(q1) - l2 * math.cos(a)


def elbow(l1: float, q1: float) -> tuple[float, float]:
    """Elbow position (x, y) in m."""
    return l1 * math.sin(q1), -l1 * math.cos(q1)


def jacobian(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float, float, float]:
    """J = ∂(x, y)/∂(q1, q2) as (J11, J12, J21, J22) in m/rad."""
    a = q1 + q2
    c1, s1, ca, sa = math.cos(q1), math.sin(q1), math.cos(a), math.sin(a)
    return l1 * c1 + l2 * ca, l2 * ca, l1 * s1 + l2 * sa, l2 * sa


def jacobian_dot_qd(l1: float, l2: float, q1: float, q2: float, qd1: float, qd2: float) -> tuple[float, float]:
    """J̇(q, q̇)·q̇ in m/s²: the acceleration of the handle when q̈ = 0."""
    a, ad = q1 + q2, qd1 + qd2
    return (-l1 * math.sin(q1) * qd1 * qd1 - l2 * math.sin(a) * ad * ad,
            l1 * math.cos(q1) * qd1 * qd1 + l2 * math.cos(a) * ad * ad)


def inverse(l1: float, l2: float, x: float, y: float) -> tuple[float, float]:
    """(q1, q2) that put the handle at (x, y), elbow flexed (q2 ≥ 0). ValueError outside the workspace."""
    r2 = x * x + y * y
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"point ({x:.3f}, {y:.3f}) m is out of reach of links {l1:.3f} + {l2:.3f} m")
    q2 = math.acos(c2)
    # angle of the shoulder → handle line from straight down, minus the offset the bent elbow adds
    q1 = math.atan2(x, -y) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
    return q1, q2


def solve(j: tuple[float, float, float, float], b1: float, b2: float) -> tuple[float, float]:
    """J⁻¹·b for a 2×2 matrix given as (J11, J12, J21, J22). ZeroDivisionError at a singularity."""
    j11, j12, j21, j22 = j
    det = j11 * j22 - j12 * j21
    return (j22 * b1 - j12 * b2) / det, (j11 * b2 - j21 * b1) / det


def joint_velocity(l1: float, l2: float, q1: float, q2: float, xd: float, yd: float) -> tuple[float, float]:
    """q̇ = J⁻¹ ẋ (rad/s) for a handle velocity (m/s)."""
    return solve(jacobian(l1, l2, q1, q2), xd, yd)


def joint_acceleration(l1: float, l2: float, q1: float, q2: float, qd1: float, qd2: float,
                       xdd: float, ydd: float) -> tuple[float, float]:
    """q̈ = J⁻¹ (ẍ − J̇ q̇) (rad/s²) for a handle acceleration (m/s²)."""
    bx, by = jacobian_dot_qd(l1, l2, q1, q2, qd1, qd2)
    return solve(jacobian(l1, l2, q1, q2), xdd - bx, ydd - by)
