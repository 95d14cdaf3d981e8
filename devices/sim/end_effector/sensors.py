"""Sensor models of the end-effector simulator (sampled at the physics rate, 1 kHz).

- Joint encoders (incremental, on each cylinder's shaft): 20000 counts per revolution (a 5000-line
  quadrature encoder, our assumption: the paper names the counter board, not the encoder), i.e.
  3.14e-4 rad = 0.018° per count. q is the count × its angle.
- Joint velocity: the encoder's count difference per physics tick through a first-order low-pass with
  ``velocity_time_constant`` = 5 ms (what a drive's velocity estimate does; a bare 1 ms difference
  would be 0.31 rad/s per count). Lag ≈ 5 ms; error ≈ 0.015 rad/s RMS (0.06 peak) at the circle's
  joint speeds (up to 0.4 rad/s).
- 3-axis handle force sensor (A3D46, 0–200 N per axis): the force the hand applies to the handle,
  base frame, z up, plus white noise of ``force_noise_n`` = 0.1 N RMS per axis (0.05 % of its range).

Noise: :class:`NormalStream` hands out standard normals from a seeded generator in blocks of 1024 (one
numpy call per block instead of one per sample); the sequence does not depend on the block size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class SensorParams:
    encoder_counts: int = 20000  # counts per revolution
    velocity_time_constant: float = 0.005  # s
    force_noise_n: float = 0.1  # N RMS per axis

    def __post_init__(self) -> None:
        if self.encoder_counts < 1 or self.velocity_time_constant <= 0 or self.force_noise_n < 0:
            raise ValueError("encoder_counts ≥ 1, velocity_time_constant > 0 and force_noise_n ≥ 0 are required")

    @property
    def count_angle(self) -> float:
        """Angle of one encoder count (rad)."""
        return 2.0 * math.pi / self.encoder_counts


class SensorState(NamedTuple):
    """Encoder counts (int), velocity estimates (rad/s), handle force reading (N, x y z)."""

    count1: int
    count2: int
    qd1: float = 0.0
    qd2: float = 0.0
    fx: float = 0.0
    fy: float = 0.0
    fz: float = 0.0


def count(params: SensorParams, angle: float) -> int:
    """Encoder count of an angle (nearest)."""
    return round(angle / params.count_angle)


class NormalStream:
    """Standard normal numbers from ``rng``, drawn 1024 at a time."""

    def __init__(self, rng: np.random.Generator, block: int = 1024):
        self.rng = rng
        self.block = block
        self._buffer: list[float] = []
        self._next = 0

    def __call__(self) -> float:
        if self._next >= len(self._buffer):
            self._refill()
        value = self._buffer[self._next]
        self._next += 1
        return value

    def triple(self) -> list[float]:
        """Three at once (the next three of the same sequence)."""
        i = self._next
        if i + 3 > len(self._buffer):
            self._buffer = self._buffer[i:] + self.rng.standard_normal(self.block).tolist()
            i = 0
        self._next = i + 3
        return self._buffer[i:i + 3]

    def _refill(self) -> None:
        self._buffer = self.rng.standard_normal(self.block).tolist()
        self._next = 0
