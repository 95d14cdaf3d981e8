"""Real-time pacing of the device clock: sleep to absolute deadlines, never accumulate drift.

Deadline k is ``start + k·period`` (an integer count times the period, so rounding never accumulates).
A tick that starts later than ``late_threshold_s`` after its deadline is counted late; the next ticks then
run back to back until the schedule is caught up (device time stays locked to wall time). When the loop
is more than ``max_behind_s`` behind (a scheduling stall, a suspended process) the clock re-anchors to now
and counts an ``overrun`` — device time then lags wall time by the skipped amount. The device node keeps
``max_behind_s`` well below its watchdog, so a catch-up burst never looks like a silent runtime.

Lockstep (tests) needs no clock: call ``DeviceNode.advance(n)``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClockStats:
    ticks: int
    late_ticks: int
    overruns: int
    lateness_p50_ms: float
    lateness_p99_ms: float
    lateness_max_ms: float
    lateness_max_tick: int = -1  # which tick was the latest (a start-up cost shows as a small number)

    def line(self) -> str:
        return (f"ticks={self.ticks} late={self.late_ticks} overruns={self.overruns} "
                f"lateness p50={self.lateness_p50_ms:.3f} ms p99={self.lateness_p99_ms:.3f} ms "
                f"max={self.lateness_max_ms:.3f} ms at tick {self.lateness_max_tick}")


class RealTimeClock:
    def __init__(self, period_s: float, late_threshold_s: float = 0.001, max_behind_s: float = 0.25,
                 history: int = 1 << 16, now=time.perf_counter, sleep=time.sleep):
        if period_s <= 0:
            raise ValueError("period must be positive")
        self.period = period_s
        self.late_threshold = late_threshold_s
        self.max_behind = max_behind_s
        self._now = now
        self._sleep = sleep
        self._history = np.zeros(history)  # lateness of recent ticks (s), preallocated: no allocation per tick
        self._start = 0.0
        self._k = 0
        self.ticks = 0
        self.late_ticks = 0
        self.overruns = 0
        self.max_lateness = 0.0
        self.max_lateness_tick = -1

    def start(self) -> None:
        self._start = self._now()
        self._k = 0

    def wait(self) -> float:
        """Sleep until the next deadline; return how late (s) the caller is now relative to it."""
        self._k += 1
        deadline = self._start + self._k * self.period
        now = self._now()
        remaining = deadline - now
        if remaining > 0:
            self._sleep(remaining)
            now = self._now()
        lateness = now - deadline
        if lateness > self.max_behind:
            self.overruns += 1
            self._start = now - self._k * self.period
        if lateness > self.late_threshold:
            self.late_ticks += 1
        if lateness > self.max_lateness:
            self.max_lateness = lateness
            self.max_lateness_tick = self.ticks
        self._history[self.ticks % len(self._history)] = lateness
        self.ticks += 1
        return lateness

    def stats(self) -> ClockStats:
        n = min(self.ticks, len(self._history))
        recent = self._history[:n] if n else np.zeros(1)
        return ClockStats(ticks=self.ticks, late_ticks=self.late_ticks, overruns=self.overruns,
                          lateness_p50_ms=float(np.percentile(recent, 50)) * 1e3,
                          lateness_p99_ms=float(np.percentile(recent, 99)) * 1e3,
                          lateness_max_ms=self.max_lateness * 1e3, lateness_max_tick=self.max_lateness_tick)
