"""Sensor models of the PVSED simulator.

IMU (GY-25T tilt module on each forearm): it outputs a new angle/rate sample at ``rate_hz`` and holds it
in between (the device reads the latest sample every control period). Angle noise 0.1° RMS (the module's
stated resolution/accuracy class), gyro rate noise 0.5°/s RMS (open; a plausible MEMS figure after the
module's own filtering). Default 200 Hz (the module runs at 100 Hz or more).

Encoder of the main motor (θ_1, joint side): quantisation to 2¹⁶ counts per joint revolution (0.0055°).
The VSA pivot θ_2 and the spring torque are reported exactly (deflection sensor assumed; hardware adapters
compute them from their own sensors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class ImuParams:
    rate_hz: float = 200.0
    angle_noise: float = math.radians(0.1)  # rad RMS
    rate_noise: float = math.radians(0.5)  # rad/s RMS


class ImuState(NamedTuple):
    """The held sample (rad, rad/s) and the time of the next update (s)."""

    angle: float
    rate: float
    next_update: float


def imu_initial_state(params: ImuParams, angle: float, rate: float, rng: np.random.Generator,
                      t: float = 0.0) -> ImuState:
    noise = rng.standard_normal(2)
    return ImuState(angle=angle + params.angle_noise * float(noise[0]),
                    rate=rate + params.rate_noise * float(noise[1]), next_update=t + 1.0 / params.rate_hz)


def imu_step(params: ImuParams, state: ImuState, t: float, angle: float, rate: float,
             rng: np.random.Generator) -> ImuState:
    """Take a new noisy sample if an update is due at time t (1 ns tolerance), else hold."""
    if t + 1e-9 < state.next_update:
        return state
    noise = rng.standard_normal(2)
    period = 1.0 / params.rate_hz
    next_update = state.next_update + period
    if next_update <= t:  # the caller skipped updates: re-anchor instead of bursting
        next_update = t + period
    return ImuState(angle=angle + params.angle_noise * float(noise[0]),
                    rate=rate + params.rate_noise * float(noise[1]), next_update=next_update)


ENCODER_COUNTS = 1 << 16


def quantise(angle: float, counts_per_rev: int = ENCODER_COUNTS) -> float:
    step = 2.0 * math.pi / counts_per_rev
    return round(angle / step) * step
