"""The training task: the handle follows an ellipse in the sagittal plane (the desired trajectory x_d(t)
of the PPC paper, whose shape the paper does not give; this one is ours).

Session time τ (s) runs from the task's anchor — the device's activation — with the arm wherever it is
then (q0, usually hanging at rest):

1. approach, 0 ≤ τ < approach_s (6 s, the paper's trials start at 6 s): a quintic in joint space from q0
   to the ellipse's start posture, zero velocity and acceleration at both ends;
2. the ellipse, τ ≥ approach_s: x_d = (cx + rx sin s, cy − ry cos s) from its lowest point, forward and
   up (counter-clockwise seen from the patient's right), with the phase speed ṡ rising from 0 to 2π/period
   over ramp_s by a quintic smoothstep, so that the reference is twice differentiable throughout;
   joint reference by inverse kinematics, q̇_d = J⁻¹ ẋ_d, q̈_d = J⁻¹ (ẍ_d − J̇ q̇_d).
Before the anchor (τ < 0) the reference holds q0.

Defaults: a circle of radius 0.10 m centred 0.45 m in front of and 0.15 m below the shoulder, period 8 s
(handle speed 0.079 m/s). For the default subject (links 0.344 + 0.350 m) the shoulder moves between ≈ 7°
and 41° of flexion and the elbow between ≈ 68° and 115°, well away from the straight-arm singularity; the
start posture is (18°, 84°). Holding the coupled arm there takes 6.7 … 15 N·m at the shoulder and
3.8 … 5.3 N·m at the elbow (the patient's own arm alone: up to 9.3 and 3.2 N·m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from devices.sim.cable_arm import kinematics as kin

ELBOW_MIN_MARGIN = math.radians(20.0)  # the path must keep the elbow this far from straight (singular)


@dataclass(frozen=True)
class EllipseTask:
    """centre_x, centre_y (m, from the shoulder; x forward, y up), radius_x, radius_y (m), period_s (s),
    approach_s: time to bring the arm from its posture at the anchor to the path (s), ramp_s: time over
    which the phase speed rises to its value (s)."""

    centre_x: float = 0.45
    centre_y: float = -0.15
    radius_x: float = 0.10
    radius_y: float = 0.10
    period_s: float = 8.0
    approach_s: float = 6.0
    ramp_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("radius_x", "radius_y", "period_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"task {name} = {getattr(self, name)} must be positive")
        for name in ("approach_s", "ramp_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"task {name} = {getattr(self, name)} must be ≥ 0")

    @property
    def omega(self) -> float:
        """Phase speed on the ellipse (rad/s)."""
        return 2.0 * math.pi / self.period_s


def phase(task: EllipseTask, tau: float) -> tuple[float, float, float]:
    """(s, ṡ, s̈) on the ellipse at τ s after the approach (τ ≥ 0)."""
    w, ramp = task.omega, task.ramp_s
    if tau >= ramp:
        return w * (tau - 0.5 * ramp), w, 0.0
    u = tau / ramp
    u2 = u * u
    return (w * ramp * u2 * u2 * (2.5 - 3.0 * u + u2), w * u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
            w / ramp * 30.0 * u2 * (1.0 - u) * (1.0 - u))


def ellipse(task: EllipseTask, s: float, sd: float = 0.0, sdd: float = 0.0) -> tuple[float, ...]:
    """Handle (x, y, ẋ, ẏ, ẍ, ÿ) in m, m/s, m/s² at phase s with phase rates ṡ, s̈."""
    c, n = math.cos(s), math.sin(s)
    rx, ry = task.radius_x, task.radius_y
    return (task.centre_x + rx * n, task.centre_y - ry * c, rx * c * sd, ry * n * sd,
            rx * (c * sdd - n * sd * sd), ry * (n * sdd + c * sd * sd))


def start_posture(task: EllipseTask, l1: float, l2: float) -> tuple[float, float]:
    """Joint angles (rad) at the ellipse's first point."""
    x, y = ellipse(task, 0.0)[:2]
    return kin.inverse(l1, l2, x, y)


@dataclass(frozen=True)
class TaskPath:
    """The task for one arm: links l1, l2 (m) and the start posture (rad), computed once."""

    task: EllipseTask
    l1: float
    l2: float
    start: tuple[float, float]


def path_for(task: EllipseTask, l1: float, l2: float) -> TaskPath:
    return TaskPath(task=task, l1=l1, l2=l2, start=start_posture(task, l1, l2))


def joint_reference(path: TaskPath, q0: tuple[float, float],
                    tau: float) -> tuple[float, float, float, float, float, float]:
    """(q1, q2, q̇1, q̇2, q̈1, q̈2) of the reference τ s after the anchor at posture q0 (rad, rad/s, rad/s²)."""
    if tau <= 0.0:
        return q0[0], q0[1], 0.0, 0.0, 0.0, 0.0
    task = path.task
    if tau < task.approach_s:
        T = task.approach_s
        u = tau / T
        u2 = u * u
        blend = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
        rate = 30.0 * u2 * (1.0 - u) * (1.0 - u) / T
        accel = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        d1, d2 = path.start[0] - q0[0], path.start[1] - q0[1]
        return q0[0] + d1 * blend, q0[1] + d2 * blend, d1 * rate, d2 * rate, d1 * accel, d2 * accel
    x, y, xd, yd, xdd, ydd = ellipse(task, *phase(task, tau - task.approach_s))
    return _inverse_motion(path.l1, path.l2, x, y, xd, yd, xdd, ydd)


def _inverse_motion(l1: float, l2: float, x: float, y: float, xd: float, yd: float, xdd: float,
                    ydd: float) -> tuple[float, float, float, float, float, float]:
    """``kinematics.inverse``, ``joint_velocity`` and ``joint_acceleration`` in one pass, sharing the sines
    and cosines (the patient asks at every physics tick; tests check it against the three)."""
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"point ({x:.3f}, {y:.3f}) m is out of reach of links {l1:.3f} + {l2:.3f} m")
    q2 = math.acos(c2)
    s2 = math.sin(q2)
    q1 = math.atan2(x, -y) - math.atan2(l2 * s2, l1 + l2 * c2)
    a = q1 + q2
    c1, s1, ca, sa = math.cos(q1), math.sin(q1), math.cos(a), math.sin(a)
    j11, j12, j21, j22 = l1 * c1 + l2 * ca, l2 * ca, l1 * s1 + l2 * sa, l2 * sa
    det = j11 * j22 - j12 * j21
    qd1 = (j22 * xd - j12 * yd) / det
    qd2 = (j11 * yd - j21 * xd) / det
    ad = qd1 + qd2
    bx = xdd + l1 * s1 * qd1 * qd1 + l2 * sa * ad * ad  # ẍ − J̇q̇
    by = ydd - l1 * c1 * qd1 * qd1 - l2 * ca * ad * ad
    return q1, q2, qd1, qd2, (j22 * bx - j12 * by) / det, (j11 * by - j21 * bx) / det


def check_reachable(task: EllipseTask, l1: float, l2: float, joint_min: tuple[float, float],
                    joint_max: tuple[float, float], samples: int = 360) -> None:
    """ValueError unless the whole ellipse is reachable with the elbow bent at least ELBOW_MIN_MARGIN and
    inside the joint range."""
    for k in range(samples):
        x, y = ellipse(task, 2.0 * math.pi * k / samples)[:2]
        try:
            q = kin.inverse(l1, l2, x, y)
        except ValueError as exc:
            raise ValueError(f"the task's ellipse leaves the workspace: {exc}") from None
        if q[1] < ELBOW_MIN_MARGIN:
            raise ValueError(f"the task's ellipse straightens the elbow to {math.degrees(q[1]):.0f}° at "
                             f"({x:.3f}, {y:.3f}) m (at least {math.degrees(ELBOW_MIN_MARGIN):.0f}° needed)")
        for i, name in enumerate(("shoulder", "elbow")):
            if not joint_min[i] <= q[i] <= joint_max[i]:
                raise ValueError(f"the task's ellipse needs the {name} at {math.degrees(q[i]):.0f}°, outside "
                                 f"{math.degrees(joint_min[i]):.0f}° … {math.degrees(joint_max[i]):.0f}°")
