"""The training task: circles of the hand in the horizontal plane (Mapping paper §5.2).

The paper plans "a circular motion trajectory in Cartesian space within the safe working space" and gives
no numbers; ours (robot base frame, :mod:`kinematics`):

- centre (0.0, 0.27) m, radius 0.07 m, period 8 s (hand speed 5.5 cm/s), counter-clockwise, starting at
  the circle's point at angle 0 (centre + (r, 0)). Over the circle the robot's joints stay within
  q1 ≈ 30°…66°, q2 ≈ 68°…123°: far from the elbow singularities and the joint stops, and inside the reach
  L1 + L2 = 0.408 m with margin.
- the hand rests at the start for ``rest_s`` = 2 s, then its angular speed rises smoothly over
  ``ramp_s`` = 2 s, φ̇(τ) = ω (1 − cos(π τ / ramp)) / 2, and stays at ω = 2π/period: position, velocity and
  acceleration are continuous, so nothing jumps at the start.

Functions come as a scalar fast path (the physics rate) and a vectorised one (numpy arrays of times, for
the block-wise sEMG of the healthy arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class CircleTask:
    center_x: float = 0.0  # m
    center_y: float = 0.27  # m
    radius: float = 0.07  # m
    period_s: float = 8.0
    rest_s: float = 2.0
    ramp_s: float = 2.0
    start_angle: float = 0.0  # rad

    def __post_init__(self) -> None:
        if self.radius < 0 or self.period_s <= 0 or self.rest_s < 0 or self.ramp_s <= 0:
            raise ValueError("circle task: radius ≥ 0, period_s > 0, rest_s ≥ 0 and ramp_s > 0 are required")

    @cached_property
    def omega(self) -> float:
        """Angular speed of the circle, 2π/period (rad/s)."""
        return 2.0 * math.pi / self.period_s

    @cached_property
    def steady_from(self) -> float:
        """Time (s) from which the motion is periodic."""
        return self.rest_s + self.ramp_s

    def describe(self) -> dict[str, float | list[float] | str]:
        return {"kind": "circle", "center_m": [self.center_x, self.center_y], "radius_m": self.radius,
                "period_s": self.period_s, "rest_s": self.rest_s, "ramp_s": self.ramp_s,
                "start_angle_rad": self.start_angle, "direction": "counter-clockwise"}


def phase(task: CircleTask, t: float) -> tuple[float, float, float]:
    """φ, φ̇, φ̈ (rad, rad/s, rad/s²) at time t (s)."""
    tau = t - task.rest_s
    if tau <= 0.0:
        return task.start_angle, 0.0, 0.0
    w, ramp = task.omega, task.ramp_s
    if tau < ramp:
        k = math.pi / ramp
        return (task.start_angle + 0.5 * w * (tau - math.sin(k * tau) / k),
                0.5 * w * (1.0 - math.cos(k * tau)), 0.5 * w * k * math.sin(k * tau))
    return task.start_angle + w * (tau - 0.5 * ramp), w, 0.0


def circle(task: CircleTask, t: float) -> tuple[float, float, float, float, float, float]:
    """Hand position, velocity, acceleration (x, y, vx, vy, ax, ay) in m, m/s, m/s² at time t (s)."""
    r = task.radius
    if t >= task.steady_from:  # the usual case, written out: it runs at the physics rate
        w = task.omega
        phi = task.start_angle + w * (t - task.rest_s - 0.5 * task.ramp_s)
        c, s = math.cos(phi), math.sin(phi)
        rw, rww = r * w, r * w * w
        return task.center_x + r * c, task.center_y + r * s, -rw * s, rw * c, -rww * c, -rww * s
    phi, rate, acc = phase(task, t)
    c, s = math.cos(phi), math.sin(phi)
    rr = r * rate * rate
    return (task.center_x + r * c, task.center_y + r * s, -r * rate * s, r * rate * c,
            -r * acc * s - rr * c, r * acc * c - rr * s)


def circle_array(task: CircleTask, t) -> np.ndarray:
    """:func:`circle` for an array of times: shape (n, 6)."""
    t = np.asarray(t, dtype=float)
    tau = t - task.rest_s
    w, ramp, k = task.omega, task.ramp_s, math.pi / task.ramp_s
    in_ramp = (tau > 0.0) & (tau < ramp)
    steady = tau >= ramp
    tr = np.clip(tau, 0.0, ramp)
    phi = np.where(steady, w * (tau - 0.5 * ramp), 0.5 * w * (tr - np.sin(k * tr) / k)) + task.start_angle
    rate = np.where(steady, w, np.where(in_ramp, 0.5 * w * (1.0 - np.cos(k * tr)), 0.0))
    acc = np.where(in_ramp, 0.5 * w * k * np.sin(k * tr), 0.0)
    r = task.radius
    c, s = np.cos(phi), np.sin(phi)
    rr = r * rate * rate
    return np.column_stack([task.center_x + r * c, task.center_y + r * s, -r * rate * s, r * rate * c,
                            -r * acc * s - rr * c, r * acc * c - rr * s])
