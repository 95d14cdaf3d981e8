"""Kinematics of the 2-DOF planar arm (end-effector robot, Mapping paper eq. 5).

Base frame: origin at the shoulder joint axis, x and y in the horizontal plane (metres). q1 (shoulder) is
the angle of the upper link from the x axis, q2 (elbow) the angle of the forearm link relative to the upper
link, both counter-clockwise positive (rad). The robot works in the "elbow positive" branch, q2 > 0, which
its elbow stops keep it in (see ``plant.ArmParams``).

    x = L1 cos q1 + L2 cos(q1 + q2),   y = L1 sin q1 + L2 sin(q1 + q2)
    J = [[−L1 s1 − L2 s12, −L2 s12], [L1 c1 + L2 c12, L2 c12]]      (Ẋ = J q̇; the paper prints Jᵀ)

Scalar ``math`` only: these run at the physics rate.
"""

from __future__ import annotations

import math


def forward(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float]:
    """Handle position (x, y) in m."""
    q12 = q1 + q2
    return l1 * math.cos(q1) + l2 * math.cos(q12), l1 * math.sin(q1) + l2 * math.sin(q12)


def jacobian(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float, float, float]:
    """J row-major (J11, J12, J21, J22), m/rad."""
    q12 = q1 + q2
    s12, c12 = math.sin(q12), math.cos(q12)
    return -l1 * math.sin(q1) - l2 * s12, -l2 * s12, l1 * math.cos(q1) + l2 * c12, l2 * c12


def handle_velocity(l1: float, l2: float, q1: float, q2: float, w1: float, w2: float) -> tuple[float, float]:
    """Ẋ = J q̇ (m/s)."""
    j11, j12, j21, j22 = jacobian(l1, l2, q1, q2)
    return j11 * w1 + j12 * w2, j21 * w1 + j22 * w2


def inverse(l1: float, l2: float, x: float, y: float) -> tuple[float, float]:
    """(q1, q2) in rad reaching (x, y) with q2 ≥ 0, q1 in (−π, π]. A point out of reach is pulled onto the reachable
    annulus (cos q2 clamped to [−1, 1]) instead of raising: a reference must never become NaN."""
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c2 = min(max(c2, -1.0), 1.0)
    q2 = math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
    if q1 <= -math.pi:  # the difference of two atan2 spans (−2π, 2π): back to (−π, π]
        q1 += 2.0 * math.pi
    elif q1 > math.pi:
        q1 -= 2.0 * math.pi
    return q1, q2


def joint_velocity(l1: float, l2: float, q1: float, q2: float, vx: float, vy: float) -> tuple[float, float]:
    """q̇ = J⁻¹ Ẋ (rad/s). det J = L1 L2 sin q2: the elbow stops keep q2 away from 0 and π."""
    j11, j12, j21, j22 = jacobian(l1, l2, q1, q2)
    det = j11 * j22 - j12 * j21
    return (j22 * vx - j12 * vy) / det, (j11 * vy - j21 * vx) / det


def joint_torque(l1: float, l2: float, q1: float, q2: float, fx: float, fy: float) -> tuple[float, float]:
    """τ = Jᵀ F (N·m) of a force F (N) at the handle (paper eq. 4)."""
    j11, j12, j21, j22 = jacobian(l1, l2, q1, q2)
    return j11 * fx + j21 * fy, j12 * fx + j22 * fy
