"""Encoders of the cable arm and the drive's velocity estimate. No force or torque sensor (the PPC paper's
robot has none): the interaction is left to be estimated from sEMG.

- Joint encoders (absolute, on the joint axes): 2¹⁷ counts per revolution (4.8·10⁻⁵ rad), a common
  absolute-encoder resolution.
- Motor encoders: 4096 lines × 4 (quadrature) through the 15:1 capstan = 245 760 counts per joint
  revolution (2.6·10⁻⁵ rad), reported at the joint side.
- Sampling: every ``period_s`` (2 ms: the PPC paper's robot delivers its joint state over the network at
  0.002 s), held in between.
- Velocity estimate, per encoder: backward difference of the quantised angle between samples, through a
  first-order low-pass at ``velocity_cutoff_hz`` (50 Hz: ≈ 3 ms lag; a one-count step between samples is
  0.024 rad/s before the filter, ≈ 0.011 rad/s after).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

JOINT_COUNTS = 1 << 17
MOTOR_COUNTS = 4096 * 4 * 15


@dataclass(frozen=True)
class EncoderParams:
    """joint_counts, motor_counts: counts per joint revolution; period_s: sampling period (s);
    velocity_cutoff_hz (Hz)."""

    joint_counts: int = JOINT_COUNTS
    motor_counts: int = MOTOR_COUNTS
    period_s: float = 0.002
    velocity_cutoff_hz: float = 50.0

    def __post_init__(self) -> None:
        if self.joint_counts < 2 or self.motor_counts < 2:
            raise ValueError("encoders need at least 2 counts per revolution")
        if not self.velocity_cutoff_hz > 0:
            raise ValueError(f"velocity_cutoff_hz = {self.velocity_cutoff_hz} must be positive")
        if not self.period_s > 0:
            raise ValueError(f"period_s = {self.period_s} must be positive")


@dataclass(frozen=True)
class EncoderState:
    """Last readings (rad, quantised) and velocity estimates (rad/s) of the joint and motor encoders, each
    (shoulder, elbow); due: device time of the next sample (s)."""

    q: tuple[float, float]
    qd: tuple[float, float]
    motor_q: tuple[float, float]
    motor_qd: tuple[float, float]
    due: float = 0.0


def quantise(angle: float, counts: int) -> float:
    resolution = 2.0 * math.pi / counts
    return round(angle / resolution) * resolution


def initial_state(params: EncoderParams, q: tuple[float, float], motor_q: tuple[float, float],
                  t: float = 0.0) -> EncoderState:
    """Readings of an arm at rest at time t (s); the next sample one period later."""
    jc, mc = params.joint_counts, params.motor_counts
    return EncoderState(q=(quantise(q[0], jc), quantise(q[1], jc)), qd=(0.0, 0.0),
                        motor_q=(quantise(motor_q[0], mc), quantise(motor_q[1], mc)), motor_qd=(0.0, 0.0),
                        due=t + params.period_s)


@lru_cache(maxsize=16)
def _filter(joint_counts: int, motor_counts: int, cutoff_hz: float, period: float) -> tuple[float, float, float, float]:
    """(joint resolution, motor resolution, α/period, 1 − α) with α = 1 − exp(−2π f_c period)."""
    alpha = -math.expm1(-2.0 * math.pi * cutoff_hz * period)
    return 2.0 * math.pi / joint_counts, 2.0 * math.pi / motor_counts, alpha / period, 1.0 - alpha


def step(params: EncoderParams, state: EncoderState, t: float, q: tuple[float, float],
         motor_q: tuple[float, float]) -> EncoderState:
    """The encoders at time t (s) for the arm at q and the motors at motor_q (rad): a new sample if one is
    due (quantise, difference, low-pass v ← (1 − α) v + α Δq/period), else the held one."""
    if t + 1e-9 < state.due:
        return state
    period = params.period_s
    rj, rm, gain, keep = _filter(params.joint_counts, params.motor_counts, params.velocity_cutoff_hz, period)
    j1, j2 = round(q[0] / rj) * rj, round(q[1] / rj) * rj
    m1, m2 = round(motor_q[0] / rm) * rm, round(motor_q[1] / rm) * rm
    (o1, o2), (v1, v2) = state.q, state.qd
    (n1, n2), (w1, w2) = state.motor_q, state.motor_qd
    due = state.due + period
    if due <= t:  # samples were skipped (a long step): re-anchor instead of bursting
        due = t + period
    return EncoderState((j1, j2), (keep * v1 + gain * (j1 - o1), keep * v2 + gain * (j2 - o2)),  # q, qd
                        (m1, m2), (keep * w1 + gain * (m1 - n1), keep * w2 + gain * (m2 - n2)),  # motor_q, motor_qd
                        due)
