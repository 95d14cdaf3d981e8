"""From timestamped sample chunks to the device's EMG blocks: clock mapping, buffering, resampling. Pure.

Clock mapping (:class:`ClockOffset`). LSL stamps samples on the host's LSL clock (``pylsl.local_clock``,
after clock synchronisation with the amplifier's host); the device clock counts control periods that the
node starts on wall-clock deadlines. Each read gives one observation ``device time of the period's start −
LSL clock now``; the period actually started at or after its deadline, so every observation is at most
the true offset, short by the tick's scheduling delay. The estimate is the largest observation of the
last ``window`` reads: a late tick and the catch-up ticks after it (run back to back, each bringing the
observation ~one period closer) do not move it, and when the node's clock re-anchors after a stall
(device time then lags wall time for good; the node re-anchors beyond a quarter of its watchdog, 10 ms
at the defaults) the estimate follows within ``window`` reads.

Block assembly (:class:`BlockAssembler`), samples (n, channels) with device times (n,) s in, complete
blocks ``(t0, samples (channels, block))`` out, ``t0 + k / rate_hz`` the device time of sample k:

- ``passthrough`` (the stream's nominal rate is the published rate): the amplifier's samples pass
  unchanged and are counted; the first sample's device time anchors the block times. The amplifier's
  clock drifts against the host's: when a block's first sample's own time is more than ``max_drift_s``
  away from where counting puts it, one sample is repeated (amplifier slow) or dropped (fast) — a
  one-sample slip, counted in ``stats`` — so block times stay within ``max_drift_s`` of acquisition.
  Drift changes by microseconds from one block to the next, so a change beyond ``jump_s`` is a jump
  instead (samples lost, a reconnected amplifier, a re-anchored device clock): the block times re-anchor
  on the sample's own time, no sample is dropped or repeated, and it is counted.
- resampling (an irregular stream, or another published rate): output sample n is at device time
  n / rate_hz; its value interpolates the input linearly at that time. Linear interpolation attenuates
  content near the input's Nyquist frequency: prefer passthrough. A gap over ``max_gap_s`` between two
  input samples restarts the output grid after it (no interpolation across missing data); input that
  maps before buffered input (a re-anchored device clock) replaces it, so the input times stay ordered.
"""

from __future__ import annotations

import math
from collections import Counter, deque

import numpy as np


class ClockOffset:
    """device time = LSL time + ``value``; see the module docstring."""

    def __init__(self, window: int = 5):
        self._recent: deque[float] = deque(maxlen=window)
        self.value: float | None = None

    def observe(self, device_now: float, lsl_now: float) -> float:
        self._recent.append(device_now - lsl_now)
        self.value = max(self._recent)
        return self.value


class BlockAssembler:
    def __init__(self, n_channels: int, rate_hz: float, passthrough: bool, max_drift_s: float = 0.01,
                 jump_s: float = 0.005, max_gap_s: float = 0.05):
        if rate_hz <= 0:
            raise ValueError("rate must be positive")
        self.n_channels, self.rate_hz, self.passthrough = n_channels, float(rate_hz), passthrough
        self.max_drift_s, self.jump_s, self.max_gap_s = max_drift_s, jump_s, max_gap_s
        self._drift = 0.0  # passthrough: the drift of the last block, s
        self.stats: Counter[str] = Counter()
        self._samples = np.empty((0, n_channels))
        self._times = np.empty(0)
        self._anchor: tuple[int, float] | None = None  # passthrough: (output index, its device time)
        self._next = 0  # passthrough: index of the next output sample; resampling: its grid index

    def push(self, samples: np.ndarray, times: np.ndarray) -> None:
        """Append ``samples`` (n, channels) taken at device ``times`` (n,) s."""
        samples = np.asarray(samples, dtype=float).reshape(-1, self.n_channels)
        times = np.asarray(times, dtype=float)
        if len(times) != len(samples):
            raise ValueError(f"{len(samples)} samples with {len(times)} times")
        if len(times) == 0:
            return
        self.stats["samples_in"] += len(times)
        if not self.passthrough and len(self._times) and times[0] <= self._times[-1]:
            keep = self._times < times[0]  # the newer mapping wins: interpolation needs ordered times
            self.stats["remapped"] += int(len(keep) - keep.sum())
            self._samples, self._times = self._samples[keep], self._times[keep]
        self._samples = np.concatenate((self._samples, samples))
        self._times = np.concatenate((self._times, times))

    def pop(self, block: int) -> list[tuple[float, np.ndarray]]:
        """Every complete block of ``block`` samples that can be formed now."""
        blocks = self._pop_passthrough(block) if self.passthrough else self._pop_resampled(block)
        self.stats["blocks"] += len(blocks)
        return blocks

    # --- passthrough -------------------------------------------------------------------------------------

    def _pop_passthrough(self, block: int) -> list[tuple[float, np.ndarray]]:
        out = []
        period = 1.0 / self.rate_hz
        while len(self._times) >= block:
            actual = self._times[0]
            if self._anchor is None:
                self._anchor = (self._next, actual)
            predicted = self._anchor[1] + (self._next - self._anchor[0]) * period
            drift = actual - predicted
            if abs(drift - self._drift) > self.jump_s:
                self.stats["reanchored"] += 1
                self._anchor = (self._next, actual)
                predicted, drift = actual, 0.0
            elif drift > self.max_drift_s:  # the amplifier is slow: repeat one sample
                self.stats["repeated"] += 1
                self._samples = np.concatenate((self._samples[:1], self._samples))
                self._times = np.concatenate(([predicted], self._times))
            elif drift < -self.max_drift_s:  # fast: drop one sample
                self.stats["dropped"] += 1
                self._samples, self._times = self._samples[1:], self._times[1:]
                continue
            self._drift = drift
            out.append((predicted, self._samples[:block].T.copy()))
            self._samples, self._times = self._samples[block:], self._times[block:]
            self._next += block
        return out

    # --- resampling ----------------------------------------------------------------------------------------

    def _pop_resampled(self, block: int) -> list[tuple[float, np.ndarray]]:
        self._restart_after_gap()
        if len(self._times) == 0:
            return []
        rate = self.rate_hz
        first = int(math.ceil(self._times[0] * rate - 1e-9))
        self._next = max(self._next, first)
        last = int(math.floor(self._times[-1] * rate + 1e-9))  # the newest grid point the input reaches
        n_blocks = (last - self._next + 1) // block
        if n_blocks <= 0:
            return []
        grid = (self._next + np.arange(n_blocks * block)) / rate
        values = np.empty((self.n_channels, len(grid)))
        for c in range(self.n_channels):
            values[c] = np.interp(grid, self._times, self._samples[:, c])
        self._next += n_blocks * block
        keep = max(int(np.searchsorted(self._times, self._next / rate, side="right")) - 1, 0)
        self._samples, self._times = self._samples[keep:], self._times[keep:]  # the sample before the next point
        return [(float(grid[b * block]), values[:, b * block:(b + 1) * block]) for b in range(n_blocks)]

    def _restart_after_gap(self) -> None:
        gaps = np.nonzero(np.diff(self._times) > self.max_gap_s)[0]
        if len(gaps):
            cut = int(gaps[-1]) + 1  # only the data after the last gap can still be completed
            self.stats["gaps"] += len(gaps)
            self._samples, self._times = self._samples[cut:], self._times[cut:]
            self._next = 0  # the grid restarts at the first sample after the gap
